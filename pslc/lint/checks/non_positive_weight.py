"""PSL206: a weight that is zero or negative."""

from __future__ import annotations

from pslc.diagnostics import Severity
from pslc.lint.context import LintContext
from pslc.lint.registry import check


@check("PSL206")
def non_positive_weight(ctx: LintContext):
    """Weights ``<= 0``: the reference accepts them silently; pslc cannot solve with a negative one."""
    for r in ctx.rules():
        if r.weight is None or r.weight > 0:
            continue
        w = r.node.weight
        if r.weight == 0:
            yield ctx.diag("PSL206", f"weight `{w.text}` is zero", w.span,
                           help="a zero weight turns the rule off: delete the rule, "
                                "or give it a positive weight")
        else:  # an error: infer, learn and audit refuse it (PSL501)
            yield ctx.diag("PSL206", f"weight `{w.text}` is negative: pslc refuses to solve it (PSL501)",
                           w.span, label="non-convex",
                           help="a negative weight rewards violating the rule and makes the "
                                "objective non-convex: state the opposite rule with a positive weight"
                           ).with_severity(Severity.ERROR)
