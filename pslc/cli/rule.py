"""``pslc rule CODE|NAME``: print a diagnostic code's documentation."""

from __future__ import annotations

import difflib

import click

from pslc.cli._common import EXIT_INPUT


@click.command("rule")
@click.argument("code", required=False)
@click.option("--all", "show_all", is_flag=True, help="print the documentation of every code")
def command(code, show_all):
    """Explain a diagnostic code, given as `PSL201` or `singleton-variable`."""
    from pslc.codes import lookup, markdown, registry

    if show_all:
        click.echo(markdown(), nl=False)
        return
    if not code:
        raise click.UsageError("give a code such as `PSL201` or a name, or `--all`")
    found = lookup(code)
    if found is None:
        keys = list(registry()) + [c.name for c in registry().values()]
        close = difflib.get_close_matches(code.upper() if code[:3].upper() == "PSL" else code.lower(),
                                          keys, n=3)
        hint = f"; did you mean {', '.join(f'`{c}`' for c in close)}?" if close else ""
        click.echo(f"error: unknown code `{code}`{hint}", err=True)
        click.echo("help: `pslc rule --all` lists every code", err=True)
        raise click.exceptions.Exit(EXIT_INPUT)
    click.echo(found.doc(), nl=False)
