"""The ``pslc`` command line. Subcommands are imported only when used,
so that ``pslc --version`` stays fast.

Exit codes: 0 success (or warnings only), 1 the input is wrong (errors, or
warnings with ``--strict``), 2 the tool itself failed.
"""

from __future__ import annotations

import importlib
import importlib.util
import sys

import click

# name -> "module:attribute" of a click.Command; each module owns one command.
COMMANDS: dict[str, str] = {
    "lint": "pslc.cli.lint:command",
    "fmt": "pslc.cli.fmt:command",
    "rule": "pslc.cli.rule:command",
    "rules": "pslc.cli.rules:command",
    "docs": "pslc.cli.docs:command",
    "infer": "pslc.cli.infer:command",
    "compile": "pslc.cli.compile:command",
    "learn": "pslc.cli.learn:command",
    "eval": "pslc.cli.evaluate:command",
    "audit": "pslc.cli.audit:command",
    "explain": "pslc.cli.explain:command",
    "extract": "pslc.cli.extract:command",
    "corrupt": "pslc.cli.corrupt:command",
    "generate": "pslc.cli.generate:command",
    "experiment": "pslc.cli.experiment:command",
    "example": "pslc.cli.example:command",
    "lsp": "pslc.cli.lsp:command",
}


def _available() -> list[str]:
    out = []
    for name, target in COMMANDS.items():
        mod = target.split(":")[0]
        if importlib.util.find_spec(mod) is not None:
            out.append(name)
    return out


class LazyGroup(click.Group):
    def list_commands(self, ctx: click.Context) -> list[str]:
        return _available()

    def get_command(self, ctx: click.Context, name: str) -> click.Command | None:
        target = COMMANDS.get(name)
        if target is None:
            return None
        mod_name, attr = target.split(":")
        if importlib.util.find_spec(mod_name) is None:
            return None
        return getattr(importlib.import_module(mod_name), attr)


def _version() -> str:
    from pslc import __version__

    return __version__


@click.group(cls=LazyGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(version=_version(), prog_name="pslc")
def cli() -> None:
    """pslc: compile, check and solve Probabilistic Soft Logic rule files."""


def main(argv: list[str] | None = None) -> int:
    """Entry point: runs the CLI, turning any unexpected failure into exit code 2.

    The command line (not ``import pslc``) chooses to defer the numpy submodules that
    scipy touches but pslc never uses (:func:`pslc._lazy.defer_unused_imports`): a
    library import does not change the interpreter it runs in.
    """
    from pslc._lazy import defer_unused_imports
    from pslc.cli._common import run_cli

    defer_unused_imports()

    return run_cli(cli, argv)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
