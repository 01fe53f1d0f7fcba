"""PSL204: two variables of one type that grounding can bind to the same constant."""

from __future__ import annotations

from itertools import combinations

from pslc.diagnostics import Label
from pslc.lint.context import LintContext
from pslc.lint.registry import check
from pslc.model import ir
from pslc.syntax.makers import maker

_CONST = ir.ArgKind.CONST
_mk_label = maker(Label)


def _types(ctx: LintContext):
    return ctx._slot_table


@check("PSL204", whole_model=True, per_rule=True, rule_key=_types)
def possibly_same_object(ctx: LintContext):
    """Same-typed variables that never meet in an atom and are not kept apart.

    The same analysis as :meth:`LintContext.facts` (``types``, ``together``,
    ``apart``), with ``together`` kept as one bit mask of predicate atoms per
    variable: two variables meet when their masks share a bit.
    """
    counts_of = ctx.variable_counts
    table = ctx._slot_table
    texts: dict[tuple[str, str], tuple[str, str, str, str]] = {}  # by pair of names
    for rule in ctx.rules():
        if not isinstance(rule, ir.LogicalRule):
            continue
        # at least two variables used twice or more, or no pair below can be reported
        counts = counts_of(rule)
        if len(counts) < 2 or sum(n >= 2 for n in counts.values()) < 2:
            continue
        types: dict[int, int] = {}
        masks: dict[int, int] = {}
        apart: set[tuple[int, int]] = set()
        bit = 1
        for atom in rule.positive + rule.negative:
            p = atom.predicate
            if p >= 0:
                row = table[p]
                for i, arg in enumerate(atom.args):
                    if arg.kind is not _CONST:
                        v = arg.var
                        if v in types:
                            masks[v] |= bit
                        else:
                            types[v] = row[i]
                            masks[v] = bit
                bit <<= 1
            else:
                vs = [arg.var for arg in atom.args if arg.kind is not _CONST]
                for j, a in enumerate(vs):
                    for b in vs[j + 1:]:
                        if a != b:
                            apart.add((a, b) if a < b else (b, a))
        typed = [v for v in types if counts.get(v, 0) >= 2]  # singletons: PSL201
        typed.sort()
        if len(typed) < 2 or len({types[v] for v in typed}) == len(typed):
            continue
        spans = None
        for a, b in combinations(typed, 2):
            if types[a] != types[b] or masks[a] & masks[b] or (a, b) in apart:
                continue
            va, vb = rule.variables[a], rule.variables[b]
            if spans is None:
                spans = ctx.variable_spans(rule)
            if va not in spans or vb not in spans:
                continue
            text = texts.get((va, vb))
            if text is None:
                text = texts[(va, vb)] = (
                    f"`{va}` and `{vb}` can be the same constant", f"`{vb}` may equal `{va}`",
                    f"`{va}` is bound here",
                    f"if they must be different objects, add `({va} != {vb})` to the body")
            yield ctx.diag("PSL204", text[0], spans[vb][0], label=text[1],
                           labels=(_mk_label(spans[va][0], text[2]),), help=text[3])
