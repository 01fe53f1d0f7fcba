"""PSL204: two variables of one type that grounding can bind to the same constant."""

from __future__ import annotations

from itertools import combinations

from pslc.diagnostics import Label
from pslc.lint.context import LintContext
from pslc.lint.registry import check
from pslc.model import ir


@check("PSL204", whole_model=True)
def possibly_same_object(ctx: LintContext):
    """Same-typed variables that never meet in an atom and are not kept apart."""
    for rule in ctx.rules():
        if not isinstance(rule, ir.LogicalRule):
            continue
        facts = ctx.facts(rule)
        types = facts.types
        typed = sorted(v for v in types if facts.counts.get(v, 0) >= 2)  # singletons: PSL201
        if len(typed) < 2 or len({types[v] for v in typed}) == len(typed):
            continue
        for a, b in combinations(typed, 2):
            if types[a] != types[b] or (a, b) in facts.apart or (a, b) in facts.together:
                continue
            va, vb = rule.variables[a], rule.variables[b]
            spans = ctx.variable_spans(rule)
            if va not in spans or vb not in spans:
                continue
            yield ctx.diag(
                "PSL204", f"`{va}` and `{vb}` can be the same constant", spans[vb][0],
                label=f"`{vb}` may equal `{va}`", labels=(Label(spans[va][0], f"`{va}` is bound here"),),
                help=f"if they must be different objects, add `({va} != {vb})` to the body")
