"""The set-up of a closed-loop run from a scenario (layer 4): the filter settings,
the simulator, the goal in the filter's frame, the first scan, the escape stream, and the
field grids shown in the result files.
"""

from __future__ import annotations

import math

import numpy as np

from ..config.field import FieldSettings
from ..errors import ConfigError
from ..planning.potential_field import effective_radii, field_grid

__all__ = ["scenario_slam_settings", "scenario_simulator", "goal_in_filter_frame",
           "first_scan", "escape_rng", "grid_axes", "field_arrays", "fixed_map_field",
           "navigation_field", "mission_field"]


def scenario_slam_settings(scenario):
    """The event log's PARAM records and the filter's settings for a scenario: noise
    resolved from the PARAMs, the initial pose the true start unless the scenario's
    ``slam.initial_pose`` says otherwise (so map and truth share a frame).

    Returns
    -------
    params : list of Param
    settings : SlamSettings
    """
    from ..simulation.run import log_params
    from ..slam import resolve_settings
    params = log_params(scenario)
    ss, _ = resolve_settings(params, scenario.slam)
    if tuple(ss.initial_pose) == (0.0, 0.0, 0.0):
        ss = ss.model_copy(update={"initial_pose": tuple(float(v)
                                                         for v in scenario.start_pose)})
    return params, ss


def online_estimator(settings):
    """The estimator a closed loop drives on, by ``slam.backend``: the EKF (a
    :class:`~slamnav.slam.hypotheses.HypothesisBank` of them with ``hypotheses > 1`` and
    unknown ids: the loop reads the best hypothesis), or iSAM2
    (:class:`slamnav.smoothing.online.OnlineIsam2`, the ``[gtsam]`` extra).

    Raises
    ------
    ConfigError
        ``backend = "batch"`` (it solves a whole log at once), isam2 with
        ``hypotheses > 1``, or isam2 without GTSAM.
    """
    if settings.backend == "batch":
        raise ConfigError("a closed loop needs an online estimator: 'batch' "
                          "solves a whole log at once; use 'ekf' or 'isam2'",
                          key="slam.backend")
    bank = settings.hypotheses > 1 and settings.association != "known"
    if settings.backend == "isam2":
        if bank:
            raise ConfigError("the online iSAM2 estimator takes one EKF's associations: "
                              "hypotheses > 1 is for backend 'ekf' in a closed loop (or "
                              "offline, `slamnav slam`); set hypotheses = 1",
                              key="slam.hypotheses")
        from ..smoothing.online import OnlineIsam2
        return OnlineIsam2(settings)
    from ..slam import EkfSlam
    if bank:
        from ..slam.hypotheses import HypothesisBank
        return HypothesisBank(EkfSlam(settings))
    return EkfSlam(settings)


def scenario_simulator(scenario):
    """The TRUE world of a scenario and a simulator at its start pose (the scenario's
    noise stream), shape ``(world, sim)``."""
    from ..simulation import Simulator
    from ..simulation.run import build_scenario_world, scenario_rngs
    world = build_scenario_world(scenario)
    _, noise_rng = scenario_rngs(scenario.seed)
    sim = Simulator(world, scenario.robot, scenario.sensor, scenario.dt_s,
                    np.asarray(scenario.start_pose, float), noise_rng)
    return world, sim


def goal_in_filter_frame(scenario, slam_settings):
    """The scenario's goal carried from the true frame into the filter's, shape (2,), m."""
    from ..geometry import inverse_transform_point, transform_point
    start = np.asarray(scenario.start_pose, float)
    init = np.asarray(slam_settings.initial_pose, float)
    goal = np.asarray(scenario.goal, float)
    return np.asarray(transform_point(init, inverse_transform_point(start, goal)),
                      float).reshape(2)


def first_scan(sim, est, known_ids: bool) -> list:
    """The t = 0 scan, before the first move (as ``simulate`` records it): fed to the
    estimator, returned as OBS records (true ids; None for a false alarm)."""
    from ..types import Obs
    st0 = sim.observe_now()
    z0 = np.array([[o.range, o.bearing] for o in st0.obs], float).reshape(-1, 2)
    tid0 = np.asarray(st0.obs_true_ids, int).reshape(-1)
    if len(z0):
        est.update(st0.t, z0, tid0 if known_ids else None)
    return [Obs(o.t, o.range, o.bearing, int(i) if i >= 0 else None)
            for o, i in zip(st0.obs, tid0)]


def escape_rng(seed: int):
    """The random-walk escape's own stream of a scenario seed (it never shifts the
    simulator's noise; ``navigate`` and ``mission`` share it)."""
    return np.random.default_rng(np.random.SeedSequence(int(seed)).spawn(3)[2])


def grid_axes(extent, max_cells: int = 400):
    """Evenly spaced axes covering ``extent`` with square cells.

    Parameters
    ----------
    extent : (xmin, ymin, xmax, ymax)
        Metres.
    max_cells : int
        Cells along the longer side.

    Returns
    -------
    xs : ndarray, shape (W,)
    ys : ndarray, shape (H,)
    """
    x0, y0, x1, y1 = (float(v) for v in extent)
    res = max(x1 - x0, y1 - y0) / max(int(max_cells) - 1, 1)
    xs = x0 + res * np.arange(int(math.floor((x1 - x0) / res + 1e-9)) + 1)
    ys = y0 + res * np.arange(int(math.floor((y1 - y0) / res + 1e-9)) + 1)
    return xs, ys


def _extent(*point_sets, pad_m: float = 1.5):
    pts = np.vstack([np.asarray(p, float).reshape(-1, 2) for p in point_sets
                     if p is not None and np.size(p)])
    lo = pts.min(axis=0) - pad_m
    hi = pts.max(axis=0) + pad_m
    return float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])


def field_arrays(obstacles, radii, goal, settings: FieldSettings, extent,
                 max_cells: int = 400):
    """The field on a grid: ``xs (W,)``, ``ys (H,)``, ``U (H, W)``, ``grad (H, W, 2)``."""
    xs, ys = grid_axes(extent, max_cells)
    U, grad = field_grid(xs, ys, goal, obstacles, radii, settings, with_gradient=True)
    return {"xs": xs, "ys": ys, "U": U, "grad": grad}


def _settings_dict(settings) -> dict:
    return settings.model_dump(mode="json")


def fixed_map_field(run, means, covs, goal, settings: FieldSettings, max_cells: int = 400,
                    radii=None) -> dict:
    """The field of a fixed-map run (``slamnav field``) on a grid covering map, path, goal.

    Returns
    -------
    dict
        ``xs (W,)``, ``ys (H,)``, ``U (H, W)``, ``grad (H, W, 2)``, ``obstacles (n, 2)``,
        ``radii (n,)`` (effective), ``virtual`` (escape obstacles).
    """
    means = np.asarray(means, float).reshape(-1, 2)
    r = effective_radii(len(means), settings, covs, radii)
    ext = _extent(means, run.path, np.asarray(goal, float), pad_m=max(1.5, settings.rho0_m))
    arrays = field_arrays(means, r, goal, settings, ext, max_cells)
    arrays.update(obstacles=means, radii=r, virtual=run.virtual_obstacles)
    return arrays


def navigation_field(run, max_cells: int = 300) -> dict:
    """The field on the final estimated map of a :class:`NavigationRun`.

    Returns
    -------
    dict
        ``xs``, ``ys``, ``U``, ``grad``, ``means``, ``radii``, ``virtual``.
    """
    fs = run.scenario.field
    nav = run.nav
    means, covs = run.slam_run.map_means, run.slam_run.map_covs
    r = effective_radii(len(means), fs, covs)
    ext = _extent(means, nav.true_poses[:, :2], nav.est_poses[:, :2], run.goal,
                  pad_m=max(1.5, fs.rho0_m))
    arrays = field_arrays(means, r, run.goal, fs, ext, max_cells)
    arrays.update(means=means, radii=r, virtual=nav.virtual_obstacles)
    return arrays


def mission_field(run) -> dict:
    """The field on the map estimated at the goal of a :class:`MissionRun`.

    Returns
    -------
    dict
        ``xs``, ``ys``, ``U``, ``grad``, ``means``, ``radii``, ``virtual``.
    """
    d, fs = run.slam, run.scenario.field
    _, gm, gc = d.goal_map
    r = effective_radii(len(gm), fs, gc)
    pts = np.vstack([gm.reshape(-1, 2), d.true_poses[:, :2], d.est_poses[:, :2],
                     d.goal_est.reshape(1, 2)])
    pad = max(1.5, fs.rho0_m)
    ext = (float(pts[:, 0].min() - pad), float(pts[:, 1].min() - pad),
           float(pts[:, 0].max() + pad), float(pts[:, 1].max() + pad))
    arrays = field_arrays(gm, r, d.goal_est, fs, ext, run.scenario.mission.field_cells)
    arrays.update(means=gm, radii=r, virtual=d.goal_leg.virtual_obstacles)
    return arrays
