"""Sweep run kinds on recorded data: ``dataset`` (a real dataset folder) and
``mrclam-sim`` (a simulated MRCLAM-format recording per seed).

A run is loader → (perturbation) → filter → scores against the dataset's ground truth,
the validation protocol of ``docs/real-data.md`` as one function of (settings, seed).
Its "scenario" is a study spec: a TOML file or ``NAME:PATH``, with the tables

``[dataset]``
    ``name`` (a loader of :data:`slamnav.datasets.DATASETS` with ground truth),
    ``path`` (the folder; in a file, relative to the file), ``robot`` (MRCLAM).
``[loader]``
    The loader's options (its ``DEFAULTS``; ``"auto"`` where it allows it).
``[slam]``
    Filter settings (``SlamSettings`` keys) over the loader's filter defaults;
    ``association = "known"`` loads the dataset's landmark ids (default ``"nn"``).
``[perturb]`` (MRCLAM)
    :class:`PerturbSettings`: odometry scales and bias, extra odometry noise,
    measurement outliers, a start heading error.
``[sim]``, ``[draw]`` (``mrclam-sim`` only)
    Fixed options of :func:`slamnav.datasets.mrclam_sim.write_mrclam_like` and the
    options drawn per seed (key = [low, high]; default
    :data:`slamnav.datasets.mrclam_sim.STUDY_DRAWS`; a key fixed in ``[sim]`` is not
    drawn).

Every key is validated (and every default resolved) when the sweep is planned; the
resolved settings, not the spec, key a run. Randomness: the simulated recording from
``default_rng(seed)`` (as ``benchmarks/bench_mrclam_sim.py``), the perturbation from
a child of ``SeedSequence(seed)``. A real recording without random perturbation gives
the same numbers for every seed.
"""

from __future__ import annotations

import difflib
import math
import tempfile
from pathlib import Path
from typing import Any, Literal, Mapping

import numpy as np
from pydantic import Field

from ..config.base import Settings, apply_overrides, load_settings, read_toml
from ..config.slam import SlamSettings
from ..datasets.base import merge_slam_defaults
from ..errors import ConfigError, InputError
from .runners import RunOutput

__all__ = ["DatasetSource", "PerturbSettings", "DatasetStudy", "resolve_dataset",
           "resolve_mrclam_sim", "run_dataset_kind", "study_from_spec", "TRUTHLESS"]

#: loaders without ground truth: nothing to score, not a sweep kind's dataset
TRUTHLESS = ("rosbag",)


class DatasetSource(Settings):
    """Which recording: a loader name, its folder (absolute) and the MRCLAM robot."""

    name: str
    path: str
    robot: int | None = Field(None, ge=1)


class PerturbSettings(Settings):
    """Perturbations of an MRCLAM recording (:mod:`slamnav.datasets.validation`).

    Attributes
    ----------
    omega_factor, v_factor : float
        Turn-rate and speed commands scaled by these (> 0).
    omega_bias : float
        Added to every turn-rate command, rad/s.
    noise_factor : float
        ≥ 1: white noise of std √(N−1)·σ(command) added to the commands, σ the
        loader's noise model (``noise_model``), so the odometry error variance is N
        times the model's ("noise ×2").
    outliers : float
        Fraction of the robot's landmark sightings given a gross range and bearing
        error, in [0, 1].
    heading_error_deg : float
        The filter (and dead reckoning) start this far off the true heading, deg;
        scored against the true start.
    noise_model : dict
        The noise model of ``noise_factor`` (resolved: the MRCLAM loader's defaults for
        keys not given).
    """

    omega_factor: float = Field(1.0, gt=0, le=100)
    v_factor: float = Field(1.0, gt=0, le=100)
    omega_bias: float = Field(0.0, ge=-10, le=10)
    noise_factor: float = Field(1.0, ge=1, le=10000)
    outliers: float = Field(0.0, ge=0, le=1)
    heading_error_deg: float = Field(0.0, ge=-180, le=180)
    noise_model: dict[str, float] = {}

    @property
    def changes_files(self) -> bool:
        """Whether the recording's files are perturbed (a perturbed copy is needed)."""
        return (self.omega_factor != 1 or self.v_factor != 1 or self.omega_bias != 0
                or self.noise_factor > 1 or self.outliers > 0)

    @property
    def active(self) -> bool:
        return self.changes_files or self.heading_error_deg != 0


class DatasetStudy(Settings):
    """The resolved settings of one ``dataset`` / ``mrclam-sim`` run (what keys it)."""

    source: Literal["dataset", "mrclam-sim"]
    dataset: DatasetSource | None = None
    sim: dict[str, Any] | None = None
    draw: dict[str, tuple[float, float]] = {}
    loader: dict[str, float | str] = {}
    perturb: PerturbSettings = PerturbSettings()
    slam: SlamSettings


_TABLES = {"dataset": ("dataset", "loader", "slam", "perturb"),
           "mrclam-sim": ("sim", "draw", "loader", "slam", "perturb")}


def _unknown(key: str, choices, path, what="key", word: str | None = None) -> ConfigError:
    """'unknown ...; did you mean' for ``word`` (default the key's last part)."""
    word = key.rsplit(".", 1)[-1] if word is None else word
    close = difflib.get_close_matches(word, list(choices), n=1)
    hint = f"; did you mean '{close[0]}'?" if close else f"; expected one of: {', '.join(choices)}"
    return ConfigError(f"unknown {what}{hint}", path=path, key=key)


def _read_spec(scenario: str | None, kind: str) -> tuple[dict, str | None]:
    """The spec's data and the file it came from (None for NAME:PATH or none)."""
    from ..datasets import DATASETS

    if scenario in (None, "", kind):
        return {}, None
    text = str(scenario)
    name, sep, rest = text.partition(":")
    if kind == "dataset" and sep and name in DATASETS:
        return {"dataset": {"name": name, "path": rest}}, None
    p = Path(text)
    if p.suffix.lower() == ".toml" or p.is_file():
        data = read_toml(p, ConfigError)
        ds = data.get("dataset")
        if isinstance(ds, dict) and isinstance(ds.get("path"), str):
            # a path in the file is relative to the file
            ds["path"] = str((p.parent / ds["path"]) if not Path(ds["path"]).is_absolute()
                             else Path(ds["path"]))
        return data, str(p)
    if kind == "dataset":
        raise InputError(f"expected NAME:PATH (NAME one of: {', '.join(DATASETS)}) or a "
                         f"TOML file with a [dataset] table, got {text!r}", key="SCENARIO")
    raise InputError(f"expected a TOML file (or nothing) for kind mrclam-sim, got {text!r}",
                     key="SCENARIO")


def _table(data: Mapping, name: str, path) -> dict:
    v = data.get(name, {})
    if not isinstance(v, Mapping):
        raise ConfigError(f"must be a table ([{name}] or {name}.KEY=...)", path=path, key=name)
    return dict(v)


def _nested(cls, data: dict, prefix: str, path):
    """``load_settings`` with the error's key under ``prefix``."""
    try:
        return load_settings(cls, data)
    except ConfigError as exc:
        key = f"{prefix}.{exc.key}" if exc.key else prefix
        raise ConfigError(exc.reason, path=path, key=key) from None


def _loader_module(name: str, path):
    import importlib

    from ..datasets import DATASETS
    if name not in DATASETS or name in TRUTHLESS:
        names = [n for n in DATASETS if n not in TRUTHLESS]
        why = (f"{name} has no ground truth to score against; expected one of: "
               f"{', '.join(names)}" if name in TRUTHLESS else None)
        if why:
            raise ConfigError(why, path=path, key="dataset.name")
        raise _unknown("dataset.name", names, path, what=f"dataset {name!r}", word=name)
    return importlib.import_module(f"slamnav.datasets.{DATASETS[name][0]}")


def _resolve_loader(mod, name: str, given: dict, path) -> dict:
    from ..datasets import check_loader_options
    from ..datasets.options import merge_options
    defaults = dict(getattr(mod, "DEFAULTS", {}))
    try:
        opts = merge_options(defaults, given, f"{name} loader",
                             auto_keys=getattr(mod, "AUTO_KEYS", ()))
        check_loader_options(opts)
    except InputError as exc:
        raise ConfigError(exc.reason, path=path, key=f"loader.{exc.key}") from None
    return opts


def _number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


#: ``[sim]`` keys that are switches: 0 or 1, never drawn
_SIM_SWITCHES = ("range_is_depth",)


def _check_sim_value(key: str, v, default, path) -> None:
    """A ``[sim]`` value: a number >= 0 (> 0 for the duration), 0 or 1 for a switch, or
    [width, height] > 0."""
    if key in _SIM_SWITCHES:
        ok, want = _number(v) and v in (0, 1), "0 or 1"
    elif isinstance(default, tuple):
        ok, want = (isinstance(v, (list, tuple)) and len(v) == 2
                    and all(_number(x) and x > 0 for x in v)), "[width, height] in m, > 0"
    elif key == "duration_s":
        ok, want = _number(v) and v > 0, "a number > 0"
    else:
        ok, want = _number(v) and v >= 0, "a number >= 0"
    if not ok:
        raise ConfigError(f"bad value {v!r} (expected {want})", path=path, key=f"sim.{key}")


def study_from_spec(data: Mapping, kind: str, path: str | None = None) -> DatasetStudy:
    """Validate a spec (the tables of the module docstring) into a :class:`DatasetStudy`.

    Raises
    ------
    ConfigError, InputError
        Unknown table or key (with a "did you mean"), unknown dataset, missing folder,
        a robot the folder does not have, a perturbation of a non-MRCLAM dataset.
    """
    from ..datasets.mrclam_sim import SIM_DEFAULTS, STUDY_DRAWS
    from ..datasets.validation import NOISE_KEYS

    for k in data:
        if k not in _TABLES[kind]:
            raise _unknown(k, _TABLES[kind], path, what="table")
    if kind == "dataset":
        ds = _table(data, "dataset", path)
        for k in ds:
            if k not in DatasetSource.model_fields:
                raise _unknown(f"dataset.{k}", list(DatasetSource.model_fields), path)
        if "name" not in ds:
            raise ConfigError("missing: the loader's name (e.g. NAME:PATH as SCENARIO, or "
                              "--set dataset.name=mrclam)", path=path, key="dataset.name")
        if "path" not in ds:
            raise ConfigError("missing: the dataset folder", path=path, key="dataset.path")
        name = str(ds["name"])
        mod = _loader_module(name, path)
        from ..datasets.base import need_folder
        folder = need_folder(Path(str(ds["path"])).expanduser()).resolve()
        robot = ds.get("robot")
        if name == "mrclam":
            from ..datasets.mrclam import robots_in
            robot = 1 if robot is None else robot
            have = robots_in(folder)
            if not have:
                raise InputError("no RobotN_Odometry.dat here: not an MRCLAM dataset folder",
                                 path=str(folder))
            if isinstance(robot, int) and not isinstance(robot, bool) and robot not in have:
                raise ConfigError(f"no robot {robot} in {folder} (robots found: "
                                  f"{', '.join(map(str, have))})", path=path,
                                  key="dataset.robot")
        elif robot is not None:
            raise ConfigError(f"applies to mrclam only, not {name}", path=path,
                              key="dataset.robot")
        source = _nested(DatasetSource, {"name": name, "path": str(folder), "robot": robot},
                         "dataset", path)
        sim, draw = None, {}
    else:
        from ..datasets import mrclam as mod
        name = "mrclam"
        source = None
        sim_given = _table(data, "sim", path)
        for k, v in sim_given.items():
            if k not in SIM_DEFAULTS:
                raise _unknown(f"sim.{k}", list(SIM_DEFAULTS), path)
            _check_sim_value(k, v, SIM_DEFAULTS[k], path)
        draw_given = _table(data, "draw", path)
        draw = {k: tuple(v) for k, v in STUDY_DRAWS.items() if k not in sim_given}
        for k, v in draw_given.items():
            if k not in SIM_DEFAULTS or isinstance(SIM_DEFAULTS[k], tuple) \
                    or k in _SIM_SWITCHES:
                raise _unknown(f"draw.{k}", [n for n, d in SIM_DEFAULTS.items()
                                             if not isinstance(d, tuple)
                                             and n not in _SIM_SWITCHES], path)
            if k in sim_given:
                raise ConfigError("both fixed in [sim] and drawn", path=path, key=f"draw.{k}")
            if not (isinstance(v, (list, tuple)) and len(v) == 2
                    and all(_number(x) for x in v) and v[0] <= v[1]):
                raise ConfigError(f"expected [low, high] with low <= high, got {v!r}",
                                  path=path, key=f"draw.{k}")
            draw[k] = (float(v[0]), float(v[1]))
        sim = {k: (list(v) if isinstance(v, tuple) else v) for k, v in
               {**SIM_DEFAULTS, **sim_given}.items() if k not in draw}
        sim = {k: ([float(x) for x in v] if isinstance(v, list) else float(v))
               for k, v in sim.items()}
        lo, hi = ({**SIM_DEFAULTS, **sim_given}.get(k) for k in ("min_range_m", "max_range_m"))
        if "min_range_m" not in draw and "max_range_m" not in draw and lo >= hi:
            raise ConfigError(f"min_range_m {lo:g} must be below max_range_m {hi:g} (the "
                              "camera would see nothing)", path=path, key="sim.min_range_m")
    loader = _resolve_loader(mod, name, _table(data, "loader", path), path)
    slam_given = _table(data, "slam", path)
    if "initial_pose" in slam_given:
        raise ConfigError("the start pose is the dataset's (use perturb.heading_error_deg "
                          "for a wrong start)", path=path, key="slam.initial_pose")
    defaults = {"association": "nn", **dict(getattr(mod, "SLAM_DEFAULTS", {}))}
    known = slam_given.get("association", defaults["association"]) == "known"
    slam_data = merge_slam_defaults(defaults, dict(getattr(mod, "SLAM_DEFAULTS_KNOWN", {})),
                                    dict(slam_given), known)
    slam = _nested(SlamSettings, slam_data, "slam", path)
    if slam.association == "known" and name in ("victoria-park", "car-park"):
        raise ConfigError(f"{name} has no landmark ids (its association is unknown)",
                          path=path, key="slam.association")
    pert_given = _table(data, "perturb", path)
    model = pert_given.get("noise_model", {})
    if isinstance(model, Mapping):
        for k in model:
            if k not in NOISE_KEYS:
                raise _unknown(f"perturb.noise_model.{k}", NOISE_KEYS, path)
        if name == "mrclam":
            from ..datasets.mrclam import nominal_noise
            pert_given["noise_model"] = {**nominal_noise(NOISE_KEYS), **model}
    perturb = _nested(PerturbSettings, pert_given, "perturb", path)
    if perturb.active and name != "mrclam":
        raise ConfigError(f"perturbations apply to MRCLAM recordings only, not {name}",
                          path=path, key="perturb")
    return DatasetStudy(source=kind, dataset=source, sim=sim, draw=draw, loader=loader,
                        perturb=perturb, slam=slam)


def resolve_dataset(scenario: str | None, overrides: Mapping[str, Any]) -> DatasetStudy:
    """The resolver of kind ``dataset``: spec (``NAME:PATH`` or TOML) + dotted overrides."""
    data, path = _read_spec(scenario, "dataset")
    return study_from_spec(apply_overrides(data, dict(overrides)), "dataset", path)


def resolve_mrclam_sim(scenario: str | None, overrides: Mapping[str, Any]) -> DatasetStudy:
    """The resolver of kind ``mrclam-sim``: optional TOML spec + dotted overrides."""
    data, path = _read_spec(scenario, "mrclam-sim")
    return study_from_spec(apply_overrides(data, dict(overrides)), "mrclam-sim", path)


def perturb_rng(seed: int) -> np.random.Generator:
    """The perturbation's generator: a child of ``SeedSequence(seed)`` (independent of
    ``default_rng(seed)``, which draws a simulated recording)."""
    return np.random.default_rng(np.random.SeedSequence(int(seed)).spawn(1)[0])


def run_dataset_kind(study: DatasetStudy, seed: int, out_dir: Path | None) -> RunOutput:
    """One run: (simulate) → (perturb) → load → filter → scores.

    Metrics: :func:`slamnav.datasets.validation.validation_metrics` (ATE anchored and
    aligned, landmarks, pose NEES median and fraction in band, dead reckoning, the
    odometry scales used), plus ``sim.*`` (the drawn values and the recording's counts)
    and ``perturb.outliers_injected``. Series: ``nees_t``/``nees`` (pose NEES against
    Vicon), ``nis_t``/``nis``, ``err_t``/``pos_err`` (m). With ``out_dir``: the result
    files of ``slamnav dataset`` (no figures).
    """
    from ..datasets import load_dataset
    from ..datasets.runner import dataset_settings, run_dataset, write_run
    from ..datasets.validation import (perturb_mrclam, pose_nees_series, validation_metrics,
                                       with_heading_error)
    from ..metrics.scores import truth_at

    extra: dict[str, Any] = {}
    p = study.perturb
    with tempfile.TemporaryDirectory(prefix="slamnav-dataset-") as tmp:
        if study.source == "mrclam-sim":
            from ..datasets.mrclam_sim import write_drawn
            folder = Path(tmp) / "recording"
            info = write_drawn(folder, np.random.default_rng(int(seed)), study.draw,
                               **{k: (tuple(v) if isinstance(v, list) else v)
                                  for k, v in (study.sim or {}).items()})
            extra.update({f"sim.{k}": v for k, v in info["drawn"].items()})
            extra.update({f"sim.{k}": int(v) for k, v in info["counts"].items()})
            name, robot = "mrclam", 1
        else:
            folder, name, robot = Path(study.dataset.path), study.dataset.name, study.dataset.robot
        if p.changes_files:
            info = perturb_mrclam(folder, Path(tmp) / "perturbed", omega_factor=p.omega_factor,
                                  v_factor=p.v_factor, omega_bias=p.omega_bias,
                                  noise_factor=p.noise_factor, outlier_frac=p.outliers,
                                  rng=perturb_rng(seed), robots=[robot],
                                  noise_model=p.noise_model)
            folder = info["folder"]
            extra["perturb.outliers_injected"] = int(info["per_robot"][robot].get("outliers", 0))
        known = study.slam.association == "known"
        ds = load_dataset(name, folder, robot=robot, known_ids=known, **study.loader)
        true_start = np.array(ds.start_pose, float)
        if p.heading_error_deg:
            ds = with_heading_error(ds, math.radians(p.heading_error_deg))
        over = study.slam.model_dump(exclude={"initial_pose"})
        res = run_dataset(ds, dataset_settings(ds, over, known_ids=known),
                          score_start=true_start)
        metrics = validation_metrics(res)
        metrics.update(extra)
        run = res.run
        series = {"nis_t": np.asarray(run.nis_t, float), "nis": np.asarray(run.nis, float)}
        if ds.truth.th is not None and len(ds.truth.t):
            series["nees_t"], series["nees"] = pose_nees_series(run.times, run.poses,
                                                                run.pose_covs, ds.truth)
        if len(ds.truth.t):
            ok, ref = truth_at(ds.truth.t, ds.truth.poses(), run.times)
            series["err_t"] = np.asarray(run.times, float)[ok]
            series["pos_err"] = np.hypot(*(run.poses[ok, :2] - ref[:, :2]).T)
        if out_dir is not None:
            write_run(out_dir, res)
    return RunOutput(metrics=metrics, series=series)
