"""``pslc lsp``: run the language server on standard input and output."""

from __future__ import annotations

import click

from pslc.cli._common import EXIT_TOOL


@click.command("lsp")
@click.option("--stdio", is_flag=True, help="talk over standard input/output (the default and only transport)")
def command(stdio):
    """Serve the Language Server Protocol for rule files and schemas (editors start this)."""
    try:
        from pslc.lsp.server import main
    except ImportError as e:
        click.echo(f"error: `pslc lsp` needs the `lsp` extra ({e.name} is missing)", err=True)
        click.echo('help: pip install "pslc[lsp]"', err=True)
        raise click.exceptions.Exit(EXIT_TOOL)
    rc = main()
    if rc:
        raise click.exceptions.Exit(rc)
