"""``slamnav calibrate mrclam PATH | LOG``: odometry scales and the drive's time constant
estimated from the log itself."""

from __future__ import annotations

import click

from ._options import out_file


def _unresolved(sigma_b) -> str:
    # the ML puts the pairs' own bearing noise at ~0 when the odometry noise floor
    # (sigma_omega_radps) already explains them: say so rather than print 3e-10
    return ", not resolved: the odometry's noise floor explains the pairs" \
        if sigma_b is not None and sigma_b < 1e-4 else ""


@click.command(name="calibrate")
@click.argument("what", type=click.Path(path_type=str))
@click.argument("path", required=False, type=click.Path(path_type=str))
@click.option("--robot", "robots", type=int, multiple=True,
              help="MRCLAM robot (repeatable; default every robot in the folder).")
@click.option("--out", "-o", callback=out_file, type=click.Path(dir_okay=False, path_type=str),
              default=None,
              help="Write the results here (JSON).")
def command(what, path, robots, out):
    """Estimate the odometry scales (actual / commanded turn rate and speed), the
    drive's dead time and time constant and the turn noise from a log without ground
    truth or landmark ids: 'slamnav
    calibrate mrclam PATH [--robot N]' or 'slamnav calibrate LOG'. Also the curvature
    bias (a turn per metre driven that the commands do not give, as unequal wheels
    make). Prints them and writes them with --out."""
    import math

    from .. import api

    results = api.calibrate(what, path, robots=robots, out=out)
    for name, c in results.items():
        click.echo(f"{name}: omega_scale {c['omega_scale']}, v_scale {c['v_scale']}, "
                   f"odom_lag_s {c['lag_s']}, odom_tau_s {c['tau_s']} "
                   f"({c.get('turning_inliers', 0)} sighting pairs through turns, "
                   f"{c.get('straight_inliers', 0)} on straight stretches)")
        if c.get("curvature_rad_m") is not None:
            click.echo(f"  curvature bias curvature_rad_m {c['curvature_rad_m']} (turn per metre "
                       f"driven the commands do not give, "
                       f"{math.degrees(c['curvature_rad_m']):+.1f} deg/m; from the straight pairs)")
        if c.get("sigma_omega_frac") is not None:
            click.echo(f"  turn noise sigma_omega_frac {c['sigma_omega_frac']} (std per "
                       f"sample / |omega|, white; from {c['turning_noise_pairs']} pairs "
                       f"through turns; pair bearing noise {c['sigma_pair_b_rad']:.3g} rad"
                       f"{_unresolved(c['sigma_pair_b_rad'])})")
    if what == "mrclam" and len(results) == 1:
        c = next(iter(results.values()))
        if c["omega_scale"] is not None and c["v_scale"] is not None:
            click.echo(f"  the loader estimates omega_scale, odom_lag_s and odom_tau_s like this "
                       f"on every load; to fix them: --loader omega_scale={c['omega_scale']} "
                       f"--loader odom_lag_s={c['lag_s']} --loader odom_tau_s={c['tau_s']} "
                       f"(v_scale is fitted too; the default keeps "
                       f"v_scale=1: docs/real-data.md)")
    if out:
        click.echo(f"wrote {out}")
    return 0
