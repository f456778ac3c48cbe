"""``slamnav scenarios``: list the bundled scenarios, one per line, name first."""

from __future__ import annotations

import click


@click.command("scenarios", context_settings={"help_option_names": ["-h", "--help"]})
@click.option("--names-only", is_flag=True, help="Print only the names (for scripts).")
def command(names_only: bool):
    """List the bundled scenarios: NAME, then its one-line description.

    Run one with `slamnav simulate NAME --out DIR`; copy its file from the
    package's scenarios/ folder (or a run's DIR/scenario.toml) to make your own.
    """
    from ..scenarios import list_scenarios
    rows = list_scenarios()
    width = max((len(n) for n, _ in rows), default=0)
    for name, desc in rows:
        click.echo(name if names_only or not desc else f"{name:<{width}}  {desc}")
    return 0
