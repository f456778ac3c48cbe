"""Reproduction of the thesis' potential-field figures 5.31–5.34 and a gain sweep.

The thesis shows navigation with (η, ξ) = (10, 2), (20, 10), (20, 15), (20, 2). Our
copy has only the captions, so the world is ours, documented here
(:data:`REPRO_WORLD`): 20 trunks (landmarks with radius 0.1–0.2 m, ≥ 1.5 m apart)
drawn at random in a 24 m × 12 m area between a start (0, 0) and a goal (20, 0), with
1.5 m kept free around both. The field sees each landmark as a disc of the assumed
``obstacle_radius_m`` = 0.2 m (B21r radius 0.2625 m, ρ₀ = 1 m); collisions are
checked against the true trunk radii.

* :func:`reproduce_field` runs the four pairs on map seed 0 (fixed-map kinematic
  runner; ``closed_loop=True`` adds the simulator + EKF-SLAM version), the sweep over
  η × ξ × ρ₀ on ``n_maps`` random maps (success rate, path length, clearance,
  local-minimum and collision rates), and the escape comparison on U traps.
* Results: ``field_pairs.csv``, ``field_sweep.csv``, ``field_escapes.csv``,
  ``field_repro.json`` and the figures ``field_fig_5_31-34.png``,
  ``field_sweep_success.png``, ``field_sweep_length.png``.
"""

from __future__ import annotations

import io as _io
import math
from pathlib import Path

import numpy as np

from ..config import load_settings
from ..config.field import FieldSettings
from ..io.atomic import write_json, write_text

__all__ = ["THESIS_PAIRS", "REPRO_WORLD", "REPRO_FIELD", "SWEEP_ETA", "SWEEP_XI",
           "SWEEP_RHO0", "repro_world", "u_trap_map", "run_pair", "sweep_gains",
           "compare_escapes", "reproduce_field", "table_csv", "table_markdown"]

THESIS_PAIRS = ((10.0, 2.0), (20.0, 10.0), (20.0, 15.0), (20.0, 2.0))
"""(η, ξ) of figures 5.31, 5.32, 5.33, 5.34."""

START = (0.0, 0.0)
GOAL = (20.0, 0.0)

REPRO_WORLD = dict(kind="random_landmarks", n=20, area=(-2.0, -6.0, 22.0, 6.0),
                   min_separation_m=1.5, radius_range_m=(0.1, 0.2),
                   keepout=[START, GOAL], keepout_radius_m=1.5,
                   bounds=(-4.0, -8.0, 24.0, 8.0))
"""World settings of the reproduction maps (the seed varies; the world of seed k is the
one a scenario with this world and ``seed = k`` simulates, so the closed-loop runs drive
the same map)."""

REPRO_FIELD = FieldSettings(robot_radius_m=0.2625, obstacle_radius_m=0.2, rho0_m=1.0,
                            max_steps=4000)
"""Field settings of the reproduction (gains set per run)."""

SWEEP_ETA = (5.0, 10.0, 20.0, 40.0)
SWEEP_XI = (1.0, 2.0, 5.0, 10.0, 15.0)
SWEEP_RHO0 = (0.5, 1.0, 2.0)


def repro_world(seed: int = 0):
    """The reproduction world of ``seed`` (a :class:`slamnav.world.World`)."""
    from pydantic import TypeAdapter

    from ..config.world import WorldSettings
    from ..simulation.run import scenario_rngs
    from ..world import build_world
    ws = TypeAdapter(WorldSettings).validate_python(REPRO_WORLD)
    return build_world(ws, scenario_rngs(seed)[0])


def u_trap_map(x_base=6.0, depth=2.0, half_width=1.5, spacing=0.5):
    """Posts of a U opening toward −x, shape (k, 2), m (the escape test map)."""
    pts = [(x_base, y) for y in np.arange(-half_width, half_width + 1e-9, spacing)]
    for x in np.arange(x_base - depth, x_base, spacing):
        pts += [(x, half_width), (x, -half_width)]
    return np.array(pts)


def _row(run, **keys):
    mc = run.min_clearance_m
    return {**keys, "status": run.status, "reached": run.status == "reached",
            "path_length_m": round(float(run.length_m), 4),
            "min_clearance_m": None if not math.isfinite(mc) else round(float(mc), 4),
            "steps": int(run.steps), "goal_error_m": round(float(run.goal_error_m), 4),
            "escapes": int(run.escapes)}


def run_pair(eta: float, xi: float, seed: int = 0, rho0_m: float | None = None,
             escape: str = "none", world=None):
    """One fixed-map run on the reproduction world (the runner of ``slamnav field``,
    with collisions checked against the true trunk radii).

    Returns
    -------
    (world, FieldRun, FieldSettings)
    """
    from ..planning.potential_field import run_field
    world = repro_world(seed) if world is None else world
    upd = {"eta": float(eta), "xi": float(xi), "escape": escape}
    if rho0_m is not None:
        upd["rho0_m"] = float(rho0_m)
    s = load_settings(FieldSettings, {**REPRO_FIELD.model_dump(), **upd})
    lm = np.asarray(world.landmarks, float)
    run = run_field(lm, START, GOAL, s, covs=np.zeros((len(lm), 2, 2)),
                    true_obstacles=lm, true_radii=np.asarray(world.landmark_radii, float))
    return world, run, s


def sweep_gains(n_maps: int = 10, etas=SWEEP_ETA, xis=SWEEP_XI, rho0s=SWEEP_RHO0,
                escape: str = "none", progress=None):
    """Success rate, path length and clearance over η × ξ × ρ₀ on ``n_maps`` maps.

    Returns
    -------
    list of dict
        One row per (η, ξ, ρ₀): ``success_rate``, ``local_minimum_rate``,
        ``collision_rate``, ``timeout_rate``, ``mean_path_length_m`` (successful
        runs), ``mean_min_clearance_m``, ``worst_min_clearance_m``, ``n``.
    """
    worlds = [repro_world(k) for k in range(n_maps)]
    rows = []
    for rho0 in rho0s:
        for eta in etas:
            for xi in xis:
                runs = [run_pair(eta, xi, rho0_m=rho0, escape=escape, world=w)[1]
                        for w in worlds]
                st = [r.status for r in runs]
                ok = [r for r in runs if r.status == "reached"]
                mcs = [r.min_clearance_m for r in runs if math.isfinite(r.min_clearance_m)]
                row = {"eta": eta, "xi": xi, "rho0_m": rho0, "escape": escape,
                       "n": len(runs),
                       "success_rate": round(st.count("reached") / len(runs), 4),
                       "local_minimum_rate": round(st.count("local_minimum") / len(runs), 4),
                       "collision_rate": round(st.count("collision") / len(runs), 4),
                       "timeout_rate": round(st.count("timeout") / len(runs), 4),
                       "mean_path_length_m": round(float(np.mean([r.length_m for r in ok])),
                                                   4) if ok else None,
                       "mean_min_clearance_m": round(float(np.mean(mcs)), 4) if mcs else None,
                       "worst_min_clearance_m": round(float(np.min(mcs)), 4) if mcs else None}
                rows.append(row)
                if progress is not None:
                    progress(row)
    return rows


U_TRAPS = ((2.0, 1.5), (4.0, 2.5), (1.5, 1.0), (4.0, 1.0), (2.5, 2.5))
"""(depth, half width) of the U traps of the escape comparison, m."""


def compare_escapes(escapes=("none", "virtual_obstacle", "random_walk", "plan", "auto"),
                    gains=((10.0, 2.0), (20.0, 2.0), (20.0, 10.0)), offsets=(0.0, 0.3),
                    seed: int = 0):
    """Each escape strategy on U traps (start (0, y0), goal (10, 0), U base at x = 6).

    Parameters
    ----------
    escapes : sequence of str
    gains : sequence of (η, ξ)
    offsets : sequence of float
        Start y0, m.
    seed : int
        Seed of the random walk's stream: every run starts a fresh
        ``numpy.random.default_rng(seed)``, so all strategies, traps and gains draw the
        same numbers (common random numbers: the rows differ by strategy only).

    Returns
    -------
    list of dict
        One row per strategy: success rate, mean path length (successful runs), mean
        and worst clearance, mean escapes, over traps × gains × start offsets.
    """
    from ..planning.potential_field import run_field
    rows = []
    for esc in escapes:
        runs = []
        for depth, hw in U_TRAPS:
            obs = u_trap_map(depth=depth, half_width=hw)
            for eta, xi in gains:
                for y0 in offsets:
                    s = FieldSettings(eta=eta, xi=xi, escape=esc)
                    runs.append(run_field(obs, (0.0, y0), (10.0, 0.0), s,
                                          rng=np.random.default_rng(seed)))
        ok = [r for r in runs if r.status == "reached"]
        rows.append({"escape": esc, "n": len(runs),
                     "success_rate": round(len(ok) / len(runs), 4),
                     "collision_rate": round(sum(r.status == "collision" for r in runs)
                                             / len(runs), 4),
                     "mean_path_length_m": round(float(np.mean([r.length_m for r in ok])), 3)
                     if ok else None,
                     "mean_min_clearance_m": round(float(np.mean([r.min_clearance_m
                                                                  for r in runs])), 3),
                     "worst_min_clearance_m": round(float(np.min([r.min_clearance_m
                                                                  for r in runs])), 3),
                     "mean_escapes": round(float(np.mean([r.escapes for r in runs])), 2)})
    return rows


def table_csv(rows) -> str:
    """Rows as CSV text (columns of the first row)."""
    if not rows:
        return ""
    cols = list(rows[0])
    buf = _io.StringIO()
    buf.write(",".join(cols) + "\n")
    for r in rows:
        buf.write(",".join("" if r[c] is None else str(r[c]) for c in cols) + "\n")
    return buf.getvalue()


def table_markdown(rows, cols=None) -> str:
    """Rows as a Markdown table."""
    if not rows:
        return ""
    cols = cols or list(rows[0])
    out = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for r in rows:
        out.append("| " + " | ".join("—" if r[c] is None else str(r[c]) for c in cols) + " |")
    return "\n".join(out) + "\n"


def _closed_loop_pair(eta, xi, seed):
    from ..config.scenario import load_scenario
    from ..mission.driver import navigate_scenario
    ov = {"world": dict(REPRO_WORLD), "start_pose": [START[0], START[1], 0.0], "goal": list(GOAL),
          "duration_s": 400.0, "seed": int(seed),
          # the thesis' classical field: default-mission escapes ("auto"), this must not
          "field.escape": "none",
          "field.eta": eta, "field.xi": xi, "field.rho0_m": REPRO_FIELD.rho0_m,
          "field.robot_radius_m": REPRO_FIELD.robot_radius_m,
          "field.obstacle_radius_m": REPRO_FIELD.obstacle_radius_m}
    sc = load_scenario("default-mission", overrides=ov)
    return navigate_scenario(sc, snapshot_every=None)


def reproduce_field(out_dir=None, *, seed: int = 0, n_maps: int = 10, sweep: bool = True,
                    escapes: bool = True, closed_loop: bool = False, figures: bool = True,
                    escape_seed: int = 0, progress=None) -> dict:
    """Figures 5.31–5.34, the gain sweep and the escape comparison.

    Parameters
    ----------
    out_dir : path, optional
        Where to write the tables and figures; nothing is written when None.
    seed : int
        Map of the four figure runs.
    n_maps : int
        Maps (seeds 0..n_maps−1) per sweep cell.
    sweep, escapes : bool
        Run the sweep / the escape comparison.
    closed_loop : bool
        Also drive the four pairs closed loop (simulator + EKF-SLAM, jcbb association).
    figures : bool
    escape_seed : int
        Seed of the escape comparison's random walk (:func:`compare_escapes`), recorded
        in ``field_repro.json``.
    progress : callable, optional
        Called with a short text after each stage.

    Returns
    -------
    dict
        ``pairs`` (rows), ``sweep`` (rows), ``escapes`` (rows), ``closed_loop`` (rows).
    """
    out = None if out_dir is None else Path(out_dir)
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
    pairs, panels = [], []
    world = repro_world(seed)
    for k, (eta, xi) in enumerate(THESIS_PAIRS):
        _, run, s = run_pair(eta, xi, world=world)
        pairs.append(_row(run, figure=f"5.{31 + k}", eta=eta, xi=xi, rho0_m=s.rho0_m,
                          seed=seed))
        if figures and out is not None:
            from ..mission.setup import field_arrays
            from ..planning.potential_field import effective_radii
            lm = np.asarray(world.landmarks, float)
            r = effective_radii(len(lm), s)
            arr = field_arrays(lm, r, GOAL, s, (-3.0, -7.0, 23.0, 7.0), max_cells=260)
            panels.append(dict(xs=arr["xs"], ys=arr["ys"], U=arr["U"], grad=arr["grad"],
                               path=run.path, obstacles=lm, radii=world.landmark_radii,
                               start=START, goal=GOAL,
                               title=f"fig. 5.{31 + k}: η={eta:g}, ξ={xi:g}: {run.status}, "
                                     f"{run.length_m:.1f} m, clearance "
                                     f"{run.min_clearance_m:.2f} m"))
    if progress:
        progress("pairs done")
    closed = []
    if closed_loop:
        for k, (eta, xi) in enumerate(THESIS_PAIRS):
            res = _closed_loop_pair(eta, xi, seed)
            n = res.nav
            closed.append({"figure": f"5.{31 + k}", "eta": eta, "xi": xi,
                           "status": n.status, "path_length_m": round(n.length_m, 4),
                           "min_clearance_m": round(float(n.min_clearance_m), 4),
                           "true_goal_error_m": round(n.true_goal_error_m, 4),
                           "est_goal_error_m": round(n.est_goal_error_m, 4),
                           "escape": n.escape,
                           "collisions": n.collisions, "steps": n.steps})
        if progress:
            progress("closed loop done")
    sweep_rows = sweep_gains(n_maps) if sweep else []
    if sweep and progress:
        progress("sweep done")
    esc_rows = compare_escapes(seed=escape_seed) if escapes else []
    if escapes and progress:
        progress("escapes done")
    if out is not None:
        write_text(out / "field_pairs.csv", table_csv(pairs))
        if sweep_rows:
            write_text(out / "field_sweep.csv", table_csv(sweep_rows))
        if esc_rows:
            write_text(out / "field_escapes.csv", table_csv(esc_rows))
        if closed:
            write_text(out / "field_closed_loop.csv", table_csv(closed))
        write_json(out / "field_repro.json", {
            "world": {k: (list(v) if isinstance(v, tuple) else v)
                      for k, v in REPRO_WORLD.items()},
            "start": list(START), "goal": list(GOAL), "seed": seed, "n_maps": n_maps,
            "escape_seed": int(escape_seed) if escapes else None,
            "field": REPRO_FIELD.model_dump(mode="json"),
            "pairs": pairs, "sweep": sweep_rows, "escapes": esc_rows,
            "closed_loop": closed})
        if figures:
            from ..viz.field import plot_field_grid_of_runs, save_sweep_figure
            plot_field_grid_of_runs(panels, out / "field_fig_5_31-34.png")
            if sweep_rows:
                save_sweep_figure(out / "field_sweep_success.png", sweep_rows, SWEEP_ETA,
                                  SWEEP_XI, SWEEP_RHO0, "success_rate",
                                  f"classical field: success rate over {n_maps} maps")
                save_sweep_figure(out / "field_sweep_length.png", sweep_rows, SWEEP_ETA,
                                  SWEEP_XI, SWEEP_RHO0, "mean_path_length_m",
                                  "mean path length of the successful runs [m]")
    return {"pairs": pairs, "sweep": sweep_rows, "escapes": esc_rows, "closed_loop": closed}
