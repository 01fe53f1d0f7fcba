"""``pslc audit MODEL.psl [--data DATA]``: is the rule set consistent, what does each rule do?

Exit status: 0 no errors (warnings allowed unless ``--strict``), 1 errors (an infeasible
model, rules that can never hold together, parse errors), 2 the tool itself failed.
"""

from __future__ import annotations

from pathlib import Path

import click

from pslc.cli._options import (
    DATA_HELP,
    data_option,
    duplicates_option,
    max_ground_rules_option,
    missing_targets_option,
    schema_option,
)
from pslc.cli._params import Int, not_empty
from pslc.outputs import check_creatable, make_parents


@click.command("audit")
@click.argument("model", metavar="MODEL.psl|CONFIG")
@data_option(help=DATA_HELP + " (enables the data checks)")
@schema_option()
@click.option("--format", "fmt", type=click.Choice(["text", "concise", "json", "html"]), default="text",
              show_default=True, help="lint-style text with a per-rule table (concise: one line per "
                                      "diagnostic), JSON, or a self-contained HTML page")
@click.option("-o", "--output", "output", default=None, callback=not_empty,
              help="write the report to this file (default: stdout)")
@click.option("--strict", is_flag=True, help="exit 1 on warnings too")
@click.option("--no-lint", "no_lint", is_flag=True, help="leave out the lint checks (PSL2xx)")
@click.option("--no-solve", "no_solve", is_flag=True, help="skip the MAP state (no objective shares)")
@click.option("--max-conflicts", type=Int(min=0), default=5, show_default=True,
              help="minimal conflicting subsets to extract when the hard constraints are infeasible")
@max_ground_rules_option()
@missing_targets_option()
@duplicates_option()
def command(model, data, schema, fmt, output, strict, no_lint, no_solve, max_conflicts, max_ground_rules,
            missing_targets, duplicates):
    """Audit MODEL: contradicting rules, hard rules that cannot hold together, targets no rule
    can move, rules that never ground; with --data also exact feasibility of the hard
    constraints (a minimal conflicting subset when infeasible) and a per-rule table at the
    MAP state.
    """
    from pslc.audit import audit, render_report
    from pslc.audit.report import summary_line
    from pslc.ground.grounder import GroundConfig

    if output:
        from pslc.cli._inputs import refuse_overwriting_inputs

        check_creatable(output)  # before the audit: a folder that is a file, or read-only, is PSL460
        from pslc.model.schema import find_schema

        beside = find_schema(Path(model)) if schema is None else None
        refuse_overwriting_inputs(output, [model, data, schema, beside], "the report")
    report = audit(model, data, schema, lint=not no_lint, solve=not no_solve, max_conflicts=max_conflicts,
                   ground_config=GroundConfig(max_ground_rules=max_ground_rules, missing_targets=missing_targets),
                   duplicates=duplicates)
    text = render_report(report, fmt)
    if output:
        from pslc.cli._inputs import write_atomic

        path = Path(output)
        make_parents(path, lambda t: click.echo(t, err=True))  # says which folders it made
        write_atomic(path, text)
        click.echo(f"{summary_line(report)} -> {output}", err=True)
    else:
        click.echo(text, nl=False)
    raise click.exceptions.Exit(report.exit_code(strict))
