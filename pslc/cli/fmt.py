"""``pslc fmt FILE...``: rewrite rule files in the canonical form.

``--check`` exits 1 when a file would change, ``--diff`` prints the changes
instead of writing them, and ``-`` formats standard input to standard output.
A file with syntax errors is never rewritten.
"""

from __future__ import annotations

import difflib
import sys
from pathlib import Path

import click

from pslc.cli._common import EXIT_INPUT, EXIT_OK, echo_diagnostics
from pslc.errors import PslcError


def write_atomically(path: Path, text: str) -> None:
    """Replace ``path`` by ``text`` in one step (:func:`pslc.outputs.write_atomic`: the
    mode is kept and a symlink is written through to its target)."""
    from pslc.outputs import write_atomic

    write_atomic(path, text, what="formatted file")


def _diff(name: str, before: str, after: str) -> str:
    return "".join(difflib.unified_diff(before.splitlines(keepends=True), after.splitlines(keepends=True),
                                        fromfile=f"a/{name}", tofile=f"b/{name}"))


def _format(name: str, text: str, width: int):
    from pslc.errors import ParseError
    from pslc.syntax.unparse import format_text

    try:
        return format_text(text, name, width), None
    except ParseError as e:
        return None, list(e.diagnostics)


@click.command("fmt")
@click.argument("files", nargs=-1, required=True)
@click.option("--check", is_flag=True, help="write nothing; exit 1 if a file would change")
@click.option("--diff", "show_diff", is_flag=True, help="print a unified diff instead of writing")
@click.option("--line-width", "width", type=click.IntRange(40, 1000), default=100, show_default=True,
              help="wrap rules longer than this")
def command(files, check, show_diff, width):
    """Format rule files in place (deterministic, idempotent, comments kept)."""
    from pslc.api import read_rule_file

    status, changed, failed = EXIT_OK, 0, 0
    for f in files:
        if f == "-":
            raw = sys.stdin.read()
            before = raw.replace("\r\n", "\n")
        else:
            source, diags = read_rule_file(f)
            if source is None:
                echo_diagnostics(diags)
                status, failed = EXIT_INPUT, failed + 1
                continue
            before = source.text
            raw = Path(f).read_bytes().decode("utf-8", errors="replace")
        after, diags = _format("<stdin>" if f == "-" else f, before, width)
        if after is None:
            echo_diagnostics(diags)
            click.echo(f"error: `{f}` has syntax errors; it was not formatted", err=True)
            status, failed = EXIT_INPUT, failed + 1
            continue
        if f == "-" and not check and not show_diff:
            click.echo(after, nl=False)
            continue
        if after == raw:
            continue
        changed += 1
        if show_diff:
            click.echo(_diff(f, raw, after), nl=False)
        if check or show_diff:
            if check:
                click.echo(f"would reformat {f}", err=True)
            status = EXIT_INPUT
        else:
            try:
                write_atomically(Path(f), after)
            except PslcError as e:  # e.g. the path is a FIFO, or its folder is read-only
                echo_diagnostics(e.diagnostics)
                status, failed, changed = EXIT_INPUT, failed + 1, changed - 1
    if files != ("-",):
        verb = "would be reformatted" if check or show_diff else "reformatted"
        click.echo(f"{changed} file{'s' if changed != 1 else ''} {verb}, "
                   f"{len(files) - changed - failed} unchanged"
                   + (f", {failed} failed" if failed else ""), err=True)
    raise click.exceptions.Exit(status)
