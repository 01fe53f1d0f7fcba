"""``pslc lint FILE...``: report every diagnostic of rule files.

Exit status: 0 clean or warnings only, 1 errors (or warnings with
``--strict``), 2 the tool failed (including an invalid configuration).
"""

from __future__ import annotations

import sys

import click

from pslc.cli._common import EXIT_TOOL, FORMATS, echo_diagnostics, exit_code
from pslc.diagnostics import Severity


def _codes(values: tuple[str, ...], option: str) -> list[str]:
    from pslc.config import check_code_patterns

    items = [v.strip() for raw in values for v in raw.split(",") if v.strip()]
    try:
        return check_code_patterns(items, option)
    except ValueError as e:
        raise click.UsageError(str(e))


def _summary(diags, n_files: int) -> str:
    count = {s: sum(d.severity is s for d in diags) for s in Severity}
    plural = lambda n, w: f"{n} {w}{'' if n == 1 else 's'}"
    return (f"{plural(n_files, 'file')} checked: {plural(count[Severity.ERROR], 'error')}, "
            f"{plural(count[Severity.WARNING], 'warning')}, {plural(count[Severity.INFO], 'note')}")


@click.command("lint")
@click.argument("files", nargs=-1, required=True)
@click.option("--format", "fmt", type=FORMATS, default="full", show_default=True,
              help="full text with source excerpts, one line each, JSON, or SARIF 2.1.0")
@click.option("--strict", is_flag=True, help="exit 1 on warnings too")
@click.option("--select", multiple=True, metavar="CODES",
              help="report only these codes, names or prefixes (comma-separated; replaces the config)")
@click.option("--ignore", multiple=True, metavar="CODES",
              help="do not report these codes, names or prefixes (added to the config)")
@click.option("--schema", "schema", metavar="FILE",
              help="predicate declarations for every file (default: the schema beside each file)")
@click.option("--config", "config_path", metavar="FILE",
              help="a pslc.toml or pyproject.toml to use instead of the nearest one")
def command(files, fmt, strict, select, ignore, schema, config_path):
    """Lint rule files: syntax, resolution and PSL2xx checks, all errors at once.

    `-` reads rule text from standard input.
    """
    from pslc.api import lint_file, lint_text
    from pslc.config import load_config
    from pslc.errors import ConfigError
    from pslc.lint.config_rules import is_config, lint_config, rules_file

    select_l, ignore_l = _codes(select, "--select"), _codes(ignore, "--ignore")
    diags = []
    strict_any = strict
    try:
        for f in files:
            cfg = load_config(config_path) if config_path else load_config(start=f if f != "-" else ".")
            update = {"ignore": list(cfg.lint.ignore) + ignore_l, "strict": cfg.lint.strict or strict}
            if select_l:
                update["select"] = select_l
            cfg = cfg.model_copy(update={"lint": cfg.lint.model_copy(update=update)})
            strict_any = strict_any or cfg.lint.strict
            if f == "-":
                diags += lint_text(sys.stdin.read(), "<stdin>", schema, cfg)
            elif is_config(f):  # a PSL 2.4 runtime config: its rules, with its declarations
                target = rules_file(f)
                diags += lint_file(target, schema or f, cfg) if target else lint_config(f, schema, cfg)
            else:
                diags += lint_file(f, schema, cfg)
    except ConfigError as e:
        echo_diagnostics(e.diagnostics, "concise" if fmt in ("json", "sarif") else fmt)
        raise click.exceptions.Exit(EXIT_TOOL)
    echo_diagnostics(diags, fmt, err=False)
    if fmt in ("full", "concise"):
        click.echo(_summary(diags, len(files)), err=True)
    raise click.exceptions.Exit(exit_code(diags, strict_any))
