"""Odometry scale from the log itself: short-term tracking of static features.

Velocity commands are not measurements: a robot may turn at 0.6 or at 0.95 of the
commanded rate, depending on the robot and the day. This estimates the actual/commanded
ratios of the turn rate (``omega_scale``) and of the speed (``v_scale``) **without
ground truth and without landmark ids**, from what the filter itself sees:

A static feature sighted at (r₁, b₁) at t₁ is, after the odometry increment
(Δx, Δy, Δθ) from t₁ to t₂ with scales (k_v, k_ω), predicted at
q = R(−Δθ)(p₁ − Δxy) with p₁ = r₁(cos b₁, sin b₁). Every pair of sightings less than
``max_dt_s`` apart is a candidate; most pair two different features and fit no scale,
the pairs of one feature fit the true one. The scales minimise the sum over all pairs
of a truncated quadratic, min(d², c²) with d² = (ν_b/σ_b)² + (ν_r/σ_r)² — the count of
pairs the scale explains, weighted by how well (a robust M-estimate; wrong pairings
cost the constant c² whatever the scale). k_ω is found on a grid over
[``omega_min``, ``omega_max``], then k_v on a grid at that k_ω, then k_ω again, each
refined on a finer grid. During rotations the bearings move by −Δθ, so k_ω is well
determined whenever the robot turns with a feature in view; k_v from the range change
and the parallax while driving, less sharply.

k_v is fitted on the pairs with less than ``straight_rad`` of commanded turn between
them (up to ``straight_dt_s`` apart): through turns the speed is confounded with the
turn (on MRCLAM Dataset 1 all pairs give k_v 0.74-1.04, straight ones 0.99-1.08
against Vicon's 1.02-1.04). The result records how many pairs support each scale.
"""

from __future__ import annotations

import math
from itertools import product

import numpy as np

from ..geometry import wrap_angle

__all__ = ["calibrate", "calibrate_log", "calibrate_mrclam", "fit_scales", "fit_turn_noise",
           "with_curvature", "CALIBRATION_DEFAULTS"]

#: Tracking model: σ of the bearing and range residual of a pair (two sightings plus
#: a short stretch of odometry), the truncation c², and the search ranges.
CALIBRATION_DEFAULTS = {
    "max_dt_s": 2.0,          # pairs for omega_scale
    "straight_dt_s": 5.0,     # pairs for v_scale ...
    "straight_rad": 0.02,     # ... with less commanded turn than this between them
    "sigma_b_rad": 0.05,
    "sigma_r_m": 0.3,
    "trunc_d2": 9.0,
    "omega_min": 0.3,
    "omega_max": 2.0,
    "v_min": 0.6,
    "v_max": 1.6,
    "max_pairs": 40000,       # per set, evenly thinned beyond (speed; deterministic)
    "max_lag_s": 0.6,         # command lag searched (calibrate)
    "max_tau_s": 1.0,         # drive time constant searched (calibrate)
    "turn_coef_max": 2.5,     # speed lost per rad/s of turn, s/rad, searched
    "curvature_max": 0.15,    # |κ|, rad per metre driven, searched (8.6°/m)
}


class _Model:
    """Dead reckoning at the sighting times as a function of the scales."""

    def __init__(self, odo, t_s, turn_coef=0.0):
        t, v, w = odo[:, 0], odo[:, 1], odo[:, 2]
        v = v * turn_speed_factor(w, turn_coef)
        dt = np.diff(t)
        self.t = t
        self.v, self.w, self.dt = v[:-1], w[:-1], dt
        th = np.concatenate([[0.0], np.cumsum(self.w * dt)])     # commanded heading
        self.th_cmd = th
        self.th_mid = th[:-1] + 0.5 * self.w * dt
        self.ts = t_s
        self.th_s = np.interp(t_s, t, th)
        # distance travelled (k_v = 1): a curvature bias turns the robot κ rad per metre
        sd = np.concatenate([[0.0], np.cumsum(self.v * dt)])
        self.s_mid = sd[:-1] + 0.5 * self.v * dt
        self.s_s = np.interp(t_s, t, sd)
        # positions on blocks of 5 samples (0.1 s on MRCLAM's grid): the heading's
        # change within a block is second order in the position, and 5x cheaper
        B = 5
        m = (self.v.size // B) * B
        sv = (self.v * dt)[:m].reshape(-1, B)
        self.b_sv = sv.sum(axis=1)
        w = np.where(self.b_sv != 0, self.b_sv, 1.0)
        self.b_th = np.where(self.b_sv != 0, (sv * self.th_mid[:m].reshape(-1, B)).sum(axis=1) / w,
                             self.th_mid[:m].reshape(-1, B).mean(axis=1))
        self.b_s = np.where(self.b_sv != 0, (sv * self.s_mid[:m].reshape(-1, B)).sum(axis=1) / w,
                            self.s_mid[:m].reshape(-1, B).mean(axis=1))
        self.b_t = t[:m + 1:B]
        self.tail = (self.v * dt)[m:], self.th_mid[m:], t[m:], self.s_mid[m:]

    def heading(self, kw, kappa=0.0):
        """Modelled heading at the sighting times: k_ω · commanded + κ · distance."""
        return kw * self.th_s + kappa * self.s_s

    def positions(self, kw, kappa=0.0):
        """Positions (k_v = 1) at the sighting times."""
        a = kw * self.b_th + kappa * self.b_s
        x = np.concatenate([[0.0], np.cumsum(self.b_sv * np.cos(a))])
        y = np.concatenate([[0.0], np.cumsum(self.b_sv * np.sin(a))])
        tv, tth, tt, ts_ = self.tail
        if tv.size:
            ta = kw * tth + kappa * ts_
            x = np.concatenate([x, x[-1] + np.cumsum(tv * np.cos(ta))])
            y = np.concatenate([y, y[-1] + np.cumsum(tv * np.sin(ta))])
            tb = np.concatenate([self.b_t, tt[1:]])
        else:
            tb = self.b_t
        return np.interp(self.ts, tb, x), np.interp(self.ts, tb, y)


def turn_speed_factor(w, turn_coef):
    """Actual/commanded speed while turning at commanded ``w``: max(0, 1 - c·|w|).

    Differential-drive robots lose speed in turns (MRCLAM, against Vicon: 1.03-1.05 of
    the command straight, 0.89-0.90 at 0.05-0.2 rad/s, 0.60-0.70 at 0.2-0.5 rad/s on
    all ten robots of Datasets 1 and 2).
    """
    return np.clip(1.0 - float(turn_coef) * np.abs(np.asarray(w, float)), 0.0, None)


def response(odo, lag_s=0.0, tau_s=0.0):
    """Commands as the drive executes them: a first-order response (``tau_s``), then
    a dead time (``lag_s``). ``odo`` is (t, v, ω) rows; a new array is returned.

    The drive is at rest when the log begins (as the dead time assumes: nothing acts
    before the first command does). A first command that is not zero is then reached
    only after τ; started at that command instead, a simulated robot that turns at
    0.6 rad/s from its first record began ω·τ (up to 17°) off in heading.
    """
    from .odometry import first_order_response
    o = np.array(odo, float)
    if tau_s > 0:
        o[:, 1:] = first_order_response(o[:, 0], o[:, 1:], tau_s, initial=0.0)
    o[:, 0] += lag_s
    return o


def _sightings_in(odo, sightings):
    """(t, range, bearing) rows time-sorted (stable), inside the odometry's span."""
    sg = np.asarray(sightings, float).reshape(-1, 3)
    sg = sg[np.argsort(sg[:, 0], kind="stable")]
    return sg[(sg[:, 0] >= odo[0, 0]) & (sg[:, 0] <= odo[-1, 0])]


def _pairs(t, max_dt):
    """Index pairs (i, j), t_i < t_j <= t_i + max_dt (t sorted)."""
    hi = np.searchsorted(t, t + max_dt, side="right")
    lo = np.searchsorted(t, t, side="right")
    cnt = np.maximum(hi - lo, 0)
    I = np.repeat(np.arange(t.size), cnt)
    start = np.cumsum(cnt) - cnt
    J = np.arange(int(cnt.sum())) - np.repeat(start, cnt) + np.repeat(lo, cnt)
    return I, J.astype(np.int64)


def _residual_d2(model, I, J, r, b, kv, kw, pos, sb, sr, kappa=0.0):
    nb, nr = _residuals(model, I, J, r, b, kv, kw, pos, kappa)
    return (nb / sb) ** 2 + (nr / sr) ** 2


def _residuals(model, I, J, r, b, kv, kw, pos, kappa=0.0):
    """Bearing and range residuals of pairs (I, J): sighting J against sighting I
    carried along the odometry at scales (kv, kw) and curvature bias ``kappa``."""
    xs, ys = pos
    th = model.heading(kw, kappa)
    th_i = th[I]
    dth = th[J] - th[I]
    dx, dy = kv * (xs[J] - xs[I]), kv * (ys[J] - ys[I])
    c, s = np.cos(th_i), np.sin(th_i)
    ddx, ddy = c * dx + s * dy, -s * dx + c * dy          # in the frame at t_i
    px = r[I] * np.cos(b[I]) - ddx
    py = r[I] * np.sin(b[I]) - ddy
    c2, s2 = np.cos(dth), np.sin(dth)
    qx, qy = c2 * px + s2 * py, -s2 * px + c2 * py
    nb = wrap_angle(b[J] - np.arctan2(qy, qx))
    nr = r[J] - np.hypot(qx, qy)
    return nb, nr


def calibrate(odo, sightings, *, lag_s="auto", tau_s=0.0, turn_coef=0.0, curvature=0.0,
              noise=False, **options):
    """Estimate ``omega_scale``, ``v_scale``, the drive's response and the speed lost
    in turns from a log.

    The drive executes a command through a first-order response with time constant
    ``tau_s`` (it reaches a step to 63 % after ``tau_s``), ``lag_s`` after its time
    stamp (a first-order-plus-dead-time model). Either or both may be ``"auto"``: found
    on a 0.2 s grid over [0, ``max_lag_s``] (lag) × [0, ``max_tau_s``] (time constant),
    refined around the best to 0.1 s and then 0.05 s, as the values that minimise the
    objective over all pairs (on thinned pairs, with the turn scale re-fitted at each);
    the scales are then fitted at them. On MRCLAM Datasets 1 and 2 the two trade off
    along a ridge (a dead time of 0.3 s and a time constant of 0.2-0.4 s explain the
    sightings about equally well); fitted at neither, the turn scale comes out
    0.03-0.10 low, because pairs at the start of a turn see less turn than commanded.
    Searching both matters where both are present: on 50 simulated recordings drawing
    both, known-ids RMS median 0.35 m with the time constant alone, 0.13 m with both.

    Parameters
    ----------
    odo, sightings, **options
        As :func:`fit_scales`.
    lag_s, tau_s : float or "auto"
        Dead time and time constant, s.
    turn_coef, curvature : float or "auto"
        As :func:`fit_scales` (the dead time and time constant are searched at
        ``curvature`` 0 when it is "auto": it barely moves the pairs through turns).
    noise : bool
        Also estimate the turn noise at the fitted model (:func:`fit_turn_noise`).

    Returns
    -------
    dict
        :func:`fit_scales`'s result plus ``lag_s`` and ``tau_s`` (s) and
        ``response_objective`` (``"lag,tau"`` -> objective, per pair of values tried);
        with ``noise``, :func:`fit_turn_noise`'s keys too.
    """
    odo = np.asarray(odo, float)
    top = {"lag": float(options.pop("max_lag_s", CALIBRATION_DEFAULTS["max_lag_s"])),
           "tau": float(options.pop("max_tau_s", CALIBRATION_DEFAULTS["max_tau_s"]))}
    given = {"lag": lag_s, "tau": tau_s}
    free = [k for k in ("lag", "tau") if given[k] == "auto"]
    fixed = {k: (0.0 if given[k] == "auto" else float(given[k])) for k in given}
    tried = {}
    if free:
        cheap = dict(options, max_pairs=8000, fit_v=False, omega_search="bounded",
                     curvature=0.0 if curvature == "auto" else curvature)
        # the turn scale over the full range once; each value then searches near it
        kw0 = fit_scales(response(odo, 0.0, 0.2), sightings,
                         **dict(cheap, omega_search="grid"))["omega_scale"]
        if kw0 is not None:
            lo = max(CALIBRATION_DEFAULTS["omega_min"], kw0 - 0.15)
            cheap.update(omega_min=lo, omega_max=kw0 + 0.15)
        responses = {}

        def obj(p):
            key = (round(p.get("lag", fixed["lag"]), 3), round(p.get("tau", fixed["tau"]), 3))
            if key not in tried:
                if key[1] not in responses:     # a lag only shifts time: one filter per tau
                    responses[key[1]] = response(odo, 0.0, key[1])
                o = responses[key[1]].copy()
                o[:, 0] += key[0]
                tried[key] = fit_scales(o, sightings, **cheap)["objective_all"]
            return tried[key]

        # coarse grid over the free ones, then 3^d neighbourhoods at finer steps
        coarse = product(*[np.arange(0.0, top[k] + 1e-9, 0.2) for k in free])
        best = min((dict(zip(free, v)) for v in coarse), key=obj)
        for step in (0.1, 0.05):
            near = product(*[(best[k] - step, best[k], best[k] + step) for k in free])
            best = min((dict(zip(free, v)) for v in near
                        if all(-1e-9 <= x <= top[k] + 1e-9 for k, x in zip(free, v))), key=obj)
        fixed.update({k: max(0.0, float(v)) for k, v in best.items()})
        if kw0 is not None:
            options = dict(options, omega_min=cheap["omega_min"], omega_max=cheap["omega_max"])
    executed = response(odo, fixed["lag"], fixed["tau"])
    out = fit_scales(executed, sightings, turn_coef=turn_coef, curvature=curvature,
                     **options)
    out["lag_s"] = round(float(fixed["lag"]), 3)
    out["tau_s"] = round(float(fixed["tau"]), 3)
    out["response_objective"] = {f"{k[0]:g},{k[1]:g}": v for k, v in sorted(tried.items())}
    if noise:
        out.update(fit_turn_noise(executed, sightings,
                                  omega_scale=out["omega_scale"] or 1.0,
                                  v_scale=out["v_scale"] or 1.0,
                                  turn_coef=out["v_turn_coef"] or 0.0,
                                  curvature=out["curvature_rad_m"] or 0.0))
    return out


def fit_scales(odo, sightings, *, fit_v=True, turn_coef=0.0, curvature=0.0,
               omega_search="grid", **options):
    """Estimate ``omega_scale`` and ``v_scale`` from odometry commands and sightings.

    Parameters
    ----------
    odo : ndarray, shape (K, 3)
        (t s, v m/s, ω rad/s) command samples, each held until the next.
    sightings : ndarray, shape (M, 3)
        (t s, range m, bearing rad) of static features, no ids, time-sorted.
    fit_v : bool
        Fit ``v_scale`` (else 1).
    turn_coef : float or "auto"
        The speed lost in turns (:func:`turn_speed_factor`); "auto" fits it on the
        pairs through turns, after the scales, on [0, ``turn_coef_max``].
    curvature : float or "auto"
        A turn of κ rad per metre driven that the commands do not give (unequal wheel
        radii make a robot curve when commanded straight); "auto" fits it on the
        straight pairs, after the speed scale, on [−``curvature_max``, +``curvature_max``].
    omega_search : {"grid", "bounded"}
        The turn scale by nested grids (robust to several minima), or by bounded Brent
        search to 5e-4 (a few times cheaper; for a narrow range around a known value).
    **options
        Overrides of :data:`CALIBRATION_DEFAULTS`.

    Returns
    -------
    dict
        ``omega_scale``, ``v_scale`` (actual / commanded), ``v_turn_coef``,
        ``curvature_rad_m`` (κ; None when fitted with no straight pair), ``pairs`` (candidates),
        ``inliers`` (pairs with d² < c² at the estimate), ``turning_inliers`` (those
        with a commanded heading change > 0.1 rad: the support of ``omega_scale``),
        ``objective_per_pair`` and the settings used. ``omega_scale`` is None when no
        pair spans a turn (nothing to estimate it from; the caller keeps 1).
    """
    o = dict(CALIBRATION_DEFAULTS)
    o.update({k: float(v) for k, v in options.items() if v is not None})
    o.pop("max_lag_s", None)
    o.pop("max_tau_s", None)
    odo = np.asarray(odo, float)
    sg = _sightings_in(odo, sightings)
    ts, r, b = sg[:, 0], sg[:, 1], sg[:, 2]
    I, J = _pairs(ts, max(o["max_dt_s"], o["straight_dt_s"]))
    fit_c = turn_coef == "auto"
    c_now = 0.0 if fit_c else float(turn_coef)
    fit_k = curvature == "auto"
    k_now = 0.0 if fit_k else float(curvature)
    models = {}

    def model_c(c):
        k = round(c, 6)
        if k not in models:
            models[k] = _Model(odo, ts, c)
        return models[k]

    model = model_c(c_now)
    # pairs with no motion between them fit every scale: they only cost time
    moved = (np.abs(model.th_s[J] - model.th_s[I]) > 1e-3) | (
        np.abs(np.interp(ts[J], odo[:, 0], np.cumsum(np.abs(odo[:, 1]) * np.r_[0, np.diff(
            odo[:, 0])])) - np.interp(ts[I], odo[:, 0], np.cumsum(
                np.abs(odo[:, 1]) * np.r_[0, np.diff(odo[:, 0])]))) > 1e-3)
    # the objective over every pair up to max_dt_s apart (thinned): compares lags
    all_w = np.flatnonzero(ts[J] - ts[I] <= o["max_dt_s"])
    if all_w.size > int(o["max_pairs"]):
        all_w = all_w[np.linspace(0, all_w.size - 1, int(o["max_pairs"])).astype(np.int64)]
    I0, J0 = I[all_w], J[all_w]
    I, J = I[moved], J[moved]
    dts = ts[J] - ts[I]
    dth_c = np.abs(model.th_s[J] - model.th_s[I])
    # omega: pairs through a turn (the others barely depend on it)
    sets = {"w": (dts <= o["max_dt_s"]) & (dth_c >= o["straight_rad"]),
            "v": (dts <= o["straight_dt_s"]) & (dth_c < o["straight_rad"])}
    cap = int(o["max_pairs"])
    for key, msk in sets.items():
        idx = np.flatnonzero(msk)
        if idx.size > cap:
            keep = idx[np.linspace(0, idx.size - 1, cap).astype(np.int64)]
            msk = np.zeros_like(msk)
            msk[keep] = True
            sets[key] = msk
    sb, sr, c2 = o["sigma_b_rad"], o["sigma_r_m"], o["trunc_d2"]
    cache = {}

    def pos(kw, c, kappa=None):
        kappa = k_now if kappa is None else kappa
        k = (round(kw, 6), round(c, 6), round(kappa, 7))
        if k not in cache:
            cache[k] = model_c(c).positions(kw, kappa)
        return cache[k]

    sub = {k: (I[m], J[m]) for k, m in sets.items()}

    def cost(kv, kw, which, c=None, kappa=None):
        c = c_now if c is None else c
        kappa = k_now if kappa is None else kappa
        Ii, Jj = sub[which]
        d2 = _residual_d2(model_c(c), Ii, Jj, r, b, kv, kw, pos(kw, c, kappa), sb, sr,
                          kappa)
        return float(np.sum(np.minimum(d2, c2)))

    def search(f, lo, hi, steps):
        if hi - lo < 0.5:                     # a narrow range: skip the coarsest step
            steps = steps[1:] if len(steps) > 2 else steps
        best = None
        for step in steps:
            grid = np.arange(lo, hi + 0.5 * step, step)
            vals = np.array([f(g) for g in grid])
            best = float(grid[int(np.argmin(vals))])
            lo, hi = max(lo, best - 2 * step), min(hi, best + 2 * step)
        return best

    out = {"pairs": int(I.size), "settings": o}
    turning = sets["w"] & (dth_c > 0.1)
    if not (sets["w"].any() or sets["v"].any()):
        out.update(omega_scale=None, v_scale=None, v_turn_coef=None,
                   curvature_rad_m=None if fit_k else k_now, inliers=0, turning_inliers=0,
                   straight_inliers=0, objective_all=float(c2))
        return out
    kv = kw = 1.0
    if sets["w"].any() and omega_search == "bounded":
        from scipy.optimize import minimize_scalar
        kw = float(minimize_scalar(lambda w: cost(kv, w, "w"), method="bounded",
                                   bounds=(o["omega_min"], o["omega_max"]),
                                   options={"xatol": 5e-4}).x)
    elif sets["w"].any():
        kw = search(lambda w: cost(kv, w, "w"), o["omega_min"], o["omega_max"],
                    (0.04, 0.008, 0.002, 0.001))
    lo_all, hi_all = CALIBRATION_DEFAULTS["omega_min"], CALIBRATION_DEFAULTS["omega_max"]
    if sets["w"].any() and ((kw < o["omega_min"] + 0.005 and o["omega_min"] > lo_all) or
                            (kw > o["omega_max"] - 0.005 and o["omega_max"] < hi_all)):
        # on the edge of a narrowed window: the scale is outside it (a window around a
        # first guess at another drive delay; simulated seed 9 was clipped at 0.94 for
        # a true 1.07), so search the whole range
        kw = search(lambda w: cost(kv, w, "w"), min(lo_all, o["omega_min"]),
                    max(hi_all, o["omega_max"]), (0.04, 0.008, 0.002, 0.001))
        o["omega_min"], o["omega_max"] = min(lo_all, o["omega_min"]), max(hi_all, o["omega_max"])
    if sets["v"].any() and fit_v:
        # straight stretches only: while turning the speed is confounded with the turn
        kv = search(lambda v: cost(v, kw, "v"), o["v_min"], o["v_max"],
                    (0.02, 0.004, 0.001))
    if sets["v"].any() and fit_k:
        # on the straight pairs the bearings drift by κ per metre; then the speed again
        k_now = search(lambda k: cost(kv, kw, "v", kappa=k), -o["curvature_max"],
                       o["curvature_max"], (0.01, 0.002, 0.0005))
        if fit_v:
            kv = search(lambda v: cost(v, kw, "v"), max(o["v_min"], kv - 0.04),
                        min(o["v_max"], kv + 0.04), (0.004, 0.001))
    if sets["v"].any() and (fit_v or fit_k):
        if sets["w"].any():
            kw = search(lambda w: cost(kv, w, "w"), max(o["omega_min"], kw - 0.02),
                        min(o["omega_max"], kw + 0.02), (0.002, 0.001))
    if fit_c and sets["w"].any():
        # the speed through turns, at the straight-line speed scale, then the turn again
        c_now = search(lambda c: cost(kv, kw, "w", c), 0.0, o["turn_coef_max"],
                       (0.1, 0.02, 0.005))
        kw = search(lambda w: cost(kv, w, "w"), max(o["omega_min"], kw - 0.04),
                    min(o["omega_max"], kw + 0.04), (0.004, 0.001))
    fin = model_c(c_now)
    d2 = _residual_d2(fin, I, J, r, b, kv, kw, pos(kw, c_now), sb, sr, k_now)
    d2a = _residual_d2(fin, I0, J0, r, b, kv, kw, pos(kw, c_now), sb, sr, k_now)
    out["objective_all"] = float(np.mean(np.minimum(d2a, c2))) if d2a.size else 0.0
    inl = d2 < c2
    out.update(omega_scale=round(kw, 3), v_scale=round(kv, 3), v_turn_coef=round(c_now, 3),
               curvature_rad_m=round(k_now, 4),
               inliers=int((inl & sets["w"]).sum()),
               turning_inliers=int((inl & turning).sum()),
               straight_inliers=int((inl & sets["v"]).sum()),
               objective_per_pair=float(np.mean(np.minimum(d2, c2))))
    if out["turning_inliers"] == 0:
        out["omega_scale"] = None
        if fit_c:
            out["v_turn_coef"] = None
    if out["straight_inliers"] == 0:
        out["v_scale"] = None
        if fit_k:
            out["curvature_rad_m"] = None
    return out


def fit_turn_noise(odo, sightings, *, omega_scale, v_scale=1.0, turn_coef=0.0,
                   curvature=0.0, sigma_omega_radps=0.05, max_dt_s=None, range_gate_m=1.0):
    """The turn-rate noise of the odometry, from the log: ``sigma_omega_frac`` of the
    loader's model (std per sample = ``sigma_omega_radps`` + frac·|ω|, white).

    Over the pairs of sightings up to ``max_dt_s`` apart (as for the turn scale), at
    the fitted scales, the bearing residual of a pair of one feature is
    N(0, 2σ_b² + Σ_k (σ₀ + f·|ω_k|)² p Δt_k) over the samples between them (p the
    sampling period: the loader's per-sample variance scaled to the step). A pair of
    two different features fits nothing, so the residuals are a mixture of that normal
    and a uniform on (−π, π]; f, σ_b and the mixing weight are its maximum-likelihood
    values (Nelder–Mead from three starts). Pairs whose range residual exceeds
    ``range_gate_m`` are dropped first (different features, mostly).

    Why: a drive's short-term turn error differs by robot and by log (MRCLAM Dataset 1,
    fitted this way: 2.0–2.2, as found against Vicon; a simulated drive with 5 %
    command noise: 0.2–0.3), and the filter's association gates are made of it.

    Parameters
    ----------
    odo : ndarray, shape (K, 3)
        (t, v, ω) as the drive executes them (:func:`response` applied), unscaled.
    sightings : ndarray, shape (M, 3)
        (t, range, bearing), time-sorted, no ids.
    omega_scale, v_scale, turn_coef, curvature : float
        The fitted odometry model.

    Returns
    -------
    dict
        ``sigma_omega_frac`` (None without pairs through turns), ``sigma_pair_b_rad``
        (σ_b), ``pair_inlier_fraction``, ``noise_pairs`` (pairs used), ``turning_noise_pairs``.
    """
    from scipy.optimize import minimize
    odo = np.asarray(odo, float)
    sg = _sightings_in(odo, sightings)
    max_dt = CALIBRATION_DEFAULTS["max_dt_s"] if max_dt_s is None else float(max_dt_s)
    out = {"sigma_omega_frac": None, "sigma_pair_b_rad": None, "pair_inlier_fraction": None,
           "noise_pairs": 0, "turning_noise_pairs": 0}
    if len(sg) < 2 or len(odo) < 2:
        return out
    o = np.array(odo)
    o[:, 1] *= float(v_scale)
    model = _Model(o, sg[:, 0], turn_coef)
    I, J = _pairs(sg[:, 0], max_dt)
    kw = float(omega_scale)
    kap = float(curvature) / float(v_scale)     # κ is per metre of unscaled command
    nb, nr = _residuals(model, I, J, sg[:, 1], sg[:, 2], 1.0, kw, model.positions(kw, kap),
                        kap)
    # Σ over the samples between the two sightings of p·Δt and of |ω| p Δt, ω² p Δt
    t = o[:, 0]
    dt = np.diff(t)
    per = float(np.median(dt))
    w = np.abs(kw * o[:-1, 2])
    cum = [np.r_[0.0, np.cumsum(x * per * dt)] for x in (np.ones_like(w), w, w * w)]
    a0, a1, a2 = (np.interp(sg[J, 0], t, c) - np.interp(sg[I, 0], t, c) for c in cum)
    keep = (sg[J, 0] > sg[I, 0]) & (np.abs(nr) < range_gate_m) & np.isfinite(nb)
    nb, a0, a1, a2 = nb[keep], a0[keep], a1[keep], a2[keep]
    turning = np.abs(kw * (model.th_s[J] - model.th_s[I]))[keep] > 0.1
    out["noise_pairs"], out["turning_noise_pairs"] = int(nb.size), int(turning.sum())
    if not turning.any():
        return out
    s0 = float(sigma_omega_radps)
    nb2 = nb * nb

    def nll(p):
        f, sb, pi = abs(p[0]), math.exp(p[1]), 1.0 / (1.0 + math.exp(-p[2]))
        v = 2.0 * sb * sb + s0 * s0 * a0 + 2.0 * s0 * f * a1 + f * f * a2
        g = np.exp(-0.5 * nb2 / v) / np.sqrt(2.0 * math.pi * v)
        return -float(np.sum(np.log(pi * g + (1.0 - pi) / (2.0 * math.pi))))

    best = min((minimize(nll, [f0, math.log(0.02), 1.0], method="Nelder-Mead",
                         options={"maxiter": 4000, "xatol": 1e-5, "fatol": 1e-7})
                for f0 in (0.3, 1.0, 3.0)), key=lambda r: r.fun)
    f, lsb, lo = best.x
    out.update(sigma_omega_frac=round(abs(float(f)), 3),
               sigma_pair_b_rad=float(f"{math.exp(float(lsb)):.3g}"),   # 3 significant digits
               pair_inlier_fraction=round(1.0 / (1.0 + math.exp(-float(lo))), 3))
    return out


def with_curvature(cal: dict, odo, sightings, turn_coef=0.0) -> dict:
    """``cal`` (a :func:`calibrate` result, kept as it is: the loader's default model
    has no curvature bias) plus the curvature bias fitted at its drive model and
    turn scale, at the speed scale 1 the loader keeps by default (the two trade off
    through the straight pairs' parallax: Dataset 2 robot 4 gives -0.043 rad/m at 1,
    -0.026 at its fitted 1.15): ``curvature_rad_m`` (None without straight pairs).
    ``--loader curvature_rad_m=auto`` fits it inside :func:`calibrate` instead, the
    turn scale re-fitted after it, so its value differs a little (Dataset 1 robot 5:
    -0.085 rad/m here, -0.0875 there)."""
    kw = cal.get("omega_scale")
    if kw is None:
        return dict(cal, curvature_rad_m=None)
    o = response(np.asarray(odo, float), cal["lag_s"], cal["tau_s"])
    k = fit_scales(o, sightings, fit_v=False, turn_coef=turn_coef, curvature="auto",
                   omega_search="bounded", omega_min=max(0.3, kw - 0.05),
                   omega_max=kw + 0.05)
    return dict(cal, curvature_rad_m=k["curvature_rad_m"])


def calibrate_log(path) -> dict:
    """:func:`calibrate` on an event log: ODOM held over its span as (t, v, ω), OBS as
    (t, range, bearing); ids and any TRUTH are not used.

    Raises
    ------
    InputError
        A malformed log (file and line named), or one without ODOM and OBS records.
    """
    from ..errors import InputError
    from ..io.eventlog import read_log
    from ..types import Obs, Odom

    t_prev, odo, obs = None, [], []
    for r in read_log(path, require=("ODOM", "OBS")):
        if isinstance(r, Odom):
            if t_prev is not None and r.t > t_prev:
                dt = r.t - t_prev
                d = r.delta
                s = float(np.hypot(d[0], d[1])) * (1.0 if d[0] >= 0 else -1.0)
                odo.append((t_prev, s / dt, float(d[2]) / dt))
            t_prev = r.t
        elif isinstance(r, Obs):
            obs.append((r.t, r.range, r.bearing))
    if len(odo) < 2 or not obs:
        raise InputError("need ODOM records and OBS records to calibrate", path=str(path))
    odo.append((t_prev, 0.0, 0.0))
    odo, obs = np.array(odo), np.array(obs)
    return with_curvature(calibrate(odo, obs, lag_s="auto", tau_s="auto", noise=True),
                          odo, obs)


def calibrate_mrclam(folder, robots=()) -> dict:
    """:func:`calibrate` for robots of an MRCLAM folder (default: every robot).

    Only landmark sightings are used (other robots move); their ids are not.

    Returns
    -------
    dict
        ``"robotN"`` → the :func:`calibrate` result.
    """
    from ..errors import InputError
    from .base import need_folder
    from .mrclam import DEFAULTS, _read_robot, read_subjects, robots_in

    folder = need_folder(folder)
    found = robots_in(folder)
    if not found:
        raise InputError("no RobotN_Odometry.dat here: not an MRCLAM dataset folder",
                         path=str(folder))
    for r in robots:
        if r not in found:
            raise InputError(f"no robot {r} here (robots found: "
                             f"{', '.join(map(str, found))})", path=str(folder), key="robot")
    b2s, lm_s, _ = read_subjects(folder)
    out = {}
    for r in robots or found:
        odo, mea, _ = _read_robot(folder, r)
        subj = np.array([b2s.get(int(b), -1) for b in mea[:, 1]], int)
        m = mea[np.isin(subj, lm_s)]
        # the loader's drive model: time constant from the log, the robots' turn loss
        sg = m[:, [0, 2, 3]]
        c = calibrate(odo, sg, lag_s="auto", tau_s="auto",
                      turn_coef=DEFAULTS["v_turn_coef"], noise=True)
        out[f"robot{r}"] = with_curvature(c, odo, sg, turn_coef=DEFAULTS["v_turn_coef"])
    return out
