"""The drivers (layer 4): a whole ``navigate`` run, and the mission as the state
machine of :mod:`slamnav.mission.machine` over the legs (thesis ch. 5): to the goal,
plan home, drive home.

:func:`run_mission` executes the states:

* ``to_goal`` — the potential field on the EKF-SLAM estimate
  (:func:`slamnav.mission.legs.navigate_closed_loop`);
* ``plan`` — dynamic programming on the ESTIMATED map from the ESTIMATED pose to home
  (:func:`slamnav.planning.plan_route`); the planner never sees the truth;
* ``to_home`` — pure pursuit of the route on the estimate, SLAM still in the loop.

A leg stops when the ESTIMATE is at its end (all the robot knows) and reports
"reached" only when the TRUE position is within the leg's tolerance too, else
"reached_estimate_only" (:func:`slamnav.mission.legs.truthful_status`). The state
machine moves on after either (the robot cannot tell them apart), so planning home
starts wherever the estimate said the goal was; ``reached_goal`` in the summary needs
the TRUE final position within ``mission.goal_success_m`` of the goal.
The same scenario and seed is then driven again with :class:`DeadReckoner` in place of
the filter (pose and obstacle map from odometry alone), and the true final distance to
the start of both is reported.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ..config.field import FieldSettings
from ..errors import InputError
from .legs import NavResult, _fin, _length, follow_closed_loop, navigate_closed_loop
from .machine import START, MissionState, transition
from .setup import (escape_rng, first_scan, goal_in_filter_frame, mission_field,
                    navigation_field, scenario_simulator, scenario_slam_settings)

__all__ = ["NavigationRun", "navigate_scenario", "online_slam_run", "Drive", "MissionRun",
           "run_mission"]


@dataclass
class NavigationRun:
    """A whole closed-loop navigation of a scenario.

    Attributes
    ----------
    scenario : ScenarioSettings
        Resolved, with the seed used.
    world : slamnav.world.World
        The TRUE world.
    nav : NavResult
    slam_settings : SlamSettings
        As used by the online filter (noise resolved, initial pose = start pose).
    goal : ndarray, shape (2,)
    log_records : list
        PARAM, ODOM, OBS (ids only for known association) — ``log.txt``.
    truth_records : list
        LANDMARK and TRUTH — ``truth.txt``.
    final_map : (ids (n,), means (n, 2), covs (n, 2, 2))
        The online filter's final map.
    slam_run : SlamRun
        The online filter's poses, covariances, map, NIS and snapshots.
    """

    scenario: object
    world: object
    nav: NavResult
    slam_settings: object
    goal: np.ndarray
    log_records: list
    truth_records: list
    final_map: tuple
    slam_run: object = None
    """The online filter's results as a :class:`slamnav.slam.SlamRun`."""

    @property
    def status(self) -> str:
        return self.nav.status

    # shortcuts to the leg's arrays (what sweeps read)
    @property
    def collisions(self) -> int:
        return self.nav.collisions

    @property
    def times(self) -> np.ndarray:
        return self.nav.times

    @property
    def true_poses(self) -> np.ndarray:
        return self.nav.true_poses

    @property
    def est_poses(self) -> np.ndarray:
        return self.nav.est_poses

    def summary(self) -> dict:
        """JSON-ready: the navigation summary plus scenario, seed, goal and map size."""
        out = self.nav.summary()
        out.update(scenario=self.scenario.name, seed=int(self.scenario.seed),
                   goal=[float(v) for v in self.goal],
                   landmarks_mapped=int(len(self.final_map[0])))
        return out

    # the field shown in the result files: derived once, written by mission.output
    field = cached_property(navigation_field)


def navigate_scenario(scenario, seed: int | None = None,
                      field_settings: FieldSettings | None = None,
                      max_time_s: float | None = None, progress=None,
                      snapshot_every: int | None = 10) -> NavigationRun:
    """Run a scenario closed loop to its goal (``slamnav navigate``).

    The world, the noise and the filter come from the scenario; the filter starts at
    the true start pose (so map and truth share a frame) unless the scenario's
    ``slam.initial_pose`` says otherwise, in which case the goal is carried into the
    filter's frame. The first scan at t = 0 is taken before moving.

    Parameters
    ----------
    scenario : ScenarioSettings
        Must have a ``goal``.
    seed : int, optional
        Overrides ``scenario.seed``.
    field_settings : FieldSettings, optional
        Replaces ``scenario.field``.
    max_time_s : float, optional
        Default ``scenario.duration_s``.
    progress : callable, optional
        ``progress(t)``.
    snapshot_every : int, optional
        Map snapshots (``map_history.npz``) every this many steps.

    Returns
    -------
    NavigationRun
    """
    from ..types import Landmark, Truth
    from .setup import online_estimator

    if seed is not None:
        scenario = scenario.model_copy(update={"seed": int(seed)})
    if scenario.goal is None:
        raise InputError("the scenario has no goal; add goal = [x, y]", key="goal")
    fs = field_settings if field_settings is not None else scenario.field
    world, sim = scenario_simulator(scenario)
    params, ss = scenario_slam_settings(scenario)
    goal = goal_in_filter_frame(scenario, ss)
    slam = online_estimator(ss)
    known = ss.association == "known"
    first = first_scan(sim, slam, known)
    esc_rng = escape_rng(scenario.seed)
    nav = navigate_closed_loop(sim, slam, fs, goal,
                               scenario.duration_s if max_time_s is None else max_time_s,
                               rng=esc_rng, known_ids=known,
                               planner_settings=scenario.planner, robot=scenario.robot,
                               progress=progress, snapshot_every=snapshot_every,
                               true_goal=np.asarray(scenario.goal, float))
    body = [r for r in nav.records if not isinstance(r, Truth)]
    truths = [r for r in nav.records if isinstance(r, Truth)]
    log_records = list(params) + first + body
    truth_records = [Landmark(int(i), float(x), float(y))
                     for i, (x, y) in zip(world.landmark_ids, world.landmarks)] + truths
    return NavigationRun(scenario=scenario, world=world, nav=nav, slam_settings=ss,
                         goal=goal, log_records=log_records, truth_records=truth_records,
                         final_map=slam.landmarks(), slam_run=online_slam_run(slam, nav, ss))


def _online_source(what: str, settings) -> str:
    """summary.json's ``source`` of an online run (iSAM2's is not smoothed afterwards)."""
    if settings.backend == "isam2":
        return what + "; iSAM2's estimate at each step, not smoothed afterwards"
    return what


def online_slam_run(slam, nav: NavResult, settings):
    """A :class:`slamnav.slam.SlamRun` from the online filter of a closed loop.

    Rows: the start, then one per step (= per ODOM time), as :func:`run_slam` gives
    for the same log; a replay of ``log.txt`` reproduces these numbers.
    """
    from ..slam import SlamRun
    ids, means, covs = slam.landmarks()
    counts = dict(slam.counts)
    counts["landmarks"] = int(ids.size)
    counts["odom"] = int(nav.steps)
    nis = np.asarray(slam.nis, float)
    summary = {"counts": counts, "wall_s": float(nav.wall_s),
               "settings": settings.model_dump(mode="json"),
               "mean_nis": float(nis.mean()) if nis.size else None,
               "backend": settings.backend,
               "source": _online_source("online filter of the closed loop", settings)}
    return SlamRun(times=nav.times.copy(), poses=nav.est_poses.copy(),
                   pose_covs=nav.est_covs.copy(), map_ids=ids, map_means=means,
                   map_covs=covs, nis=nis, nis_t=np.asarray(slam.nis_t, float),
                   counts=counts, settings=settings, snapshots=list(nav.snapshots),
                   summary=summary)


@dataclass
class Drive:
    """One execution of the mission's state machine (with SLAM, or dead reckoning).

    Attributes
    ----------
    estimator : str
        "ekf_slam", "isam2" (``slam.backend``) or "dead_reckoning".
    states : list of MissionState
        Every state visited, the initial one first.
    goal_leg : NavResult
        The way out (potential field).
    home_legs : list of NavResult
        The way home (one per route followed; several when replanning).
    plans : list of PlanResult
        Every plan, in order; ``plan_poses[i]`` the estimated pose it was made from.
    plan_poses : list of ndarray, shape (3,)
    goal_map : (ids (n,), means (n, 2), covs (n, 2, 2))
        The estimated map when the way out ended.
    final_map : (ids, means, covs)
    first_obs : list of Obs
        The t = 0 scan.
    start_true : ndarray, shape (3,)
    home_est, goal_est : ndarray, shape (2,)
        Home and goal in the estimator's frame, m.
    goal_true : ndarray, shape (2,)
    est : object
        The estimator at the end (EkfSlam or DeadReckoner).
    home_grid : slamnav.mapping.OccupancyGrid or None
        With ``mission.home_map = "grid"``: the occupancy grid (estimated frame) the
        last plan home was made on (``map.yaml``, ``map.pgm``, ``grid.npz``).
    wall_s : float
    """

    estimator: str
    states: list
    goal_leg: object
    home_legs: list
    plans: list
    plan_poses: list
    goal_map: tuple
    final_map: tuple
    first_obs: list
    start_true: np.ndarray
    home_est: np.ndarray
    goal_est: np.ndarray
    goal_true: np.ndarray
    est: object = None
    home_grid: object = None
    wall_s: float = 0.0

    @property
    def state(self) -> MissionState:
        return self.states[-1]

    @property
    def legs(self) -> list:
        return [self.goal_leg] + list(self.home_legs)

    def _cat(self, attr):
        parts = [getattr(self.goal_leg, attr)]
        parts += [getattr(h, attr)[1:] for h in self.home_legs]
        return np.concatenate(parts, axis=0)

    # the legs' arrays end to end (each home leg starts where the last one stopped)
    times = property(lambda self: self._cat("times"),
                     doc="s, the start then one per step, shape (T,).")
    true_poses = property(lambda self: self._cat("true_poses"), doc="shape (T, 3)")
    est_poses = property(lambda self: self._cat("est_poses"), doc="shape (T, 3)")
    est_covs = property(lambda self: self._cat("est_covs"), doc="shape (T, 3, 3)")

    @property
    def home_true_path(self) -> np.ndarray:
        """True positions driven on the way home, shape (m, 2)."""
        if not self.home_legs:
            return np.zeros((0, 2))
        return np.concatenate([self.home_legs[0].true_poses[:1, :2]] +
                              [h.true_poses[1:, :2] for h in self.home_legs])

    @property
    def route(self) -> np.ndarray:
        """The last route home found, shape (m, 2) (empty if none)."""
        for p in reversed(self.plans):
            if p.reached:
                return p.path
        return np.zeros((0, 2))

    @property
    def reached_goal(self) -> bool:
        """The way out stopped because the ESTIMATE was at the goal (true or not)."""
        from .navigate import REACHED_STATUSES
        return self.goal_leg.status in REACHED_STATUSES

    @property
    def collisions(self) -> int:
        return int(sum(leg.collisions for leg in self.legs))

    @property
    def final_distance_to_start_true_m(self) -> float:
        p = self.true_poses[-1, :2]
        return float(math.hypot(p[0] - self.start_true[0], p[1] - self.start_true[1]))

    @property
    def final_distance_to_start_estimated_m(self) -> float:
        p = self.est_poses[-1, :2]
        return float(math.hypot(p[0] - self.home_est[0], p[1] - self.home_est[1]))

    def summary(self, mission) -> dict:
        """JSON-ready summary of this drive (``mission``: MissionSettings)."""
        g = self.goal_leg
        t = self.times
        goal_true_err = float(g.true_goal_error_m)
        mc = min(float(leg.min_clearance_m) for leg in self.legs)
        home_t = sum(float(h.times[-1] - h.times[0]) for h in self.home_legs)
        dist_true = self.final_distance_to_start_true_m
        return {
            "estimator": self.estimator,
            "state": str(self.state),
            "states": [s.name for s in self.states],
            "failure_reason": self.state.reason,
            "reached_goal": bool(self.reached_goal and goal_true_err <= mission.goal_success_m),
            "reached_goal_estimated": bool(self.reached_goal),
            "returned_home": bool(self.state.name == "done" and
                                  dist_true <= mission.home_success_m),
            "final_distance_to_start_true_m": _fin(dist_true),
            "final_distance_to_start_estimated_m": _fin(self.final_distance_to_start_estimated_m),
            "goal_error_true_m": _fin(goal_true_err),
            "goal_error_estimated_m": _fin(g.est_goal_error_m),
            "goal_leg_status": g.status,
            "home_leg_status": self.home_legs[-1].status if self.home_legs else None,
            "path_length_to_goal_m": _fin(g.length_m),
            "path_length_home_m": _fin(_length(self.home_true_path)),
            "path_length_m": _fin(_length(self.true_poses[:, :2])),
            "route_home_length_m": _fin(self.plans[-1].length_m) if self.plans else None,
            "replans": max(len(self.plans) - 1, 0),
            "duration_s": _fin(t[-1] - t[0]),
            "duration_to_goal_s": _fin(g.times[-1] - g.times[0]),
            "duration_home_s": _fin(home_t),
            "steps": int(sum(leg.steps for leg in self.legs)),
            "landmarks_mapped": int(len(self.final_map[0])),
            "landmarks_mapped_at_goal": int(len(self.goal_map[0])),
            "collisions": self.collisions,
            "min_clearance_m": _fin(mc),
            "escapes": int(g.escapes),
        }


@dataclass
class MissionRun:
    """A whole mission run and its dead-reckoning comparison.

    Attributes
    ----------
    scenario, world : ScenarioSettings, slamnav.world.World
        As in :class:`NavigationRun` (resolved with its seed; the TRUE world).
    slam : Drive
        The mission with EKF-SLAM in the loop.
    dead_reckoning : Drive or None
        The same mission on odometry alone.
    slam_settings : SlamSettings
        As used (noise resolved, initial pose = start pose).
    log_records : list
        PARAM, ODOM, OBS of the SLAM mission (``log.txt``).
    truth_records : list
        LANDMARK and TRUTH (``truth.txt``).
    slam_run : SlamRun
        The online filter's poses, covariances, map, NIS, snapshots.
    wall_s : float
    """

    scenario: object
    world: object
    slam: Drive
    dead_reckoning: Drive | None
    slam_settings: object
    log_records: list
    truth_records: list
    slam_run: object
    wall_s: float = 0.0

    def __repr__(self) -> str:  # short: a notebook cell showing a run must not print MBs
        dr = "" if self.dead_reckoning is None else ", with dead reckoning"
        return (f"MissionRun({self.scenario.name!r} seed {self.scenario.seed}, "
                f"state {self.state}{dr})")

    @property
    def state(self) -> MissionState:
        return self.slam.state

    @property
    def succeeded(self) -> bool:
        s = self.summary()
        return bool(s["reached_goal"] and s["returned_home"])

    def summary(self) -> dict:
        """JSON-ready: the SLAM mission's summary, the dead-reckoning numbers, seed."""
        sc = self.scenario
        out = self.slam.summary(sc.mission)
        out.update(scenario=sc.name, seed=int(sc.seed),
                   start=[float(v) for v in sc.start_pose],
                   goal=[float(v) for v in self.slam.goal_true],
                   navigation=self.slam.goal_leg.summary(),
                   # planner timings vary run to run: they go to timing.json
                   plans=[{**{k: v for k, v in p.summary().items() if k != "time_s"},
                           "start": [float(v) for v in pose[:2]],
                           "goal": [float(v) for v in self.slam.home_est]}
                          for p, pose in zip(self.slam.plans, self.slam.plan_poses)])
        dr = self.dead_reckoning
        if dr is not None:
            d = dr.summary(sc.mission)
            out["dead_reckoning"] = d
            out["dead_reckoning_final_distance_to_start_true_m"] = \
                d["final_distance_to_start_true_m"]
        else:
            out["dead_reckoning"] = None
            out["dead_reckoning_final_distance_to_start_true_m"] = None
        return out

    # the field on the map estimated at the goal (mission.setup.mission_field)
    field = cached_property(mission_field)


def _outcome(status: str) -> str:
    """A leg's status as the state machine's outcome: the robot cannot tell
    "reached_estimate_only" from "reached" (the truth says it afterwards)."""
    return "reached" if status == "reached_estimate_only" else status


def _record_scans(sim) -> list:
    """Keep every raw scan the simulator takes from now on (``home_map = "grid"``)."""
    if getattr(sim.sensor, "kind", "") != "laser":
        from ..errors import ConfigError
        raise ConfigError('home_map = "grid" needs a laser sensor', key="mission.home_map")
    scans, step = [], sim.step

    def recording_step(cmd):
        st = step(cmd)
        if st.scan is not None:
            scans.append(st.scan)
        return st

    sim.step = recording_step
    return scans


def _plan_on_own_grid(scans, legs, pose, home, scenario):
    """The route home on the occupancy grid of the run's scans along its estimate:
    ``(PlanResult, OccupancyGrid)``."""
    from ..mapping import OccupancySettings, build_occupancy
    from ..planning import grid_from_occupancy, plan_on_grid

    t0 = time.perf_counter()
    legs = [lg for lg in legs if lg is not None and len(lg.times)]
    tt = np.concatenate([lg.times for lg in legs])
    pp = np.concatenate([lg.est_poses for lg in legs])
    keep = np.concatenate([[True], np.diff(tt) > 0])
    sn = scenario.sensor
    og = build_occupancy(tt[keep], pp[keep], [sc.t for sc in scans],
                         np.stack([sc.angles for sc in scans]),
                         np.stack([sc.ranges for sc in scans]),
                         OccupancySettings(resolution_m=scenario.mission.home_grid_resolution_m),
                         offset=(sn.offset_x_m, sn.offset_y_m, sn.offset_th_rad),
                         max_range_m=sn.range_max_m)
    ps = scenario.planner
    g = grid_from_occupancy(og.occupied(), og.free(), og.origin, og.resolution, ps,
                            unknown="occupied" if ps.unknown_space == "blocked" else "free")
    return plan_on_grid(g, pose[:2], home, ps, grid_time_s=time.perf_counter() - t0), og


def _drive(scenario, estimator: str, slam_settings, progress=None) -> Drive:
    """Execute the state machine once with the given estimator."""
    from ..planning import plan_route
    from .dead_reckoning import DeadReckoner
    from .navigate import (escape_rng, first_scan, goal_in_filter_frame,
                           navigate_closed_loop, scenario_simulator)

    wall0 = time.perf_counter()
    ms = scenario.mission
    _, sim = scenario_simulator(scenario)
    scans = _record_scans(sim) if ms.home_map == "grid" else None
    start = np.asarray(scenario.start_pose, float)
    init = np.asarray(slam_settings.initial_pose, float)
    goal_true = np.asarray(scenario.goal, float)
    goal_est = goal_in_filter_frame(scenario, slam_settings)
    home_est = init[:2].copy()
    known = slam_settings.association == "known"
    if estimator != "dead_reckoning":
        from .setup import online_estimator
        est = online_estimator(slam_settings)
    else:
        off = np.asarray(slam_settings.sensor_offset, float)
        est = DeadReckoner(init, merge_m=ms.dr_merge_m, offset=off if off.any() else None,
                           noise=slam_settings.odometry_noise.model_dump())
    first = first_scan(sim, est, known)
    # the same escape stream as `navigate`, so the way out matches `slamnav navigate`
    esc_rng = escape_rng(scenario.seed)
    follow = scenario.planner.follow.model_copy(
        update={"goal_tolerance_m": ms.home_tolerance_m,
                "speed_mps": min(scenario.planner.follow.speed_mps,
                                 scenario.robot.max_speed_mps),
                "max_omega_radps": min(scenario.planner.follow.max_omega_radps,
                                       scenario.robot.max_omega_radps)})
    state = START
    states = [state]
    goal_leg = None
    goal_map = final_map = None
    home_legs, plans, plan_poses = [], [], []
    home_grid = None
    home_budget = ms.home_time_s if ms.home_time_s is not None else scenario.duration_s
    snap = ms.snapshot_every
    while not state.terminal:
        if state.name == "to_goal":
            tmax = ms.goal_time_s if ms.goal_time_s is not None else scenario.duration_s
            goal_leg = navigate_closed_loop(sim, est, scenario.field, goal_est, tmax,
                                            rng=esc_rng, known_ids=known,
                                            stop_on_collision=ms.stop_on_collision,
                                            planner_settings=scenario.planner,
                                            robot=scenario.robot, snapshot_every=snap,
                                            true_goal=goal_true)
            goal_map = est.landmarks()
            state = transition(state, _outcome(goal_leg.status))
        elif state.name == "plan":
            _, means, covs = est.landmarks()
            seen = np.concatenate([leg.est_poses[:, :2] for leg in [goal_leg] + home_legs])
            pose = np.asarray(est.pose, float)
            if scans is not None:
                res, home_grid = _plan_on_own_grid(scans, [goal_leg] + home_legs, pose,
                                                   home_est, scenario)
            else:
                res = plan_route(means, covs, pose[:2], home_est, scenario.planner,
                                 seen=seen)
            plans.append(res)
            plan_poses.append(pose)
            state = transition(state, res.status, res.reason)
        else:  # to_home
            used = sum(float(h.times[-1] - h.times[0]) for h in home_legs)
            left = home_budget - used
            route = next(p.path for p in reversed(plans) if p.reached)
            leg = follow_closed_loop(sim, est, route, follow, home_est, max(left, 0.0),
                                     known_ids=known, robot=scenario.robot,
                                     stop_on_collision=ms.stop_on_collision,
                                     replan_after_s=ms.replan_every_s,
                                     snapshot_every=snap, true_home=start[:2])
            home_legs.append(leg)
            outcome = _outcome(leg.status)
            if outcome == "replan" and left - (leg.times[-1] - leg.times[0]) <= 0:
                outcome = "timeout"
            state = transition(state, outcome)
        states.append(state)
        if progress is not None:
            progress(f"{estimator}: {state}")
    final_map = est.landmarks()
    return Drive(estimator=estimator, states=states, goal_leg=goal_leg, home_legs=home_legs,
                 plans=plans, plan_poses=plan_poses, goal_map=goal_map, final_map=final_map,
                 first_obs=first, start_true=start, home_est=home_est, goal_est=goal_est,
                 goal_true=goal_true, est=est, home_grid=home_grid,
                 wall_s=time.perf_counter() - wall0)


def _slam_run(drive: Drive, settings):
    """A :class:`slamnav.slam.SlamRun` of the whole mission's online filter."""
    from ..slam import SlamRun
    ekf = drive.est
    ids, means, covs = ekf.landmarks()
    counts = dict(ekf.counts)
    counts["landmarks"] = int(ids.size)
    counts["odom"] = int(sum(leg.steps for leg in drive.legs))
    nis = np.asarray(ekf.nis, float)
    snaps, last = [], None
    for leg in drive.legs:
        for s in leg.snapshots:
            if last is None or s[0] > last:
                snaps.append(s)
                last = s[0]
    summary = {"counts": counts, "wall_s": float(drive.wall_s),
               "settings": settings.model_dump(mode="json"),
               "mean_nis": float(nis.mean()) if nis.size else None,
               "backend": settings.backend,
               "source": _online_source(
                   "online filter of the mission (to the goal and home)", settings)}
    return SlamRun(times=drive.times, poses=drive.est_poses, pose_covs=drive.est_covs,
                   map_ids=ids, map_means=means, map_covs=covs, nis=nis,
                   nis_t=np.asarray(ekf.nis_t, float), counts=counts, settings=settings,
                   snapshots=snaps, summary=summary)


def run_mission(scenario, seed: int | None = None, *, dead_reckoning: bool | None = None,
                progress=None) -> MissionRun:
    """Run the mission of a scenario: to the goal, plan home, drive home.

    Parameters
    ----------
    scenario : ScenarioSettings
        Must have a ``goal``; its ``[mission]`` section sets the legs' limits.
    seed : int, optional
        Overrides ``scenario.seed`` (world and noise).
    dead_reckoning : bool, optional
        Also drive it on odometry alone (default ``scenario.mission.dead_reckoning``).
    progress : callable, optional
        ``progress(text)`` after each state.

    Returns
    -------
    MissionRun

    Raises
    ------
    InputError
        The scenario has no goal.
    ConfigError
        The start or the goal lies in an obstacle or outside the world.
    """
    from ..simulation.run import build_scenario_world
    from ..types import Landmark, Truth
    from .navigate import scenario_slam_settings

    wall0 = time.perf_counter()
    if seed is not None:
        scenario = scenario.model_copy(update={"seed": int(seed)})
    if scenario.goal is None:
        raise InputError("the scenario has no goal; add goal = [x, y]", key="goal")
    world = build_scenario_world(scenario)
    params, ss = scenario_slam_settings(scenario)
    drive = _drive(scenario, "isam2" if ss.backend == "isam2" else "ekf_slam", ss, progress)
    do_dr = scenario.mission.dead_reckoning if dead_reckoning is None else dead_reckoning
    dr = _drive(scenario, "dead_reckoning", ss, progress) if do_dr else None
    body, truths = [], []
    for leg in drive.legs:
        for r in leg.records:
            (truths if isinstance(r, Truth) else body).append(r)
    # legs share their boundary pose: keep one TRUTH per time
    uniq, last = [], None
    for r in truths:
        if last is None or r.t > last:
            uniq.append(r)
            last = r.t
    log_records = list(params) + list(drive.first_obs) + body
    truth_records = [Landmark(int(i), float(x), float(y))
                     for i, (x, y) in zip(world.landmark_ids, world.landmarks)] + uniq
    return MissionRun(scenario=scenario, world=world, slam=drive, dead_reckoning=dr,
                      slam_settings=ss, log_records=log_records, truth_records=truth_records,
                      slam_run=_slam_run(drive, ss), wall_s=time.perf_counter() - wall0)
