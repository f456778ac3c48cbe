"""EKF-SLAM as in chapter 2 of the thesis, with O(N²) updates in a preallocated buffer.

State x_a = [x_r; x_m] (3 + 2n,), covariance P_a = [[P_r, P_rm], [P_rmᵀ, P_m]], both
kept in buffers with spare capacity that double when full.

* predict (§2.3) touches the robot block only: P_r ← G P_r Gᵀ + G_δ P_δ G_δᵀ at once,
  while P_rm ← G P_rm is deferred — successive predictions only left-multiply P_rm,
  and their product keeps the form I + u e₃ᵀ (two running sums), applied once when an
  update or an augmentation needs the cross block. A prediction costs O(1).
* storage: only the upper triangle of P (i ≤ j) and the robot block P[:3, :3] are kept
  exact between updates; the lower triangle is mirrored on demand (:attr:`EkfSlam.cov`,
  Joseph form, landmark removal). That halves the memory traffic of the O(N²) update.
* update (§2.4.1): H touches five columns per observation; P Hᵀ is gathered from those
  columns, S = H P Hᵀ + R, W = P Hᵀ L⁻ᵀ with S = L Lᵀ, then x += W L⁻¹ν and
  P -= W Wᵀ in place (one pass; see :mod:`.kernels`, one compiled call per scan
  with numba), never a dense (I − KH)P.
  Joseph form optional. Batch (one stacked update per time step) or sequential.
* augmentation (§2.4.2): with ∇g_xr and ∇g_z, O(N).
* association (§2.4.3): χ²(2) gate, Bailey's second gate, NN or JCBB, or known ids.
* FEJ option (``fej``): Jacobians at each landmark's first estimate and from the
  predicted previous position (Huang, Mourikis & Roumeliotis 2008), so the global
  heading stays unobservable; the same kernels, given a linearisation-point array.
* range calibration options (``range_bias_std_m``, ``range_scale_std``): a constant
  range offset b and a scale error s (range = (1 + s)·distance + b), one state each,
  kept last (from index 3 + 2n); :mod:`.kernels.range_bias` adds their terms around
  the kernels. The public views (``state``, ``cov``, ``belief()``) stay the pose and
  the map; :attr:`EkfSlam.range_bias` is (b, σ_b), :attr:`EkfSlam.range_scale`
  (1 + s, σ_s).
* turn-scale option (``turn_scale_std``): the odometry's dθ read as (1 + e)·dθ, with
  e a state (a random walk with ``turn_scale_walk``) kept after the bias, at the
  very end. The measurements do not see e, so every update kernel runs unchanged;
  predict keeps P_r,e exact (O(1)) and the deferred cross block gains one running
  vector: P_rm ← Π P_rm + h P_em with h ← G h + (0, 0, dθ) per prediction.
  :attr:`EkfSlam.turn_scale` is (1 + e, σ_e).
* right-invariant option (``invariant``): after each update the correction is redone
  on the group SE_{1+n}(2) and P is carried to the new estimate (``_retract``, a
  rank-2 congruence, O(N²)); predict and the update kernels are shared with the
  standard form, which is the same filter in other error coordinates (Barrau &
  Bonnabel 2015).
"""

from __future__ import annotations

import contextlib
import math
from dataclasses import dataclass
from typing import NamedTuple, Sequence

import numpy as np

from ..config.slam import SlamSettings
from ..errors import InputError
from ..geometry import wrap_angle
from ..models.motion import odometry_step
from ..models.noise import odometry_cov
from ..types import Odom
from . import kernels as _kern
from . import scale_gauge as _gauge
from .kernels import range_bias as _rb
from .association import jcbb, jcbb_scan, nearest_neighbour
from .tracks import TentativeTracks

__all__ = ["EkfSlam", "Decision", "Belief", "decision_ids", "DEFAULT_SIGMA_RANGE_M", "DEFAULT_SIGMA_BEARING_RAD"]

DEFAULT_SIGMA_RANGE_M = 0.1
DEFAULT_SIGMA_BEARING_RAD = 0.0175


@dataclass(frozen=True, slots=True)
class Decision:
    """What the filter did with one observation of a time step.

    Attributes
    ----------
    index : int
        Row of the observation in the ``z`` given to :meth:`EkfSlam.update`.
    kind : str
        ``"matched"`` (fused with a landmark), ``"new"`` (started a landmark),
        ``"ambiguous"`` (unmatched but inside the second gate: dropped),
        ``"tentative"`` (would start a landmark, held as a tentative track instead;
        see ``tentative_after``),
        ``"dropped"`` (unknown id in known mode, or closer than ``min_range_m``),
        ``"outlier"`` (known ids: beyond ``outlier_gate_prob``, not fused).
    landmark_id : int or None
        The landmark matched or created.
    d2 : float
        Mahalanobis distance² (the NIS) of the match, or of the nearest landmark for
        unmatched observations (inf if the map is empty).
    """
    index: int
    kind: str
    landmark_id: int | None
    d2: float


class Belief(NamedTuple):
    """Read-only views of an :class:`EkfSlam` belief (see :meth:`EkfSlam.belief`).

    Attributes
    ----------
    t : float
        Time of the last predict or update, s.
    state : ndarray, shape (3 + 2n,)
        x_a = [x, y, θ, m1x, m1y, ...], m and rad.
    cov : ndarray, shape (3 + 2n, 3 + 2n)
        P_a (full, symmetric).
    ids : ndarray, shape (n,) int
        Landmark ids in state order (provisional ones included).
    pose : ndarray, shape (3,)
    pose_cov : ndarray, shape (3, 3)
    """
    t: float
    state: np.ndarray
    cov: np.ndarray
    ids: np.ndarray
    pose: np.ndarray
    pose_cov: np.ndarray


_NO_CTX = contextlib.nullcontext()
#: x-row of every position, robot then landmarks (the scale gauge's index set)
_POS = np.r_[0, 3 + 2 * np.arange(255)]
_POS.setflags(write=False)
#: the invariant form's largest heading correction (see EkfSlam._retract)
_MAX_TURN = 0.5 * math.pi
_new = object.__new__
_set_index, _set_kind = Decision.index.__set__, Decision.kind.__set__
_set_lid, _set_d2 = Decision.landmark_id.__set__, Decision.d2.__set__


def decision_ids(decisions, k: int) -> np.ndarray:
    """Landmark id per observation (matched or new), −1 otherwise, shape (k,)."""
    out = np.full(k, -1, dtype=np.int64)
    for d in decisions:
        if d.kind in ("matched", "new") and d.landmark_id is not None:
            out[d.index] = int(d.landmark_id)
    return out


def _decision(index, kind, landmark_id, d2):
    """``Decision(...)`` without the frozen dataclass's __init__ (hot path, ~2× faster)."""
    o = _new(Decision)
    _set_index(o, index)
    _set_kind(o, kind)
    _set_lid(o, landmark_id)
    _set_d2(o, d2)
    return o


class EkfSlam:
    """Incremental EKF-SLAM.

    Parameters
    ----------
    settings : SlamSettings, optional
        Association, gates, noise, update form, landmark management. ``sigma_range_m``
        and ``sigma_bearing_rad`` left ``None`` mean 0.1 m and 0.0175 rad.
    expected_steps : int, optional
        Length of the run (predictions + scans) when known: with ``kernels`` auto, a
        long run takes the compiled kernels from the start (speed only).

    Examples
    --------
    >>> ekf = EkfSlam(SlamSettings(association="known", sigma_range_m=0.1,
    ...                            sigma_bearing_rad=0.01))
    >>> ekf.predict(Odom(0.1, np.array([1.0, 0.0, 0.0]), np.diag([1e-2, 1e-2, 1e-3])))
    >>> [d.kind for d in ekf.update(0.1, np.array([[2.0, 0.0]]), ids=[7])]
    ['new']
    >>> ids, means, covs = ekf.landmarks()
    >>> ids.tolist(), means.round(6).tolist()
    ([7], [[3.0, 0.0]])
    """

    def __init__(self, settings: SlamSettings | None = None, *,
                 expected_steps: int | None = None):
        s = settings if settings is not None else SlamSettings()
        self.settings = s
        # kernel backend: chosen by problem size (auto: numpy until the state is big
        # enough, or numba from the start for a long run)
        self._kchoice = _kern.resolve_choice(s.kernels)
        self._kb = _kern.get(self._kchoice, 3, expected_steps)
        if (self._kchoice == "auto" and self._kb is _kern.NUMPY
                and (expected_steps or 0) >= _kern.AUTO_PREFETCH_STEPS):
            _kern.prefetch()
        sr = s.sigma_range_m if s.sigma_range_m is not None else DEFAULT_SIGMA_RANGE_M
        sb = s.sigma_bearing_rad if s.sigma_bearing_rad is not None else DEFAULT_SIGMA_BEARING_RAD
        self.R = np.diag([sr * sr, sb * sb])
        off = np.asarray(s.sensor_offset, float)
        self._offset = None if not off.any() else off
        self._offset_arr = off.copy()
        self._gate = s.gate_d2
        self._outlier_d2 = (s.outlier_gate_d2 if s.association == "known"
                            and s.outlier_gate_prob < 1 else None)
        self._gate2 = s.new_gate_d2
        self._noise = s.odometry_noise.model_dump()
        # range bias b and scale error s (self-calibration, ``range_bias_std_m``,
        # ``range_scale_std``): one state each, kept last (from index 3 + 2n: b, then
        # s), so the landmark layout and the kernels stay as they are
        self._hb, self._hs = s.range_bias_std_m > 0, s.range_scale_std > 0
        self._nb = int(self._hb) + int(self._hs)
        # turn-scale error e (``turn_scale_std``): after the bias, the very last state
        # (two with ``turn_scale_split``: left turns, then right turns)
        self._nturn = (2 if s.turn_scale_split else 1) if s.turn_scale_std > 0 else 0
        # speed-scale error v (``speed_scale_std``): after the turn scale(s), the
        # increment's (dx, dy) read as (1 + v)·(dx, dy); the same deferred machinery
        self._nv = 1 if s.speed_scale_std > 0 else 0
        # both scales: only their product is observable; the split is held at the
        # priors' (scale_gauge; exact about a known start, without a sensor offset)
        # (FEJ is refused with the scales, so its first estimates need no scaling)
        self._gauge = bool(s.scale_gauge and self._hs and self._nv
                           and self._offset is None)
        self._p0 = (float(s.initial_pose[0]), float(s.initial_pose[1]))
        self._ns = self._nturn + self._nv
        self._walk2 = s.turn_scale_walk ** 2
        self._t_walk: float | None = None   # last prediction's stamp (the walk's clock)
        self._nt = self._nb + self._ns
        cap = 3 + 2 * s.initial_capacity + self._nt
        self._x = np.zeros(cap)
        self._P = np.zeros((cap, cap))
        # FEJ: landmark positions the Jacobians are taken at (their first estimates),
        # and the position correction since the last prediction (see predict)
        self._xl = np.zeros(cap) if s.fej else None
        self._corr = [0.0, 0.0]
        self._x[:3] = s.initial_pose
        self._x[2] = wrap_angle(self._x[2])
        self._P[:3, :3] = np.diag(np.square(s.initial_pose_std))
        if self._hb:
            self._P[3, 3] = s.range_bias_std_m ** 2
        if self._hs:
            self._P[3 + self._hb, 3 + self._hb] = s.range_scale_std ** 2
        for k in range(self._ns):
            sd = s.turn_scale_std if k < self._nturn else s.speed_scale_std
            self._P[3 + self._nb + k, 3 + self._nb + k] = sd ** 2
        self._n = 0
        self._ids = np.zeros(s.initial_capacity, dtype=np.int64)
        self._seen = np.zeros(s.initial_capacity, dtype=np.int64)   # sightings
        self._born = np.zeros(s.initial_capacity, dtype=np.int64)   # scan of creation
        self._slot_of: dict[int, int] = {}
        self._next_id = 0
        self._ab = [0.0, 0.0]     # deferred predict Jacobian of P_rm (see predict)
        # and its turn-scale columns, 3 per scale (flat floats: copy() shares no item)
        self._h = [0.0] * (3 * self._ns)
        self._dirty = False
        self._lower_ok = True     # lower triangle of P mirrors the upper one
        self._scan = 0
        self.t = 0.0
        self.counts = {"predict": 0, "scans": 0, "obs": 0, "matched": 0, "new": 0,
                       "ambiguous": 0, "dropped": 0, "removed": 0, "jcbb_fallback": 0,
                       "updates_skipped": 0, "obs_skipped": 0, "fej_standard": 0,
                       "fej_clipped": 0, "invariant_standard": 0, "tentative": 0,
                       "duplicates": 0, "outlier": 0}
        if self._gauge:             # scale-gauge steps that could not be done
            self.counts["gauge_skipped"] = 0
        #: (t, message) of every skipped update (see :meth:`_correct`)
        self.skipped: list[tuple[float, str]] = []
        self._tracks = (TentativeTracks(s.tentative_after, s.tentative_window_s, s.gate_d2)
                        if s.tentative_after > 1 and s.association != "known" else None)
        self.nis: list[float] = []
        self.nis_t: list[float] = []

    # ------------------------------------------------------------------ views
    @property
    def kernels(self) -> str:
        """Name of the kernel backend in use now (``"numpy"`` or ``"numba"``)."""
        return self._kb.name

    @property
    def pose_view(self) -> np.ndarray:
        """Read-only view of the robot pose, shape (3,) (m, m, rad); no copy."""
        v = self._x[:3].view()
        v.flags.writeable = False
        return v

    @property
    def pose_cov_view(self) -> np.ndarray:
        """Read-only view of P_r, shape (3, 3); no copy (always exact, see the notes)."""
        v = self._P[:3, :3].view()
        v.flags.writeable = False
        return v

    def belief(self) -> Belief:
        """The whole belief as read-only views (valid until the next predict/update).

        Returns
        -------
        Belief
            ``t``, ``state`` (3 + 2n,), ``cov`` (3 + 2n, 3 + 2n), ``ids`` (n,),
            ``pose`` (3,), ``pose_cov`` (3, 3); O(N²) after an update (the lower
            triangle of P is mirrored).
        """
        ids = self._ids[:self._n].view()
        ids.flags.writeable = False
        return Belief(self.t, self.state, self.cov, ids, self.pose_view, self.pose_cov_view)

    @property
    def confirm_k(self) -> int:
        """Sightings that confirm a landmark (``confirm_after``); 0 with known ids,
        where no landmark is spurious."""
        s = self.settings
        return 0 if s.association == "known" else s.confirm_after

    @property
    def n_landmarks(self) -> int:
        """Number of landmarks in the state (provisional ones included)."""
        return self._n

    @property
    def dim(self) -> int:
        """State dimension 3 + 2n (the pose and the map; a range bias state is not in
        it: see :attr:`range_bias`)."""
        return 3 + 2 * self._n

    @property
    def _N(self) -> int:
        """Active block of the buffers: 3 + 2n, plus the bias and turn-scale states."""
        return 3 + 2 * self._n + self._nt

    @property
    def _jb(self) -> int:
        """Index of the first range-calibration state (the bias with
        ``range_bias_std_m`` > 0, else the scale)."""
        return 3 + 2 * self._n

    @property
    def _cal(self) -> tuple[int, bool, bool]:
        """(index, has bias, has scale) of the range calibration (kernels.range_bias)."""
        return 3 + 2 * self._n, self._hb, self._hs

    @property
    def _je(self) -> int:
        """Index of the (first) turn-scale error e (valid with ``turn_scale_std`` > 0)."""
        return 3 + 2 * self._n + self._nb

    @property
    def turn_scales(self) -> list[tuple[float, float]]:
        """The turn-scale estimates [(1 + e, σ_e)]: one, or with ``turn_scale_split``
        two (left turns, right turns); [] without that state."""
        je = self._je
        return [(1.0 + float(self._x[je + k]),
                 math.sqrt(max(float(self._P[je + k, je + k]), 0.0)))
                for k in range(self._nturn)]

    @property
    def turn_scale(self) -> tuple[float, float] | None:
        """The turn-scale estimate (1 + e, σ_e), or None without that state (with
        ``turn_scale_split``: the left turns'; :attr:`turn_scales` has both).

        Every odometry increment's dθ is taken as (1 + e)·dθ (``turn_scale_std`` > 0:
        e is a state, estimated from the sightings; a random walk with
        ``turn_scale_walk``)."""
        return self.turn_scales[0] if self._nturn else None

    @property
    def speed_scale(self) -> tuple[float, float] | None:
        """The speed-scale estimate (1 + v, σ_v), or None without that state.

        Every odometry increment's (dx, dy) is taken as (1 + v)·(dx, dy)
        (``speed_scale_std`` > 0)."""
        if not self._nv:
            return None
        jv = self._je + self._nturn
        return 1.0 + float(self._x[jv]), math.sqrt(max(float(self._P[jv, jv]), 0.0))

    @property
    def range_bias(self) -> tuple[float, float] | None:
        """The range-bias estimate (b, σ_b) in m, or None without that state.

        Every range is read as distance + b (``range_bias_std_m`` > 0: b is a state,
        estimated with the map and the pose from the sightings alone)."""
        if not self._hb:
            return None
        jb = self._jb
        return float(self._x[jb]), math.sqrt(max(float(self._P[jb, jb]), 0.0))

    @property
    def range_scale(self) -> tuple[float, float] | None:
        """The range-scale estimate (1 + s, σ_s), or None without that state.

        Every range is read as (1 + s)·distance (+ b with the bias state;
        ``range_scale_std`` > 0: s is a state, estimated from the sightings and the
        odometry, which sets the map's scale)."""
        if not self._hs:
            return None
        js = self._jb + int(self._hb)
        return 1.0 + float(self._x[js]), math.sqrt(max(float(self._P[js, js]), 0.0))

    @property
    def pose(self) -> np.ndarray:
        """Robot pose estimate, shape (3,), a copy (m, m, rad)."""
        return self._x[:3].copy()

    @property
    def pose_cov(self) -> np.ndarray:
        """Robot pose covariance P_r, shape (3, 3), a copy."""
        return self._P[:3, :3].copy()

    @property
    def state(self) -> np.ndarray:
        """Read-only view of x_a, shape (3 + 2n,)."""
        v = self._x[:self.dim]
        v = v.view()
        v.flags.writeable = False
        return v

    @property
    def cov(self) -> np.ndarray:
        """Read-only view of P_a, shape (3 + 2n, 3 + 2n) (O(N²) after an update)."""
        self._flush()
        self._mirror()
        v = self._P[:self.dim, :self.dim].view()
        v.flags.writeable = False
        return v

    @property
    def landmark_ids(self) -> np.ndarray:
        """Ids of the landmarks in state order, shape (n,) (a copy)."""
        return self._ids[:self._n].copy()

    def confirmed_mask(self) -> np.ndarray:
        """Which landmarks are confirmed, shape (n,) bool."""
        k = self.confirm_k
        if k <= 0:
            return np.ones(self._n, bool)
        return self._seen[:self._n] >= k

    def landmarks(self, include_provisional: bool = False):
        """The map.

        Parameters
        ----------
        include_provisional : bool
            Also return landmarks not yet confirmed.

        Returns
        -------
        ids : ndarray, shape (n,) int
        means : ndarray, shape (n, 2), m
        covs : ndarray, shape (n, 2, 2), m²
        """
        n = self._n
        means = self._x[3:3 + 2 * n].reshape(n, 2).copy()
        i = 3 + 2 * np.arange(n)
        covs = np.empty((n, 2, 2))
        covs[:, 0, 0] = self._P[i, i]
        covs[:, 0, 1] = self._P[i, i + 1]
        covs[:, 1, 0] = self._P[i, i + 1]      # upper triangle: see the module notes
        covs[:, 1, 1] = self._P[i + 1, i + 1]
        ids = self._ids[:n].copy()
        if not include_provisional:
            keep = self.confirmed_mask()
            ids, means, covs = ids[keep], means[keep], covs[keep]
        return ids, means, covs

    # ------------------------------------------------------------------ predict
    def predict(self, odom: Odom) -> None:
        """Predict with an odometry increment (thesis §2.3), O(1).

        P_r ← G P_r Gᵀ + G_δ P_δ G_δᵀ now; P_rm ← G P_rm is deferred (see the module
        notes). G = I + u e₃ᵀ with u = (−dx sinφ − dy cosφ, dx cosφ − dy sinφ, 0), so
        products of such G keep that form and the deferral is two running sums.

        Parameters
        ----------
        odom : Odom
            ``delta`` (3,) in the robot frame at the previous pose; ``cov`` (3, 3) or
            None for the settings' odometry noise model.
        """
        d = odom.delta
        Pd = odom.cov if odom.cov is not None else odometry_cov(d, **self._noise)
        x = self._x
        dth = float(d[2])
        ddx, ddy = float(d[0]), float(d[1])
        if self._ns:
            # the scales active in this increment: (state, ∂x'/∂state), in world frame
            je = self._je
            act = []
            if self._nturn:
                # the turn scale (split: left or right): ∂θ'/∂e_k = dθ
                k = 1 if self._nturn == 2 and dth < 0.0 else 0
                act.append((je + k, (0.0, 0.0, dth)))
                dth *= 1.0 + float(x[je + k])
            if self._nv:
                # the speed scale: ∂(x', y')/∂v = rot(φ)·(dx, dy), φ the previous heading
                jv = je + self._nturn
                cp, sp_ = math.cos(float(x[2])), math.sin(float(x[2]))
                act.append((jv, (cp * ddx - sp_ * ddy, sp_ * ddx + cp * ddy, 0.0)))
                ddx *= 1.0 + float(x[jv])
                ddy *= 1.0 + float(x[jv])
        # the shared motion model g = x_r ⊕ x_δ with its Jacobians (thesis §2.3), on
        # floats: G = I + u e₃ᵀ with u = (ua, ub, 0), G_δ = rot(φ) with (c, s)
        x0, x1, x2, ua, ub, c, s = odometry_step(float(x[0]), float(x[1]), float(x[2]),
                                                 ddx, ddy, dth)
        if self._xl is not None:
            # FEJ: the Jacobian takes the displacement from the PREDICTED previous
            # position, p(k+1|k) - p(k|k-1): the updates' correction c is added back.
            # That term feeds ~|c|² P_θθ into the position covariance, and the next
            # update's correction grows with it: a loop with gain ~P_θθ, which diverged
            # (P ~ 1e15, then S not PD) once P_θθ > 1 rad² (issue 13). With the heading
            # that unknown the first-order rotation model is void anyway; the standard
            # Jacobian is used then (counted in ``fej_standard``).
            cx, cy = self._corr
            if cx or cy:
                ptt = float(self._P[2, 2])
                if ptt < 1.0:
                    # and the term may add at most the position variance itself: a
                    # correction far beyond the filter's own σ (an inconsistent step)
                    # is scaled down, else the loop ran away again (P ~ 1e52 after
                    # 2e5 steps with P_θθ = 0.05)
                    c2p = (cx * cx + cy * cy) * ptt
                    lim = float(self._P[0, 0] + self._P[1, 1])
                    f = 1.0 if c2p <= lim else math.sqrt(max(lim, 0.0) / c2p)
                    if f < 1.0:
                        self.counts["fej_clipped"] += 1
                    ua -= f * cy
                    ub += f * cx
                else:
                    self.counts["fej_standard"] += 1
            self._corr = [0.0, 0.0]
        x[0], x[1], x[2] = x0, x1, x2
        # P_r ← G P_r Gᵀ:  P_ij + u_i p_j + p_i u_j + p22 u_i u_j with p = P[:, 2]
        Pr = self._P[:3, :3]
        (p00, p01, p02), (_, p11, p12), (_, _, p22) = Pr.tolist()
        n00 = p00 + 2 * ua * p02 + p22 * ua * ua
        n01 = p01 + ua * p12 + p02 * ub + p22 * ua * ub
        n11 = p11 + 2 * ub * p12 + p22 * ub * ub
        n02 = p02 + ua * p22
        n12 = p12 + ub * p22
        # + G_δ P_δ G_δᵀ (rotation of the increment's covariance into the world frame)
        (q00, q01, q02), (_, q11, q12), (_, _, q22) = np.asarray(Pd, float).tolist()
        r00 = c * c * q00 - 2 * c * s * q01 + s * s * q11
        r11 = s * s * q00 + 2 * c * s * q01 + c * c * q11
        r01 = c * s * (q00 - q11) + (c * c - s * s) * q01
        r02 = c * q02 - s * q12
        r12 = s * q02 + c * q12
        if self._ns:
            # with the active scales k (h_k = ∂x'/∂k): P_r += Σ_k (G P_rk h_kᵀ + h_k (G
            # P_rk)ᵀ) + Σ_kl h_k h_lᵀ P_kl; P_rj ← G P_rj + Σ_k h_k P_kj for every scale
            # j (kept exact in the upper triangle: _flush leaves those columns alone).
            # Python floats: this is the hot path, and ns ≤ 3
            P = self._P
            # from the previous prediction (none before the first: a log's clock may
            # start anywhere, e.g. at a Unix time)
            dt = 0.0 if self._t_walk is None else float(odom.t) - self._t_walk
            self._t_walk = float(odom.t)
            ns = self._ns
            q = []                          # G P_rj
            for j in range(je, je + ns):
                p2 = float(P[2, j])
                q.append((float(P[0, j]) + ua * p2, float(P[1, j]) + ub * p2, p2))
            # the upper triangle of P_r's increment, unrolled (Python loops cost more)
            i00 = i01 = i02 = i11 = i12 = i22 = 0.0
            for jk, (h0, h1, h2) in act:
                q0, q1, q2 = q[jk - je]
                i00 += q0 * h0 + h0 * q0
                i01 += q0 * h1 + h0 * q1
                i02 += q0 * h2 + h0 * q2
                i11 += q1 * h1 + h1 * q1
                i12 += q1 * h2 + h1 * q2
                i22 += q2 * h2 + h2 * q2
                for jl, (l0, l1, l2) in act:
                    pkl = float(P[min(jk, jl), max(jk, jl)])
                    i00 += h0 * l0 * pkl
                    i01 += h0 * l1 * pkl
                    i02 += h0 * l2 * pkl
                    i11 += h1 * l1 * pkl
                    i12 += h1 * l2 * pkl
                    i22 += h2 * l2 * pkl
            n00 += i00
            n01 += i01
            n02 += i02
            n11 += i11
            n12 += i12
            p22 += i22
            for j in range(je, je + ns):
                a0, a1, a2 = q[j - je]
                for jk, hv in act:
                    pkj = float(P[min(jk, j), max(jk, j)])
                    a0 += hv[0] * pkj
                    a1 += hv[1] * pkj
                    a2 += hv[2] * pkj
                P[:3, j] = (a0, a1, a2)
            if dt > 0.0:
                for j in range(je, je + self._nturn):   # the walk: turn scales only
                    P[j, j] += self._walk2 * dt
            # the landmark columns' share, deferred: h_j ← G h_j (+ h_k if active)
            h = self._h
            for i in range(0, 3 * ns, 3):
                h[i] += ua * h[i + 2]
                h[i + 1] += ub * h[i + 2]
            for jk, hv in act:
                i = 3 * (jk - je)
                h[i] += hv[0]
                h[i + 1] += hv[1]
                h[i + 2] += hv[2]
        Pr[:] = ((n00 + r00, n01 + r01, n02 + r02), (n01 + r01, n11 + r11, n12 + r12),
                 (n02 + r02, n12 + r12, p22 + q22))
        if self._n or self._nt:
            self._ab[0] += ua
            self._ab[1] += ub
            self._dirty = True
        self.counts["predict"] += 1
        self.t = float(odom.t)

    def predict_pose(self, new_pose, G_x, Q) -> None:
        """Generic prediction for any motion model x_r ← f(x_r, u), O(n).

        Parameters
        ----------
        new_pose : ndarray, shape (3,)
            f(x_r, u).
        G_x : ndarray, shape (3, 3)
            ∂f/∂x_r.
        Q : ndarray, shape (3, 3)
            Process noise mapped to the pose, e.g. G_u M G_uᵀ.
        """
        self._flush()
        G = np.asarray(G_x, float)
        self._x[:3] = new_pose
        self._x[2] = wrap_angle(float(self._x[2]))
        P = self._P
        Pr = P[:3, :3]
        Pr[:] = G @ Pr @ G.T + np.asarray(Q, float)
        Pr[:] = 0.5 * (Pr + Pr.T)
        N = self._N
        if N > 3:
            blk = G @ P[:3, 3:N]
            P[:3, 3:N] = blk
            P[3:N, :3] = blk.T
        self.counts["predict"] += 1

    def _flush(self):
        """Apply the deferred predict Jacobians to the cross block P_rm, O(n)."""
        if not self._dirty:
            return
        a, b = self._ab
        P, N = self._P, self._N
        if self._ns:
            je, ns = self._je, self._ns
            pre = P[:3, je:je + ns].copy()  # exact already (see predict)
            self._kb.flush_cross(P, N, a, b)
            # + Σ h_k P_km: e_k's column from the upper triangle, then P_re put back
            for k in range(ns):
                col = P[3:N, je + k].copy()
                col[je + k - 2:] = P[je + k, je + k + 1:N]
                P[:3, 3:N] += np.outer(self._h[3 * k:3 * k + 3], col)
            P[:3, je:je + ns] = pre
            self._h = [0.0] * (3 * ns)
        else:
            self._kb.flush_cross(P, N, a, b)
        self._ab = [0.0, 0.0]
        self._dirty = False
        self._lower_ok = False      # columns 0-2 below the robot block: not written

    def _mirror(self):
        """Make the lower triangle of P equal the upper one again, O(N²)."""
        if not self._lower_ok:
            self._kb.mirror_upper(self._P, self._N)
            self._lower_ok = True

    # ------------------------------------------------------------------ update
    def update(self, t: float, z, ids: Sequence[int] | None = None, *,
               assign=None) -> list[Decision]:
        """Absorb all observations of one time step (§2.4): associate, correct, add.

        Parameters
        ----------
        t : float
            Time, s.
        z : ndarray, shape (k, 2)
            (range m, bearing rad) per observation.
        ids : sequence of int, shape (k,), optional
            Known landmark ids (required when ``association == "known"``; ignored
            otherwise). None or a negative id marks an observation without one.
        assign : sequence of int, shape (k,), optional
            Unknown association only: the decision per observation instead of the
            association's (a landmark slot ≥ 0, −1 a new landmark, −2 drop as
            ambiguous); used by :mod:`.hypotheses` for its branches.

        Returns
        -------
        list of Decision
            One per observation, in input order.
        """
        z = np.asarray(z, dtype=float).reshape(-1, 2)
        k = z.shape[0]
        self.t = float(t)
        self.counts["scans"] += 1
        self.counts["obs"] += k
        decisions: list[Decision | None] = [None] * k
        ok = z[:, 0] >= self.settings.min_range_m
        if not ok.all():
            for i in np.flatnonzero(~ok):
                decisions[i] = _decision(int(i), "dropped", None, math.inf)
        self._flush()
        known = self.settings.association == "known"
        if known:
            if ids is None:
                raise InputError("association 'known' needs landmark ids on the observations",
                                 key="slam.association")
            pairs, new = self._associate_known(z, ids, ok, decisions)
            if pairs and self._outlier_d2 is not None:
                pairs = self._reject_outliers(z, pairs, decisions)
        else:
            pairs, new = self._associate_auto(z, ok, decisions, assign)
        if pairs:
            if self._xl is not None:
                px, py = float(self._x[0]), float(self._x[1])
            d2 = self._correct(z, pairs)
            if self._xl is not None:
                self._corr[0] += float(self._x[0]) - px
                self._corr[1] += float(self._x[1]) - py
            if known:
                lids = self._ids
                pairs = [(i, slot, d) for (i, slot, _), d in zip(pairs, d2.tolist())]
                for i, slot, d in pairs:
                    decisions[i] = _decision(i, "matched", int(lids[slot]), d)
        if new and self._tracks is not None:
            new = self._hold_tentative(z, new, decisions)
        for i, lid in new:
            self._augment(z[i], lid)
            decisions[i] = _decision(int(i), "new", int(lid), decisions[i].d2
                                    if decisions[i] is not None else math.inf)
        if self._gauge and pairs:
            self._fix_gauge()
        self._manage(pairs, t)
        self._scan += 1
        for d in decisions:
            self.counts[d.kind] += 1
        return decisions  # type: ignore[return-value]

    def _fix_gauge(self):
        """Both scale states: the split of (1 + s)(1 + v) back at the priors' optimum
        and no more information along it than the priors give
        (:func:`.scale_gauge.fix_scale_gauge`). O(N³) (one solve with P)."""
        self._flush()
        self._mirror()
        N, n = self._N, self._n
        pos = _POS[:n + 1] if n < len(_POS) else np.r_[0, 3 + 2 * np.arange(n)]
        js = self._jb + int(self._hb)
        jv = self._je + self._nturn
        s = self.settings
        _, alpha = _gauge.fix_scale_gauge(self._x[:N], self._P[:N, :N], pos, js, jv,
                                             self._p0, s.range_scale_std,
                                             s.speed_scale_std)
        self._lower_ok = True       # both triangles written, symmetric to the bit
        if alpha is None:
            self.counts["gauge_skipped"] += 1

    def _hold_tentative(self, z, new, decisions):
        """Offer would-be new landmarks to the tentative tracks; returns the promoted."""
        first = min(lid for _, lid in new)
        self._next_id = min(self._next_id, first)      # ids only for promoted tracks
        out = []
        for i, _ in new:
            zi = z[i]
            if self._nb:        # the track sees distances: the calibration taken out
                zi = np.array([float(_rb.distance_of(self._x, self._cal, zi[0])), zi[1]])
            if self._tracks.offer(self.t, self._x[:3], self._P[:3, :3], zi, self.R,
                                  self._offset_arr):
                out.append((i, self._take_id()))
            else:
                d = decisions[i]
                decisions[i] = _decision(int(i), "tentative", None,
                                         d.d2 if d is not None else math.inf)
        return out

    def _associate_known(self, z, ids, ok, decisions):
        ids = list(ids)
        if len(ids) != z.shape[0]:
            raise ValueError("ids must have one entry per observation")
        pairs, new, used = [], [], set()
        for i, lid in enumerate(ids):
            if not ok[i]:
                continue
            if lid is None or int(lid) < 0 or int(lid) in used:
                decisions[i] = _decision(i, "dropped", None, math.inf)
                continue
            lid = int(lid)
            used.add(lid)
            slot = self._slot_of.get(lid)
            if slot is None:
                new.append((i, lid))
            else:
                pairs.append((i, slot, math.nan))
        return pairs, new

    def _reject_outliers(self, z, pairs, decisions):
        """Known ids: drop the pairs whose individual d² is beyond ``outlier_gate_prob``'s
        χ²(2) quantile (decision ``"outlier"``), before anything is fused. An id is not
        always right (a camera misreads a barcode, and its sighting then lies metres
        or tens of degrees from its landmark); fused, one such sighting moves the pose
        by decimetres and leaves the filter overconfident. The quantile is a
        probability of a consistent filter's innovation, not a distance fitted to a
        log."""
        slots = np.fromiter((p[1] for p in pairs), dtype=np.int64, count=len(pairs))
        zs = z[[p[0] for p in pairs]]
        zp, S, _, _ = self._predict_obs(slots)
        d2 = mahal2(S[:, 0, 0], S[:, 0, 1], S[:, 1, 1], zs[:, 0] - zp[:, 0],
                    wrap_angle(zs[:, 1] - zp[:, 1]))
        keep = []
        lids = self._ids
        for (i, slot, _), d in zip(pairs, d2.tolist()):
            if d > self._outlier_d2:            # inf too (S not positive definite)
                decisions[i] = _decision(i, "outlier", int(lids[slot]), d)
            else:
                keep.append((i, slot, d))
        return keep

    def _associate_auto(self, z, ok, decisions, forced=None):
        rows = np.flatnonzero(ok)
        new = []
        if forced is not None:
            return self._associate_forced(z, rows, forced, decisions)
        if self._n == 0:
            for i in rows:
                new.append((int(i), self._take_id()))
            return [], new
        zz = np.ascontiguousarray(z[rows])
        zp, S, Hx, Hm, d2 = self._gate_all(zz)                      # d2: (k, n)
        k = len(rows)
        prov = self.consider_mask()
        if prov is not None and not prov.any():
            prov = None
        if prov is not None:
            # confirmed landmarks first; provisional ones only get what is left over
            # (else a provisional copy takes a mapped tube's sighting, and its pose
            # correction with it)
            d2_all, d2 = d2, d2.copy()
            d2[:, prov] = np.inf
        nn = self._kb.nn_assign or nearest_neighbour     # compiled twin when numba is there
        if self.settings.association == "jcbb" and 1 < k <= self.settings.jcbb_max_obs:
            assign = self._jcbb(zz, zp, d2, Hx, Hm)
            if assign is None:
                self.counts["jcbb_fallback"] += 1
                assign = nn(d2, self._gate)
        else:
            if self.settings.association == "jcbb" and k > 1:
                self.counts["jcbb_fallback"] += 1
            assign = nn(d2, self._gate)
        pairs = []
        assign = np.asarray(assign, dtype=np.int64)
        if prov is not None:
            free = assign < 0
            if free.any():
                sub = np.where(prov[None, :], d2_all, np.inf)
                sub[~free] = np.inf
                for r in np.argsort(sub.min(axis=1)).tolist():
                    if not free[r]:
                        continue
                    c = int(np.argmin(sub[r]))      # a provisional slot: none is taken yet
                    if sub[r, c] < self._gate:
                        assign[r] = c
                        sub[:, c] = np.inf
            d2 = d2_all
        al = assign.tolist()
        dsel = d2[np.arange(k), np.maximum(assign, 0)].tolist() if k else []
        dmin = d2.min(axis=1).tolist()
        gate2, lids = self._gate2, self._ids
        margin = self.settings.ambiguity_margin
        if margin > 0 and self._n > 1:
            # the runner-up inside the gate: too close a call is no decision
            two = np.sort(np.partition(d2, 1, axis=1)[:, :2], axis=1)
            for r in range(k):
                a = al[r]
                if a >= 0:
                    other = two[r, 1] if two[r, 0] >= dsel[r] - 1e-12 else two[r, 0]
                    if other < self._gate and other - dsel[r] < margin:
                        al[r] = -2
        for r, i in enumerate(rows.tolist()):
            a = al[r]
            if a == -2:
                decisions[i] = _decision(i, "ambiguous", None, dsel[r])
                continue
            if a >= 0:
                d = dsel[r]
                pairs.append((i, a, d))
                decisions[i] = _decision(i, "matched", int(lids[a]), d)
            elif dmin[r] > gate2:
                new.append((i, self._take_id()))
                decisions[i] = _decision(i, "new", None, dmin[r])
            else:
                decisions[i] = _decision(i, "ambiguous", None, dmin[r])
        return pairs, new

    def _associate_forced(self, z, rows, forced, decisions):
        """The pairs and new landmarks of a given decision per observation."""
        pairs, new = [], []
        d2 = (self._gate_all(np.ascontiguousarray(z[rows]))[4]
              if self._n and rows.size else None)
        for r, i in enumerate(rows.tolist()):
            a = int(forced[i])
            dmin = float(d2[r].min()) if d2 is not None else math.inf
            if a >= 0:
                d = float(d2[r, a])
                pairs.append((i, a, d))
                decisions[i] = _decision(i, "matched", int(self._ids[a]), d)
            elif a == -1:
                new.append((i, self._take_id()))
                decisions[i] = _decision(i, "new", None, dmin)
            else:
                decisions[i] = _decision(i, "ambiguous", None, dmin)
        return pairs, new

    def copy(self) -> "EkfSlam":
        """An independent copy of this filter (state, covariance, map, counts, logs)."""
        import copy as _copy
        e = _new(EkfSlam)
        for k, v in self.__dict__.items():
            if isinstance(v, np.ndarray):
                v = v.copy()
            elif isinstance(v, (list, dict)):
                v = type(v)(v)          # their items are immutable (floats, tuples)
            elif k == "_tracks" and v is not None:
                v = _copy.deepcopy(v)
            e.__dict__[k] = v
        return e

    def _jcbb(self, zz, zp, d2, Hx, Hm):
        """Joint compatibility over the individually compatible candidates."""
        # compiled: all of the below in one call (None: no numba, or tied d²)
        compiled = self._kb.compiled
        out = jcbb_scan(zz, zp, d2, Hx, Hm, self._P, self.R, self._gate,
                        self.settings.gate_prob, self.settings.jcbb_max_nodes,
                        compiled=compiled) if compiled and not self._nb else None
        if out is not None:
            return out
        cand = np.flatnonzero((d2 < self._gate).any(axis=0))
        if cand.size == 0:
            return np.full(zz.shape[0], -1)
        # joint covariance of the predicted measurements of the candidates: C = H P Hᵀ
        if self._nb:
            C = _rb.joint_cov_rb(self._P, cand, Hx[cand], Hm[cand], self._cal,
                                 _rb.cal_coeffs(self._x, self._cal, zp[cand, 0]))
        else:
            C = self._kb.joint_cov(self._P, cand, np.ascontiguousarray(Hx[cand]),
                                   np.ascontiguousarray(Hm[cand]))
        return jcbb(zz, zp[cand], C, self.R, d2[:, cand], self._gate,
                    self.settings.gate_prob, cand, self.settings.jcbb_max_nodes,
                    compiled=compiled)

    def consider_mask(self):
        """Per slot, shape (n,) bool: provisional under the consider update (fused by
        :meth:`_consider_update`); None when that update is off."""
        if self.settings.provisional_update != "consider" or self.confirm_k <= 0:
            return None
        return self._seen[:self._n] < self.confirm_k

    def _take_id(self) -> int:
        while self._next_id in self._slot_of:
            self._next_id += 1
        lid = self._next_id
        self._next_id += 1
        return lid

    def _sensor_params(self):
        """Sensor world pose and d(sensor xy)/dθ: (sx, sy, sθ, dsx, dsy), shape (5,)."""
        return _kern.sensor_params(self._x, self._offset_arr)

    def _predict_obs(self, idx):
        """Predicted z (m, 2), S (m, 2, 2), H_x (m, 2, 3), H_m (m, 2, 2) of landmarks
        ``idx`` (None = all), vectorised (see :func:`.kernels.numpy_backend.predict_obs_numpy`);
        with a range-bias state, z and S include it (H_b = (1, 0))."""
        idx = np.arange(self._n) if idx is None else np.asarray(idx, dtype=np.int64)
        if self._nb:
            return _rb.predict_obs_rb(self._kb, self._x, self._P, idx, self.R,
                                      self._sensor_params(), self._xl, self._cal)
        return self._kb.predict_obs(self._x, self._P, idx, self.R, self._sensor_params(),
                                    self._xl)

    def _gate_all(self, zz):
        """Predicted z, S, H_x, H_m of every landmark and the (k, n) d² of ``zz``."""
        if self._nb:
            return _rb.gate_all_rb(self._kb, self._x, self._P, self._n, self.R,
                                   self._sensor_params(), zz, self._xl, self._cal)
        return self._kb.gate_all(self._x, self._P, self._n, self.R, self._offset_arr,
                                 zz, self._xl)

    def _correct(self, z, pairs):
        """Fuse the (obs, slot, d²) pairs; returns their individual NIS before fusing.

        Every kernel checks S, the gain and the innovation before it writes x or P; a
        failed check skips that update (the whole scan in batch mode, one observation
        in sequential mode), leaves x and P as they were, counts it in
        ``counts["updates_skipped"]`` / ``["obs_skipped"]`` and warns (NIS NaN).
        """
        slots = np.fromiter((p[1] for p in pairs), dtype=np.int64, count=len(pairs))
        mask = self.consider_mask()
        prov = mask[slots] if mask is not None else None
        self._seen[slots] += 1      # sightings; a slot at most once per scan
        if prov is not None and prov.any():
            # confirmed landmarks first (they move the pose), then the provisional
            # ones, each by itself, against the corrected state
            d2 = np.empty(len(pairs))
            full = np.flatnonzero(~prov)
            if full.size:
                d2[full] = self._fuse(z, [pairs[i] for i in full], slots[full])
            for i in np.flatnonzero(prov).tolist():
                d2[i] = self._consider_update(z[pairs[i][0]], int(pairs[i][1]))
            return d2
        return self._fuse(z, pairs, slots)

    def _fuse(self, z, pairs, slots):
        """The update of :meth:`_correct` for ``pairs`` (their ``slots``; every state
        may move)."""
        obs = [p[0] for p in pairs]
        zs = np.ascontiguousarray(z[obs])
        k = len(pairs)
        # batch: one update of all k; sequential: k updates of one, relinearised
        spans = [(q, q + 1) for q in range(k)] if self.settings.update == "sequential" \
            else [(0, k)]
        d2 = np.empty(k)
        quiet = (np.errstate(divide="ignore", invalid="ignore", over="ignore")
                 if self._kb is _kern.NUMPY else _NO_CTX)
        inv = self.settings.invariant
        with quiet:
            for a, b in spans:
                sl, zg = (slots, zs) if b - a == k else (slots[a:b], zs[a:b])
                if inv:
                    x0 = self._x[:self._N].copy()
                try:
                    if self.settings.joseph:
                        d2[a:b] = self._correct_batch(zg, sl)
                    elif self._nb:
                        d2[a:b] = _rb.fused_update_rb(
                            self._kb, self._x, self._P, self._N, sl, zg, self.R,
                            self._sensor_params(), self._xl, self._cal)
                        self._lower_ok = False
                    else:
                        d2[a:b] = self._kb.fused_update_upper(
                            self._x, self._P, self._N, sl, zg, self.R, self._offset_arr,
                            self._xl)
                        self._lower_ok = False
                except (np.linalg.LinAlgError, FloatingPointError, ZeroDivisionError) as e:
                    d2[a:b] = np.nan
                    self._skip(b - a, e)
                    continue
                if inv:
                    self._retract(x0)
        self.nis.extend(d2.tolist())
        self.nis_t.extend([self.t] * len(pairs))
        return d2

    def _consider_update(self, zi, slot):
        """Schmidt (consider) update of one provisional landmark; returns its NIS.

        With H = [H_x | H_m] (pose and landmark ``slot`` = block a) and S the full
        innovation covariance, the gain is K = [0; K_a], K_a = (P Hᵀ)_a S⁻¹: only the
        landmark's mean moves, P_aa ← P_aa − K_a S K_aᵀ and P_ab ← P_ab − K_a (H P)_b;
        P_bb (the pose and every other landmark) is unchanged. That is the best
        estimate of the landmark alone and keeps P consistent (Schmidt 1966; Simon,
        "Optimal State Estimation", 2006, §7.5), so removing the landmark later leaves
        the rest as if it had never been seen. O(N).
        """
        self._flush()
        N = self._N
        P, x = self._P, self._x
        sl = np.array([slot], dtype=np.int64)
        zp, _, Hx, Hm = self._predict_obs(sl)
        nu = np.asarray(zi, float) - zp[0]
        nu[1] = wrap_angle(float(nu[1]))
        j = 3 + 2 * slot
        # P Hᵀ (N, 2) and S from the upper triangle, as the full update reads them
        if self._nb:
            PHt, S = _rb.correct_prep_rb(P, N, sl, Hx, Hm, self.R, self._cal,
                                         _rb.cal_coeffs(x, self._cal, zp[:, 0]))
        else:
            PHt, S = self._kb.correct_prep_upper(P, N, sl, np.ascontiguousarray(Hx),
                                                 np.ascontiguousarray(Hm), self.R)
        try:
            with np.errstate(all="raise"):
                d2 = float(nu @ np.linalg.solve(S, nu))
                Ka = np.linalg.solve(S, PHt[j:j + 2].T).T        # S symmetric
                D = Ka @ PHt.T                                   # (2, N)
                var = (P[j, j] - D[0, j], P[j + 1, j + 1] - D[1, j + 1])
            if not (np.isfinite(D).all() and np.isfinite(d2)) or \
                    min(var) <= 0.0:
                raise np.linalg.LinAlgError("consider update: landmark variance not positive")
        except (np.linalg.LinAlgError, FloatingPointError) as e:
            self._skip(1, e)
            self.nis.append(math.nan)
            self.nis_t.append(self.t)
            return math.nan
        x0 = x[:N].copy() if self.settings.invariant else None
        x[j:j + 2] += Ka @ nu
        # rows j, j+1 and columns j, j+1, each entry of the upper triangle once
        P[:j, j] -= D[0, :j]
        P[j, j:N] -= D[0, j:N]
        P[:j, j + 1] -= D[1, :j]
        P[j + 1, j + 1:N] -= D[1, j + 1:N]
        self._lower_ok = False
        if x0 is not None:
            self._retract(x0)
        self.nis.append(d2)
        self.nis_t.append(self.t)
        return d2

    def _retract(self, x0):
        """Right-invariant form (``invariant``): redo the update just made, x0 → x, on
        the group. O(N²).

        The invariant error ξ maps to the standard one by δ = T(x̂) ξ, T = I plus the
        heading column (J p̂, J m̂_i) for every position (J the 90° rotation), so the
        standard update computed ξ̂ = T(x0)⁻¹ (x − x0) and P for the error at x0.
        Here the mean becomes exp(ξ̂) x0 (every position turned by ξ̂_θ about the
        origin plus V(ξ̂_θ) ξ̂_p, instead of the first-order x0 + T ξ̂; the result does
        not depend on the choice of origin), and P is carried to the new estimate,
        P ← M P Mᵀ with M = T(x) T(x0)⁻¹ = I + u e_θᵀ, u = J (x − x0) on the positions
        (a congruence: P stays PSD). Between updates the standard prediction already
        is the invariant one in these coordinates.

        A heading correction beyond ±90° (``_MAX_TURN``) is kept as the standard
        update made it (counted in ``invariant_standard``): the kernels wrap θ, so
        beyond ±π the correction's own angle is lost, and ξ̂ computed from a wrapped
        one turned the map by the wrong angle (the stress test's blind wander, after
        P_θθ ≈ 1 rad²: P ran to 1e43 within a second).
        """
        x, P, N, n = self._x, self._P, self._N, self._n
        dth = wrap_angle(float(x[2] - x0[2]))
        if abs(dth) > _MAX_TURN:
            self.counts["invariant_standard"] += 1
            return
        ix = np.empty(n + 1, dtype=np.int64)
        ix[0] = 0
        ix[1:] = 3 + 2 * np.arange(n)
        X0, Y0 = x0[ix], x0[ix + 1]
        ex = x[ix] - X0 + dth * Y0          # ξ̂ of every position: (x − x0) − ξ̂_θ J x0
        ey = x[ix + 1] - Y0 - dth * X0
        c, s = math.cos(dth), math.sin(dth)
        if abs(dth) > 1e-6:
            va, vb = s / dth, (1.0 - c) / dth
        else:
            va, vb = 1.0 - dth * dth / 6.0, 0.5 * dth
        X1 = c * X0 - s * Y0 + va * ex - vb * ey
        Y1 = s * X0 + c * Y0 + vb * ex + va * ey
        x[ix], x[ix + 1] = X1, Y1
        u = np.zeros(N)
        u[ix] = Y0 - Y1                     # J (x − x0)
        u[ix + 1] = X1 - X0
        # P + u wᵀ + w uᵀ with w = P e_θ + ½ P_θθ u; column θ from the upper triangle
        col = np.empty(N)
        col[:3] = P[:3, 2]
        col[3:] = P[2, 3:N]
        w = col + 0.5 * float(P[2, 2]) * u
        self._kb.rank2_upper(P, N, u, w)
        self._lower_ok = False

    def _skip(self, nobs, err):
        import warnings
        self.counts["updates_skipped"] += 1
        self.counts["obs_skipped"] += nobs
        msg = f"t={self.t:.6g}: update of {nobs} observation(s) skipped ({err})"
        self.skipped.append((self.t, msg))
        warnings.warn(f"EKF-SLAM {msg}", RuntimeWarning, stacklevel=4)

    def _correct_batch(self, zs, slots):
        """Stacked update step by step (used for the Joseph form); returns the NIS.

        ``zs`` (k, 2) observations of landmark ``slots`` (k,). Raises ``LinAlgError``
        before writing x or P when S or the gain is not usable.
        """
        self._mirror()              # the Joseph form works on the full P
        N = self._N
        P, x = self._P, self._x
        zp, S1, Hx, Hm = self._predict_obs(slots)
        d2 = np.diagonal(self._kb.mahal_matrix(zs, zp, S1)).copy()
        nu = (zs - zp).ravel()
        nu[1::2] = wrap_angle(nu[1::2])
        if self._nb:
            PHt, S = _rb.correct_prep_rb(P, N, slots, Hx, Hm, self.R, self._cal,
                                         _rb.cal_coeffs(x, self._cal, zp[:, 0]), upper=False)
            PHt = np.ascontiguousarray(PHt)
        else:
            PHt, S = self._kb.correct_prep(P, N, slots, np.ascontiguousarray(Hx),
                                           np.ascontiguousarray(Hm), self.R)
        WT, y = self._kb.gain_factor(PHt, S, nu)                   # WT = (P Hᵀ L⁻ᵀ)ᵀ
        K = _joseph_gain(PHt, S)
        x[:N] += WT.T @ y
        x[2] = wrap_angle(float(x[2]))
        _joseph(P, N, PHt, S, K, self._kb.symmetrize)
        return d2

    # ------------------------------------------------------------------ augment
    def _grow(self):
        cap_l = self._ids.size
        new_l = 2 * cap_l
        cap = 3 + 2 * new_l + self._nt
        N = self._N
        P = np.zeros((cap, cap))
        P[:N, :N] = self._P[:N, :N]
        x = np.zeros(cap)
        x[:N] = self._x[:N]
        self._P, self._x = P, x
        if self._xl is not None:
            xl = np.zeros(cap)
            xl[:N] = self._xl[:N]
            self._xl = xl
        for name in ("_ids", "_seen", "_born"):
            a = getattr(self, name)
            b = np.zeros(new_l, dtype=a.dtype)
            b[:cap_l] = a
            setattr(self, name, b)

    def _augment(self, z, lid: int):
        """Add a landmark from observation ``z`` (§2.4.2), O(N)."""
        if self._n == self._ids.size:
            self._grow()
        self._flush()
        N = self.dim
        P, x = self._P, self._x
        r, b = float(z[0]), float(z[1])
        nt = self._nt
        if nt:
            # the bias and the turn scale move from N to N + 2, behind the new
            # landmark; the landmark is made from the distance r − b, so it depends on
            # b too (G_b below)
            B = P[N:N + nt, N:N + nt].copy()
            B = np.triu(B) + np.triu(B, 1).T
            x[N + 2:N + 2 + nt] = x[N:N + nt].copy()
            # a copy first: with more than two such states the old and new columns
            # overlap, and the second line would read columns the first had moved
            C = P[:N, N:N + nt].copy()
            P[:N, N + 2:N + 2 + nt] = C
            P[N + 2:N + 2 + nt, :N] = C.T
            P[N + 2:N + 2 + nt, N + 2:N + 2 + nt] = B
        jb, je = N + 2, N + 2 + self._nb
        k = 1.0
        if self._nb:        # the distance, the range calibration taken out
            cal = (jb, self._hb, self._hs)
            if self._hs:
                k = 1.0 + float(x[jb + int(self._hb)])
            r = float(_rb.distance_of(x, cal, r))
        c, s = math.cos(x[2]), math.sin(x[2])
        if self._offset is None:
            sx, sy, sth, dsx, dsy = x[0], x[1], x[2], 0.0, 0.0
        else:
            ox, oy, oth = self._offset
            sx, sy, sth = x[0] + c * ox - s * oy, x[1] + s * ox + c * oy, x[2] + oth
            dsx, dsy = -s * ox - c * oy, c * ox - s * oy
        a = b + sth
        ca, sa = math.cos(a), math.sin(a)
        Gx = np.array([[1.0, 0.0, dsx - r * sa], [0.0, 1.0, dsy + r * ca]])
        Gz = np.array([[ca / k, -r * sa], [sa / k, r * ca]])
        x[N] = sx + r * ca
        x[N + 1] = sy + r * sa
        if self._xl is not None:
            self._xl[N:N + 2] = x[N:N + 2]      # the first estimate, kept for FEJ
        cross = Gx @ P[:3, :N]                                   # (2, N)
        Pll = Gx @ P[:3, :3] @ Gx.T + Gz @ self.R @ Gz.T
        if self._nb:
            # ∂m/∂b = −u/k, ∂m/∂s = −u·r/k (u the sighting's direction, r the distance);
            # column by column, so that the bias alone keeps the rounding it always had
            u = np.array([ca, sa])
            Gc = np.column_stack(([-u / k] if self._hb else []) +
                                 ([-u * r / k] if self._hs else []))
            cc = jb + np.arange(self._nb)
            t = np.zeros((2, 2))
            quad = np.zeros((2, 2))
            for qa, ja in enumerate(cc):
                cross += np.outer(Gc[:, qa], P[:N, ja])
                t += np.outer(Gx @ P[:3, ja], Gc[:, qa])
                for qb, jb_ in enumerate(cc):
                    quad += np.outer(Gc[:, qa], Gc[:, qb]) * P[min(ja, jb_), max(ja, jb_)]
            Pll += t + t.T + quad
            for qa, ja in enumerate(cc):
                cm = Gx @ P[:3, ja]                              # Cov(m, calibration)
                for qb, jb_ in enumerate(cc):
                    cm = cm + Gc[:, qb] * P[min(ja, jb_), max(ja, jb_)]
                P[N:N + 2, ja] = cm
                P[ja, N:N + 2] = cm
        for j in range(je, je + self._ns):
            ce = Gx @ P[:3, j]                                   # Cov(m, e)
            for qa in range(self._nb):
                ce = ce + Gc[:, qa] * P[cc[qa], j]
            P[N:N + 2, j] = ce
            P[j, N:N + 2] = ce
        P[N:N + 2, :N] = cross
        P[:N, N:N + 2] = cross.T
        P[N:N + 2, N:N + 2] = 0.5 * (Pll + Pll.T)
        slot = self._n
        self._ids[slot] = lid
        self._seen[slot] = 1
        self._born[slot] = self._scan
        self._slot_of[lid] = slot
        self._n += 1
        if self._kchoice == "auto" and self._kb is _kern.NUMPY:
            if N + 2 >= _kern.AUTO_NUMBA_MIN_DIM:
                self._kb = _kern.get("auto", N + 2)
            elif N + 2 == _kern.AUTO_PREFETCH_DIM:
                _kern.prefetch()        # compile in the background before the switch

    # ------------------------------------------------------------------ management
    def _manage(self, pairs, t):
        k = self.confirm_k
        if k <= 0 or self._n == 0:
            return
        n = self._n
        w = self.settings.confirm_window
        stale = ((self._seen[:n] < k) & (self._scan - self._born[:n] >= w) if w > 0
                 else np.zeros(n, bool))
        if self.settings.provisional_update == "consider" and pairs:
            stale |= self._duplicates([p[1] for p in pairs if self._seen[p[1]] == k], n)
        if stale.any():
            self.remove_landmarks(self._ids[:n][stale])

    def _duplicates(self, slots, n):
        """Landmarks confirmed in this scan that are the same point as an older
        confirmed landmark (χ²(2) test on their difference at ``gate_prob``); shape
        (n,) bool. Under the consider update they have not moved anything else, so
        removing them is exact: a second copy of a tube made while the pose was
        uncertain, then fed by that tube's sightings, goes instead of joining the map.
        """
        out = np.zeros(n, bool)
        k = self.confirm_k
        P, x = self._P, self._x
        for b in slots:
            old = np.flatnonzero(self._seen[:n] >= k)
            old = old[(old != b) & ((self._seen[old] > k) | (old < b))]
            if old.size == 0:
                continue
            ia, ib = 3 + 2 * old, 3 + 2 * b
            # Cov(m_b − m_a) = P_aa + P_bb − P_ab − P_abᵀ, read from the upper triangle
            # (its 00, 11 and 01 + 10 entries do not depend on which block is first)
            lo, hi = np.minimum(ia, ib), np.maximum(ia, ib)
            sxx = P[ia, ia] + P[ib, ib] - 2 * P[lo, hi]
            syy = P[ia + 1, ia + 1] + P[ib + 1, ib + 1] - 2 * P[lo + 1, hi + 1]
            sxy = P[ia, ia + 1] + P[ib, ib + 1] - P[lo, hi + 1] - P[lo + 1, hi]
            if (mahal2(sxx, sxy, syy, x[ib] - x[ia], x[ib + 1] - x[ia + 1])
                    < self._gate).any():
                out[b] = True
                self.counts["duplicates"] += 1
        return out

    def remove_landmarks(self, ids) -> int:
        """Delete landmarks by id (rows and columns of the state), O(N²).

        Returns
        -------
        int
            How many were removed.
        """
        drop = {int(i) for i in ids} & set(self._slot_of)
        if not drop:
            return 0
        self._flush()
        self._mirror()
        n = self._n
        keep = np.array([int(self._ids[s]) not in drop for s in range(n)])
        ks = np.flatnonzero(keep)
        cols = np.concatenate([[0, 1, 2], (3 + 2 * ks[:, None] + np.arange(2)).ravel()]).astype(int)
        if self._nt:                                # the bias and the turn scale stay last
            cols = np.append(cols, self._jb + np.arange(self._nt))
        m = cols.size
        self._P[:m, :m] = self._P[np.ix_(cols, cols)]
        self._x[:m] = self._x[cols]
        if self._xl is not None:
            self._xl[:m] = self._xl[cols]
        for name in ("_ids", "_seen", "_born"):
            a = getattr(self, name)
            a[:ks.size] = a[ks]
        self._n = ks.size
        self._slot_of = {int(self._ids[s]): s for s in range(self._n)}
        self.counts["removed"] += len(drop)
        return len(drop)


def mahal2(sxx, sxy, syy, ex, ey):
    """d² of (ex, ey) under the 2×2 covariance [[sxx, sxy], [sxy, syy]], closed form
    (elementwise over arrays); inf where the covariance is not positive definite."""
    det = np.asarray(sxx * syy - sxy * sxy, float)
    with np.errstate(divide="ignore", invalid="ignore"):
        d2 = (syy * ex * ex - 2 * sxy * ex * ey + sxx * ey * ey) / det
    return np.where(det > 0, d2, np.inf)


def _joseph_gain(PHt, S):
    """K = P Hᵀ S⁻¹, shape (N, 2k); ``LinAlgError`` when S is singular or K not finite."""
    K = np.linalg.solve(S, PHt.T).T
    if not np.isfinite(K).all():
        raise np.linalg.LinAlgError("Joseph gain is not finite")
    return K


def _joseph(P, N, PHt, S, K, symmetrize):
    """Joseph form P ← (I − KH) P (I − KH)ᵀ + K R Kᵀ, in O(N²) (K = P Hᵀ S⁻¹).

    Expanded: P − K (P Hᵀ)ᵀ − (P Hᵀ) Kᵀ + K (H P Hᵀ + R) Kᵀ, with P Hᵀ and S taken
    before the update; then the block is symmetrised.
    """
    B = P[:N, :N]
    T = K @ PHt.T
    B -= T
    B -= T.T
    B += (K @ S) @ K.T
    symmetrize(P, N)
