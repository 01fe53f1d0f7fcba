"""PSL205: a weight below ``weight-ratio`` (1 %) of the largest weight."""

from __future__ import annotations

from pslc.lint.context import LintContext
from pslc.lint.registry import check


def _top(ctx: LintContext):
    """The rule of the largest positive weight of the whole model (the first such), or ``None``."""
    rules = (ctx.whole or ctx).rules()
    return max((r for r in rules if r.weight is not None and r.weight > 0),
               key=lambda r: r.weight, default=None)


def _scale(ctx: LintContext):
    """What a rule's PSL205 depends on beyond the rule: the ratio and the largest weight."""
    top = _top(ctx)
    return None if top is None else (
        ctx.config.weight_ratio, top.weight, top.node.weight.text, ctx.line(top.span))


@check("PSL205", whole_model=True, per_rule=True, rule_key=_scale)
def negligible_weight(ctx: LintContext):
    """Positive weights smaller than ``weight_ratio`` times the largest one."""
    rules = [r for r in ctx.rules() if r.weight is not None]
    top = _top(ctx)
    if top is None:
        return
    ratio = ctx.config.weight_ratio
    limit = ratio * top.weight
    below = f"is below {ratio * 100:g} % of the largest weight `{top.node.weight.text}`"
    notes = None  # the same for every hit
    messages: dict[str, str] = {}  # by weight as written
    labels: dict[float, str] = {}  # by weight
    top_weight = top.weight
    for r in rules:
        weight = r.weight
        if 0 < weight < limit:
            w = r.node.weight
            if notes is None:
                notes = (f"the largest weight is on line {ctx.line(top.span)}",)
            message = messages.get(w.text)
            if message is None:
                message = messages[w.text] = f"weight `{w.text}` {below}"
            label = labels.get(weight)
            if label is None:
                label = labels[weight] = f"{100 * weight / top_weight:.2g} % of the largest"
            yield ctx.diag(
                "PSL205", message, w.span, label=label,
                help="the rule has no effect in practice: remove it, or raise its weight if it matters",
                notes=notes)
