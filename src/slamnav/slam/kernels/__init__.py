"""EKF-SLAM kernels: the O(N²) covariance downdate and the per-scan O(n) pieces.

Two backends with the same functions and the same numbers (to rounding; one parity
test per pair in ``tests/test_slam_kernels.py``):

* :mod:`.numpy_backend` — vectorised numpy, no compile step, always there;
* :mod:`.numba_backend` — compiled loops (optional extra ``fast``), imported only when
  a filter selects it; each kernel compiles on its first call and is cached on disk
  (:mod:`.cache_dir` says where).

A filter takes one :class:`Backend` (:func:`get`) and calls its attributes; nothing
else imports a backend module. Which one: ``SlamSettings.kernels`` /
``slamnav slam --kernels`` / ``SLAMNAV_KERNELS`` = ``numpy``, ``numba`` or ``auto``
(default). ``auto`` takes numba for long runs (:data:`AUTO_NUMBA_MIN_STEPS`), else
starts on numpy and moves to numba once the state dimension reaches
:data:`AUTO_NUMBA_MIN_DIM`, where the compiled downdate pays for its one-off compile
(see ``docs/ekf-internals.md`` for the measurement); on the way it starts compiling
in a background process (:func:`prefetch`) so that the switch finds a warm cache.
``SLAMNAV_NO_NUMBA=1`` forces numpy everywhere.

Storage convention (all kernels): P is kept exact only on and above the diagonal plus
the full robot block P[:3, :3]; ``*_upper`` kernels read and write only that part,
``mirror_upper`` restores the lower triangle when a full P is needed.
"""

from __future__ import annotations

import os
from types import ModuleType

from . import numpy_backend as _np_mod

__all__ = ["Backend", "get", "resolve_choice", "numba_module", "numba_available",
           "AUTO_NUMBA_MIN_DIM", "AUTO_NUMBA_MIN_STEPS", "AUTO_PREFETCH_DIM",
           "AUTO_PREFETCH_STEPS", "CHOICES",
           "FEJ_MIN_RANGE2", "sensor_params", "NUMPY", "prefetch", "cache_warm"]

FEJ_MIN_RANGE2 = _np_mod.FEJ_MIN_RANGE2
sensor_params = _np_mod.sensor_params

#: accepted backend choices
CHOICES = ("auto", "numpy", "numba")

#: ``auto`` moves a filter to numba from this state dimension 3 + 2n on (n = 100
#: landmarks): measured crossover, see docs/ekf-internals.md
AUTO_NUMBA_MIN_DIM = 203

_NAMES = ("predict_obs", "mahal_matrix", "correct_prep", "gain_factor",
          "fused_update_upper", "sub_outer_upper", "correct_prep_upper", "mirror_upper",
          "flush_cross", "gate_all", "joint_cov", "symmetrize", "rank2_upper", "nn_assign",
          "jcbb_scan")


class Backend:
    """One set of kernels, chosen once per filter.

    Attributes
    ----------
    name : str
        ``"numpy"`` or ``"numba"``.
    predict_obs, mahal_matrix, correct_prep, gain_factor, fused_update_upper,
    sub_outer_upper, correct_prep_upper, mirror_upper, flush_cross, gate_all,
    joint_cov, symmetrize, rank2_upper : callable
        The kernels (signatures as in :mod:`.numpy_backend`).
    nn_assign : callable or None
        Compiled nearest neighbour, None: ``association.nearest_neighbour``.
    jcbb_scan : callable or None
        Compiled fused JCBB scan, None: the two-step path.
    compiled : bool
        Whether the association may use the compiled JCBB search.
    """

    __slots__ = ("name", "compiled") + _NAMES

    def __init__(self, name: str, **fns):
        self.name = name
        self.compiled = name == "numba"
        for k in _NAMES:
            setattr(self, k, fns[k])

    def __repr__(self) -> str:
        return f"Backend({self.name!r})"


NUMPY = Backend(
    "numpy", predict_obs=_np_mod.predict_obs_numpy, mahal_matrix=_np_mod.mahal_matrix_numpy,
    correct_prep=_np_mod.correct_prep_numpy, gain_factor=_np_mod.gain_factor_numpy,
    fused_update_upper=_np_mod.fused_update_upper_numpy,
    sub_outer_upper=_np_mod.sub_outer_upper_numpy,
    correct_prep_upper=_np_mod.correct_prep_upper_numpy,
    mirror_upper=_np_mod.mirror_upper_numpy, flush_cross=_np_mod.flush_cross_numpy,
    gate_all=_np_mod.gate_all_numpy, joint_cov=_np_mod.joint_cov_numpy,
    symmetrize=_np_mod.symmetrize_numpy, rank2_upper=_np_mod.rank2_upper_numpy,
    nn_assign=None, jcbb_scan=None)

_numba: list = []          # [module or None] once tried
_NUMBA_BACKEND: list = []


def _no_numba_env() -> bool:
    return os.environ.get("SLAMNAV_NO_NUMBA", "") not in ("", "0")


def numba_module() -> ModuleType | None:
    """The compiled backend module, imported on first use; None without numba."""
    if _no_numba_env():
        return None
    if not _numba:
        _wait_prefetch()          # a background warm-up fills the cache: load from it
        try:
            from . import numba_backend as nb
        except Exception:  # noqa: BLE001 - numba missing or broken: numpy is always right
            nb = None
        _numba.append(nb)
    return _numba[0]


def numba_available() -> bool:
    """Whether the numba backend can be used (imports numba, compiles nothing)."""
    return numba_module() is not None


def _numba_backend() -> Backend | None:
    if not _NUMBA_BACKEND:
        nb = numba_module()
        _NUMBA_BACKEND.append(None if nb is None else Backend(
            "numba", predict_obs=nb.predict_obs_w, mahal_matrix=nb.mahal_matrix_nb,
            correct_prep=nb.correct_prep_nb, gain_factor=nb.gain_factor_w,
            fused_update_upper=nb.fused_update_upper_w, sub_outer_upper=nb.sub_outer_upper_nb,
            correct_prep_upper=nb.correct_prep_upper_nb, mirror_upper=nb.mirror_upper_nb,
            flush_cross=nb.flush_cross_nb, gate_all=nb.gate_all_w, joint_cov=nb.joint_cov_nb,
            symmetrize=nb.symmetrize_nb, rank2_upper=nb.rank2_upper_nb,
            nn_assign=nb.nn_assign_nb, jcbb_scan=nb.jcbb_scan_nb))
    return _NUMBA_BACKEND[0]


def resolve_choice(choice: str | None = None) -> str:
    """The backend choice in force: ``choice``, else ``SLAMNAV_KERNELS``, else ``auto``.

    ``SLAMNAV_NO_NUMBA=1`` turns every choice into ``numpy``. Raises ``ConfigError`` on an
    unknown name, naming the setting or the variable.
    """
    from ...errors import ConfigError
    env = choice is None
    c = (os.environ.get("SLAMNAV_KERNELS", "").strip() or "auto") if env else choice
    c = c.lower()
    if c not in CHOICES:
        raise ConfigError(f"kernels must be one of {', '.join(CHOICES)} (got {c!r})",
                          key="SLAMNAV_KERNELS" if env else "slam.kernels")
    return "numpy" if _no_numba_env() else c


def get(name: str, dim: int = 0, steps: int | None = None) -> Backend:
    """The backend for ``name`` (``numpy``, ``numba`` or ``auto``) for a problem size.

    ``numba`` without numba installed gives the numpy backend (the numbers are the
    same); ``auto`` gives numba from :data:`AUTO_NUMBA_MIN_DIM` on, or for runs of
    :data:`AUTO_NUMBA_MIN_STEPS` steps or more, when available. The choice depends on
    the problem only (never on timing or the cache), so a run's bytes do not change
    between its first and second time.

    Parameters
    ----------
    name : str
    dim : int
        State dimension 3 + 2n now.
    steps : int, optional
        Length of the run (ODOM + scans) when known in advance.
    """
    name = resolve_choice(name)
    if name == "numba" or (name == "auto" and (
            dim >= AUTO_NUMBA_MIN_DIM or (steps or 0) >= AUTO_NUMBA_MIN_STEPS)):
        b = _numba_backend()
        if b is not None:
            return b
    return NUMPY


# ---------------------------------------------------------------- cold start
#: ``auto`` takes numba from the start for runs of at least this many steps (ODOM +
#: scans): numpy's extra ~0.2 ms per step then outweighs numba's one-off start-up
#: (measured: benchmarks/bench_kernels.py, docs/ekf-internals.md)
AUTO_NUMBA_MIN_STEPS = 20_000

#: ``auto`` starts compiling the numba kernels in a background process (when their
#: on-disk cache is empty) from this state dimension on, half-way to the switch, or
#: at the start of a run of at least AUTO_PREFETCH_STEPS steps (a long run tends to
#: grow a big map: Victoria Park passes n = 100 after 877 of its 7,173 scans)
AUTO_PREFETCH_DIM = 103
AUTO_PREFETCH_STEPS = 10_000

_prefetch: list = []       # [subprocess.Popen] while a warm-up runs


def cache_warm() -> bool:
    """Whether numba's on-disk cache already holds the filter's core kernels."""
    from pathlib import Path

    from . import cache_dir
    loc = cache_dir.location()
    if loc == "none":
        return False
    root = Path(loc)
    pat = "numba_backend._fused_core-*.nbi"
    return root.is_dir() and (any(root.glob(pat)) or any(root.glob("**/" + pat)))


def prefetch() -> bool:
    """Compile the core numba kernels in a background process if their cache is empty.

    Returns at once; the first :func:`numba_module` call waits for that process, then
    loads the kernels from the cache. Nothing happens without numba, with
    ``SLAMNAV_NO_NUMBA``, when numba is already imported here, or when the cache is warm.
    Returns whether a process was started.
    """
    import importlib.util
    import subprocess
    import sys
    if _prefetch or _numba or _no_numba_env() or importlib.util.find_spec("numba") is None:
        return False
    from . import cache_dir
    if cache_dir.configure() == "none" or cache_warm():
        return False
    from .warm import PARTS
    # one process per part: the fused update and the association compile on two cores
    for part in PARTS:
        try:
            p = subprocess.Popen([sys.executable, "-m", "slamnav.slam.kernels.warm", part],
                                 stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                 stderr=subprocess.DEVNULL, env=dict(os.environ))
        except OSError:      # cannot spawn: the kernels compile on first use instead
            break
        _prefetch.append(p)
    return bool(_prefetch)


def _wait_prefetch():
    for p in _prefetch:
        try:
            p.wait(timeout=600)
        except Exception:  # noqa: BLE001 - a stuck warm-up must not hang the run
            p.kill()
    _prefetch.clear()
