"""``pslc fmt FILE...``: rewrite rule files in the canonical form.

``--check`` exits 1 when a file would change, ``--diff`` prints the changes
instead of writing them, and ``-`` formats standard input to standard output.
A folder stands for the ``*.psl`` files below it. Files matching ``exclude`` in
``[tool.pslc.fmt]`` (kept verbatim on purpose) are skipped with a note.
A file with syntax errors is never rewritten.
"""

from __future__ import annotations

import difflib
import fnmatch
import os
import sys
from pathlib import Path

import click

from pslc.cli._common import EXIT_INPUT, EXIT_OK, echo_diagnostics
from pslc.cli._params import Int
from pslc.errors import PslcError


def write_atomically(path: Path, text: str) -> None:
    """Replace ``path`` by ``text`` in one step (:func:`pslc.outputs.write_atomic`: the
    mode is kept and a symlink is written through to its target)."""
    from pslc.outputs import write_atomic

    write_atomic(path, text, what="formatted file")


def _diff(name: str, before: str, after: str) -> str:
    shown = name.lstrip("/")  # git's a/ b/ prefixes: `a/tmp/x.psl`, not `a//tmp/x.psl`
    return "".join(difflib.unified_diff(before.splitlines(keepends=True), after.splitlines(keepends=True),
                                        fromfile=f"a/{shown}", tofile=f"b/{shown}"))


def _expand(files: tuple[str, ...]) -> tuple[list[str], list[str]]:
    """Folders become the ``*.psl`` files below them (sorted); files stay as given.
    Returns (files, folders that hold no rule file)."""
    out: list[str] = []
    empty: list[str] = []
    for f in files:
        p = Path(f)
        if f != "-" and p.is_dir():
            found = [str(q) for q in sorted(p.rglob("*.psl")) if q.is_file()]
            out.extend(found)
            if not found:
                empty.append(f)
        else:
            out.append(f)
    return out, empty


def _excluded_by(f: str) -> str | None:
    """The config file whose ``[fmt] exclude`` matches ``f``, or None."""
    from pslc.config import load_config

    cfg = load_config(start=Path(os.path.realpath(f)).parent)  # realpath: no error on a symlink loop
    if not cfg.fmt.exclude or cfg.root is None:
        return None
    try:
        rel = Path(os.path.realpath(f)).relative_to(os.path.realpath(cfg.root)).as_posix()
    except ValueError:
        return None
    if any(fnmatch.fnmatchcase(rel, pat) for pat in cfg.fmt.exclude):
        return cfg.path
    return None


def _format(name: str, text: str, width: int):
    from pslc.errors import ParseError
    from pslc.lint.config_rules import format_config, is_config
    from pslc.syntax.unparse import format_text

    if name != "<stdin>" and is_config(name):  # the inline rule strings, in place, line ends kept
        with open(name, encoding="utf-8", errors="replace", newline="") as fh:
            return format_config(name, fh.read())
    try:
        return format_text(text, name, width), None
    except ParseError as e:
        return None, list(e.diagnostics)


@click.command("fmt")
@click.argument("files", nargs=-1, required=True)
@click.option("--check", is_flag=True, help="write nothing; exit 1 if a file would change")
@click.option("--diff", "show_diff", is_flag=True, help="print a unified diff instead of writing")
@click.option("--line-width", "width", type=Int(40, 1000), default=100, show_default=True,
              help="wrap rules longer than this")
@click.option("--no-exclude", is_flag=True, help="format files that `[tool.pslc.fmt] exclude` keeps verbatim too")
def command(files, check, show_diff, width, no_exclude):
    """Format rule files in place (deterministic, idempotent, comments kept).

    FILES are rule files, folders (their `*.psl` files) or `-` for standard input. A PSL 2.4
    runtime config (.json/.yaml) gets its inline rule strings formatted, one line each; the
    rest of the file is kept byte for byte."""
    from pslc.api import read_rule_file

    status, changed, failed, skipped = EXIT_OK, 0, 0, 0
    expanded, empty = _expand(files)
    for folder in empty:
        from pslc.diagnostics import Diagnostic

        echo_diagnostics([Diagnostic("PSL280", f"`{folder}` is a directory with no `*.psl` rule "
                                     "file below it", path=folder,
                                     help="give rule files, or a folder that holds some")])
        status, failed = EXIT_INPUT, failed + 1
    files = tuple(expanded)
    for f in files:
        if f != "-" and not no_exclude:
            where = _excluded_by(f)
            if where is not None:
                click.echo(f"skipped {f}: kept verbatim (`exclude` in {where})", err=True)
                skipped += 1
                continue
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
            why = "could not be formatted" if diags and diags[0].code == "PSL401" else \
                "has syntax errors; it was not formatted"
            click.echo(f"error: `{f}` {why}", err=True)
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
                   f"{len(files) + len(empty) - changed - failed - skipped} unchanged"
                   + (f", {skipped} skipped" if skipped else "")
                   + (f", {failed} failed" if failed else ""), err=True)
    raise click.exceptions.Exit(status)
