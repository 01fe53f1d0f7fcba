"""Shared CLI plumbing: error reporting, exit codes, output formats."""

from __future__ import annotations

import sys
from collections.abc import Sequence

import click

from pslc.diagnostics import Diagnostic, Severity, render
from pslc.errors import PslcError

EXIT_OK, EXIT_INPUT, EXIT_TOOL = 0, 1, 2
EXIT_WEAK_NETWORK = 3
"""``pslc experiment``: the run completed but its network is below the quality gate."""
EXIT_INTERRUPTED = 130  # 128 + SIGINT, as shells report a Ctrl-C

FORMATS = click.Choice(["full", "concise", "json", "sarif"])


def echo_diagnostics(diags: Sequence[Diagnostic], fmt: str = "full", err: bool = True) -> None:
    if not diags and fmt not in ("json", "sarif"):
        return
    text = render(list(diags), fmt)
    click.echo(text, err=err and fmt in ("full", "concise"))


def exit_code(diags: Sequence[Diagnostic], strict: bool = False) -> int:
    worst = max((d.severity.rank for d in diags), default=-1)
    if worst >= Severity.ERROR.rank or (strict and worst >= Severity.WARNING.rank):
        return EXIT_INPUT
    return EXIT_OK


def run_cli(group: click.Group, argv: list[str] | None) -> int:
    try:
        # with standalone_mode=False click *returns* the code of a raised `Exit`
        rv = group.main(args=argv, prog_name="pslc", standalone_mode=False)
    except click.exceptions.Exit as e:
        return int(e.exit_code or 0)
    except click.ClickException as e:  # usage errors: bad options, missing files
        e.show()
        return EXIT_INPUT if not isinstance(e, click.UsageError) else EXIT_TOOL
    except click.exceptions.Abort as e:
        if isinstance(e.__context__, KeyboardInterrupt):  # click turns Ctrl-C into Abort
            click.echo("interrupted", err=True)
            return EXIT_INTERRUPTED
        click.echo("aborted", err=True)
        return EXIT_TOOL
    except PslcError as e:
        echo_diagnostics(e.diagnostics)
        return EXIT_INPUT
    except KeyboardInterrupt:
        click.echo("interrupted", err=True)
        return EXIT_INTERRUPTED
    except BrokenPipeError:
        return EXIT_OK
    except OSError as e:  # a path the operating system refused (name too long, /sys, a loop...)
        if e.filename is None:
            return _internal(e, argv)
        echo_diagnostics([path_refused(e)])
        return EXIT_INPUT
    except Exception as e:  # noqa: BLE001 - the tool failed: say so briefly, exit 2
        return _internal(e, argv)
    return rv if isinstance(rv, int) and not isinstance(rv, bool) else EXIT_OK


def _internal(e: BaseException, argv) -> int:
    click.echo(f"pslc: internal error: {type(e).__name__}: {e}", err=True)
    click.echo("please report this with the input that caused it", err=True)
    if "--debug" in (argv or sys.argv):
        raise e
    return EXIT_TOOL


def path_refused(e: OSError) -> Diagnostic:
    """PSL463 for an ``OSError`` about a path that no check before it caught."""
    path = str(e.filename)
    shown = path if len(path) <= 120 else path[:60] + "…" + path[-40:]
    other = f" (and `{e.filename2}`)" if getattr(e, "filename2", None) else ""
    return Diagnostic("PSL463", f"cannot use `{shown}`{other}: {e.strerror or e}", path=shown,
                      help="choose another path (shorter, on a writable file system, not a loop of symlinks)")
