"""Option parsing shared by the commands: points, TOML settings, deprecated option
names, the record progress bar."""

from __future__ import annotations

import contextlib
import functools
import sys

import click

__all__ = ["FiniteRange", "SEED", "out_dir", "out_file", "parse_point", "settings_from_toml",
           "deprecated_alias", "record_progress", "ros_bag_options", "dataset_file_options",
           "RESULT_DIR", "SCENARIO_OUT", "SCENARIO_SEED", "MRCLAM_ROBOT",
           "scenario_set_option", "settings_config_option"]


class FiniteRange(click.FloatRange):
    """:class:`click.FloatRange` that also refuses NaN and ±inf (click's lets NaN
    through every bound, and inf through an open-ended one)."""

    def convert(self, value, param, ctx):
        import math
        v = super().convert(value, param, ctx)
        if v is not None and not math.isfinite(v):
            self.fail(f"{value!r} is not a finite number.", param, ctx)
        return v


#: A seed as the settings accept it (numpy takes any size; the recorded scenario
#: must read back, and its ``seed`` is below 2**63)
SEED = click.IntRange(0, 2**63 - 1)


def deprecated_alias(old: str, dest: str, new: str, **option_kwargs):
    """Keep an old option name working, hidden from ``--help``, with a warning.

    Decorates a click command callback (below ``@click.command``): adds a hidden option
    ``old`` whose value goes to the callback's ``dest`` parameter unless ``new`` was
    itself given on the command line.

    Parameters
    ----------
    old : str
        The old option declaration, e.g. ``"--gate"`` or ``"--figure/--no-figure"``.
    dest : str
        The callback parameter the new option fills.
    new : str
        The new option's name, shown in the warning.
    **option_kwargs
        Passed to :func:`click.option` (``type``, ``is_flag`` ...); the default is None.
    """
    hidden_name = f"{dest}__deprecated"
    shown_old = old.split("/")[0]

    def deco(f):
        @functools.wraps(f)
        def wrapper(*args, **kwargs):
            value = kwargs.pop(hidden_name, None)
            if value is not None:
                click.echo(f"slamnav: warning: {shown_old} is deprecated; use {new}", err=True)
                ctx = click.get_current_context()
                if ctx.get_parameter_source(dest) != click.core.ParameterSource.COMMANDLINE:
                    kwargs[dest] = value
            return f(*args, **kwargs)

        return click.option(old, hidden_name, hidden=True, default=None,
                            **option_kwargs)(wrapper)
    return deco


@contextlib.contextmanager
def record_progress(progress: bool | None, desc: str, min_records: int = 20000):
    """A tqdm bar over records on stderr, as a ``callback(done, total)`` (or None).

    The bar opens at the first call, when the total is known, and only for runs of
    ``min_records`` records or more.

    Parameters
    ----------
    progress : bool or None
        ``--progress/--no-progress``; None: when stderr is a terminal.
    desc : str
        The bar's label.
    min_records : int
        Fewer records than this get no bar (the run is short).
    """
    if not (progress if progress is not None else sys.stderr.isatty()):
        yield None
        return
    bars = []

    def cb(done, total):
        if total < min_records:
            return
        if not bars:
            from tqdm import tqdm
            bars.append(tqdm(total=total, unit="rec", desc=desc, file=sys.stderr,
                             leave=False))
        bars[0].n = done
        bars[0].refresh()

    try:
        yield cb
    finally:
        for b in bars:
            b.close()


def association_phrase(scores, against: str) -> str:
    """"association 99.5 % right (17 wrong, 0 duplicate landmarks, against …)" from
    :func:`slamnav.metrics.association_scores`; "" when there is nothing scored."""
    if not scores or scores.get("precision") is None:
        return ""
    return (f"association {100 * scores['precision']:.1f} % right ({scores['wrong']} wrong, "
            f"{scores['duplicates']} duplicate landmarks, against {against})")


def parse_point(text: str, key: str, allow_heading: bool = False) -> list[float]:
    """``"X,Y"`` (or ``"X,Y,TH"``) as floats.

    Parameters
    ----------
    text : str
    key : str
        The option, named in the error (``--start``).
    allow_heading : bool
        Accept a third value (heading, rad).

    Returns
    -------
    list of float
        2 (or 3) finite values.

    Raises
    ------
    InputError
        Wrong count, a non-number or a non-finite value, naming ``key``.
    """
    import math

    from ..errors import InputError
    parts = [p.strip() for p in str(text).split(",")]
    want = "X,Y[,TH]" if allow_heading else "X,Y"
    try:
        vals = [float(p) for p in parts]
    except ValueError:
        raise InputError(f"expected {want} numbers, got {text!r}", key=key) from None
    if len(vals) not in ((2, 3) if allow_heading else (2,)):
        raise InputError(f"expected {want}, got {text!r}", key=key)
    if not all(math.isfinite(v) for v in vals):
        raise InputError(f"non-finite value in {text!r}", key=key)
    return vals


def settings_from_toml(cls, section: str, config, options: dict):
    """Settings ``cls`` from an optional TOML file (its ``[section]`` table, or the top
    level) with the command-line ``options`` (None = not given) on top.

    Parameters
    ----------
    cls : type
        A :class:`slamnav.config.Settings` subclass.
    section : str
        Table name in the TOML (``"field"``, ``"planner"``).
    config : str or Path or None
        The TOML file.
    options : dict
        Settings key → value; None values are left to the file/defaults.

    Returns
    -------
    cls instance

    Raises
    ------
    ConfigError
        Unreadable file, invalid TOML, a bad key or value — naming the file (or
        "command line") and the key.
    """
    from ..config import load_settings
    from ..config.base import read_toml, toml_section
    data: dict = {}
    source = None
    if config is not None:
        source = str(config)
        data = toml_section(read_toml(config), section, config)
    for k, v in options.items():
        if v is not None:
            data[k] = v
            source = source or "command line"
    return load_settings(cls, data, source=source)


def _stack(f, options):
    """Apply click option decorators so that they list in the given order."""
    for opt in reversed(options):
        f = opt(f)
    return f


def ros_bag_options(f):
    """The ROS-bag flags of ``dataset`` and ``convert`` (``odom_topic``, ``scan_topic``,
    ``base_frame``, ``laser_offset``)."""
    return _stack(f, [
            click.option("--odom", "odom_topic", default=None, metavar="TOPIC",
                         help="rosbag: the nav_msgs/Odometry topic (default: the only one)."),
            click.option("--scan", "scan_topic", default=None, metavar="TOPIC",
                         help="rosbag: the sensor_msgs/LaserScan topic (default: the only "
                         "one)."),
            click.option("--base-frame", default=None, metavar="FRAME",
                         help="rosbag: the robot frame (default: the odometry's "
                         "child_frame_id)."),
            click.option("--laser-offset", default=None, metavar="X,Y,TH",
                         help="rosbag: laser mounting in the robot frame, m,m,rad (when "
                         "/tf_static has none; overrides it).")])


def dataset_file_options(f):
    """How ``dataset`` and ``convert`` read a dataset's files (``max_range``,
    ``loader_``, ``strict``, then the :func:`ros_bag_options`)."""
    return _stack(ros_bag_options(f), [
        click.option("--max-range", type=float, default=None,
                     help="Victoria Park / car park: drop detections beyond this range, m."),
        click.option("--loader", "loader_", multiple=True, metavar="KEY=VALUE",
                     help="Loader option (odometry noise, extraction), e.g. --loader "
                     "sigma_steer_rad=0.1; see docs/datasets.md (repeatable)."),
        click.option("--strict", is_flag=True, help="Freiburg: stop at the first bad line "
                     "instead of dropping it.")])


def out_dir(ctx, param, value):
    """Click callback of an output-folder option (``--out DIR``): refuse an empty path,
    a file, a parent that is a file; remove stale temporary files a killed run left."""
    if value is None:
        return value
    from ..io.atomic import check_out_path
    check_out_path(value, key=_opt(param), folder=True)
    return value


def out_file(ctx, param, value):
    """Click callback of an output-file option (``--out FILE``), as :func:`out_dir`."""
    if value is None:
        return value
    from ..io.atomic import check_out_path
    check_out_path(value, key=_opt(param), folder=False)
    return value


def _opt(param) -> str:
    return max(param.opts, key=len) if param is not None and param.opts else "--out"


#: ``--robot`` of ``dataset`` and ``convert``
MRCLAM_ROBOT = click.option("--robot", type=int, default=None,
                            help="MRCLAM robot number (default 1).")

#: ``--out DIR`` of the commands that write one result folder (``plan``, ``field``,
#: ``dataset``)
RESULT_DIR = click.option("--out", "-o", callback=out_dir, required=True,
                          type=click.Path(file_okay=False, path_type=str),
                          help="Result directory.")

#: ``--out DIR`` (parameter ``out_dir``) and ``--seed`` of the closed-loop scenario
#: commands (``mission``, ``navigate``)
SCENARIO_OUT = click.option("--out", "-o", "out_dir", callback=out_dir, required=True,
                            metavar="DIR", help="Result directory.")
SCENARIO_SEED = click.option("--seed", type=SEED, default=None,
                             help="Seed (overrides the scenario's).")


def scenario_set_option(examples: str):
    """``--set KEY=VALUE`` (parameter ``overrides``) of the commands that run one
    scenario (``simulate``, ``navigate``, ``mission``); ``examples`` shows a few."""
    return click.option("--set", "overrides", multiple=True, metavar="KEY=VALUE",
                        help=f"Override a scenario setting by dotted key (TOML value), "
                        f"e.g. {examples}. Repeatable.")


def settings_config_option(cls_name: str, section: str):
    """``--config TOML`` of a command whose options are one settings model's keys
    (read by :func:`settings_from_toml`)."""
    return click.option("--config", type=click.Path(dir_okay=False, path_type=str),
                        default=None, help=f"TOML with {cls_name} (a [{section}] section "
                        "or top-level keys); the options above override it.")
