"""``pslc rules``: list, show and copy the rule files shipped with pslc."""

from __future__ import annotations

import shutil
from pathlib import Path

import click

from pslc.cli._common import EXIT_INPUT


def _get(name: str):
    from pslc.shipped import find_shipped, shipped_rules

    found = find_shipped(name)
    if found is None:
        names = ", ".join(r.name for r in shipped_rules())
        click.echo(f"error: no shipped rule file `{name}`", err=True)
        click.echo(f"help: the shipped rule files are {names} (`pslc rules` lists them)", err=True)
        raise click.exceptions.Exit(EXIT_INPUT)
    return found


@click.group("rules", invoke_without_command=True)
@click.pass_context
def command(ctx):
    """The rule files shipped with pslc: list them (no subcommand), `show NAME`, `path NAME`,
    or `copy NAME... -o DIR` to start from one. NAME is e.g. `street/paper` or `paper`."""
    if ctx.invoked_subcommand is not None:
        return
    from pslc.shipped import shipped_rules

    every = shipped_rules()
    width = max(len(r.name) for r in every)
    for r in every:
        schema = f"  (schema {r.schema.name})" if r.schema else ""
        click.echo(f"{r.name:<{width}}  {r.summary}{schema}")
    click.echo(f"\n{len(every)} rule files in {every[0].path.parents[1]}; "
               "`pslc rules copy NAME -o DIR` copies one with its schema", err=True)


@command.command("show")
@click.argument("name")
def show(name):
    """Print a shipped rule file."""
    click.echo(_get(name).path.read_text(encoding="utf-8"), nl=False)


@command.command("path")
@click.argument("name")
def path(name):
    """Print the path of a shipped rule file (`pslc lint $(pslc rules path paper)`)."""
    click.echo(str(_get(name).path))


@command.command("copy")
@click.argument("names", nargs=-1, required=True)
@click.option("-o", "--output", default=".", show_default=True, help="folder to copy into")
def copy(names, output):
    """Copy shipped rule files, each with its schema, into a folder. Never overwrites a file."""
    out = Path(output)
    if out.exists() and not out.is_dir():
        click.echo(f"error: output `{output}` exists and is not a folder", err=True)
        raise click.exceptions.Exit(EXIT_INPUT)
    files: dict[str, Path] = {}
    for name in names:
        r = _get(name)
        files.setdefault(r.path.name, r.path)
        if r.schema is not None:
            files.setdefault(r.schema.name, r.schema)
    clash = [n for n in files if (out / n).exists()]
    if clash:
        click.echo(f"error: {', '.join(str(out / n) for n in clash)} already exist{'s' if len(clash) == 1 else ''}; "
                   "nothing was copied", err=True)
        click.echo("help: choose another folder with -o, or move those files away", err=True)
        raise click.exceptions.Exit(EXIT_INPUT)
    if not out.exists():
        click.echo(f"creating {out}", err=True)
        out.mkdir(parents=True)
    for n, src in files.items():
        shutil.copyfile(src, out / n)
        click.echo(f"wrote {out / n}", err=True)
