"""PSL206: a weight that is zero or negative; PSL212: one larger than pslc solves with."""

from __future__ import annotations

from pslc.lint.context import LintContext
from pslc.lint.registry import check
from pslc.model.ir import MAX_WEIGHT


@check("PSL206", per_rule=True)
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
        else:  # infer, learn and audit refuse it (PSL501); lint checks are warnings
            yield ctx.diag("PSL206", f"weight `{w.text}` is negative: pslc refuses to solve it (PSL501)",
                           w.span, label="non-convex",
                           help="a negative weight rewards violating the rule and makes the "
                                "objective non-convex: state the opposite rule with a positive weight"
                           )


@check("PSL212", per_rule=True)
def weight_too_large(ctx: LintContext):
    """Weights above :data:`~pslc.model.ir.MAX_WEIGHT` (``1e400`` is infinite): refused (PSL504)."""
    for r in ctx.rules():
        if r.weight is not None and r.weight > MAX_WEIGHT:
            w = r.node.weight
            yield ctx.diag("PSL212", f"weight `{w.text}` is larger than the largest pslc solves with "
                                     "(1e300): pslc refuses it (PSL504)", w.span,
                           label="too large",
                           help="weights up to 1e300 are solved exactly; for a rule that must hold, "
                                "make it hard (end it with `.`)")
