"""``pslc docs``: list and print the documentation, which the wheel ships with pslc."""

from __future__ import annotations

import click

from pslc.cli._common import EXIT_INPUT


@click.command("docs")
@click.argument("name", required=False)
@click.option("--path", "show_path", is_flag=True, help="print the page's path instead of its text")
def command(name, show_path):
    """The documentation: list the pages (no NAME), or print one (`pslc docs experiment`).
    The messages of pslc point here for details."""
    from pslc.shipped import find_doc, shipped_docs

    if name is None:
        every = shipped_docs()
        width = max(len(d.name) for d in every)
        for d in every:
            click.echo(f"{d.name:<{width}}  {d.title}")
        click.echo(f"\n{len(every)} pages in {every[0].path.parent}; `pslc docs NAME` prints one", err=True)
        return
    doc = find_doc(name)
    if doc is None:
        click.echo(f"error: no documentation page `{name}`", err=True)
        click.echo("help: the pages are " + ", ".join(d.name for d in shipped_docs())
                   + " (`pslc docs` lists them)", err=True)
        raise click.exceptions.Exit(EXIT_INPUT)
    click.echo(str(doc.path) if show_path else doc.path.read_text(encoding="utf-8"), nl=show_path)
