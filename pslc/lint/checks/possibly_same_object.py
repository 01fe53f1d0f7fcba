"""PSL204: two variables of one type that grounding can bind to the same constant."""

from __future__ import annotations

from itertools import combinations

from pslc.diagnostics import Label
from pslc.lint.context import LintContext, rule_atoms
from pslc.lint.registry import check
from pslc.model import ir


def _kept_apart(rule: ir.LogicalRule) -> set[frozenset[int]]:
    """Variable pairs compared by a grounding-only atom (``!=``, ``%``, ``==``)."""
    out = set()
    for atom in rule_atoms(rule):
        if atom.is_special and all(x.kind != ir.ArgKind.CONST for x in atom.args):
            out.add(frozenset((atom.args[0].var, atom.args[1].var)))
    return out


def _together(rule: ir.LogicalRule) -> set[frozenset[int]]:
    """Variable pairs that occur together in one predicate atom."""
    out = set()
    for atom in rule_atoms(rule):
        if atom.is_special:
            continue
        vs = sorted({x.var for x in atom.args if x.kind != ir.ArgKind.CONST})
        out.update(frozenset(p) for p in combinations(vs, 2))
    return out


@check("PSL204", whole_model=True)
def possibly_same_object(ctx: LintContext):
    """Same-typed variables that never meet in an atom and are not kept apart."""
    for rule in ctx.rules():
        if not isinstance(rule, ir.LogicalRule):
            continue
        types = ctx.variable_types(rule)
        apart, together = _kept_apart(rule), _together(rule)
        spans = ctx.variable_spans(rule)
        for a, b in combinations(sorted(types), 2):
            pair = frozenset((a, b))
            if types[a] != types[b] or pair in apart or pair in together:
                continue
            va, vb = rule.variables[a], rule.variables[b]
            if len(spans.get(va, ())) < 2 or len(spans.get(vb, ())) < 2:
                continue  # missing, or a singleton (PSL201 reports it)
            yield ctx.diag(
                "PSL204", f"`{va}` and `{vb}` can be the same constant", spans[vb][0],
                label=f"`{vb}` may equal `{va}`", labels=(Label(spans[va][0], f"`{va}` is bound here"),),
                help=f"if they must be different objects, add `({va} != {vb})` to the body")
