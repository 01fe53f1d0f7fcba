"""``pslc audit MODEL.psl [--data DATA]``: is the rule set consistent, what does each rule do?

Exit status: 0 no errors (warnings allowed unless ``--strict``), 1 errors (an infeasible
model, rules that can never hold together, parse errors), 2 the tool itself failed.
"""

from __future__ import annotations

from pathlib import Path

import click

from pslc.outputs import check_creatable, make_parents


@click.command("audit")
@click.argument("model", metavar="MODEL.psl|CONFIG")
@click.option("--data", "data", default=None,
              help="a PSL 2.4 config, a PSL 2.3 .data file or a folder of TSV files (enables the data checks)")
@click.option("--schema", default=None, help="predicate declarations (.toml/.json/.yaml)")
@click.option("--format", "fmt", type=click.Choice(["text", "concise", "json", "html"]), default="text",
              show_default=True, help="lint-style text with a per-rule table (concise: one line per "
                                      "diagnostic), JSON, or a self-contained HTML page")
@click.option("-o", "--output", "output", default=None, help="write the report to this file (default: stdout)")
@click.option("--strict", is_flag=True, help="exit 1 on warnings too")
@click.option("--no-lint", "no_lint", is_flag=True, help="leave out the lint checks (PSL2xx)")
@click.option("--no-solve", "no_solve", is_flag=True, help="skip the MAP state (no objective shares)")
@click.option("--max-conflicts", type=click.IntRange(min=0), default=5, show_default=True,
              help="minimal conflicting subsets to extract when the hard constraints are infeasible")
@click.option("--max-ground-rules", type=click.IntRange(min=1), default=50_000_000, show_default=True,
              help="refuse a rule estimated to ground to more than this")
@click.option("--missing-targets", type=click.Choice(["error", "drop"]), default="error", show_default=True,
              help="a ground rule needs an open atom that is not a target")
@click.option("--duplicates", type=click.Choice(["first", "sum"]), default="first", show_default=True,
              help="duplicate rules: keep the first (the reference) or sum their weights")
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
        check_creatable(output)  # before the audit: a folder that is a file, or read-only, is PSL460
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
