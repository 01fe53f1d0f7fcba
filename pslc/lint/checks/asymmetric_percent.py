"""PSL203: ``A % B`` in a rule that is not symmetric in ``A`` and ``B``."""

from __future__ import annotations

import dataclasses

from pslc.diagnostics import Label
from pslc.lint.context import LintContext
from pslc.lint.registry import check
from pslc.model import ir
from pslc.model.resolve import atom_key, rule_key
from pslc.source import Span


def _without(rule: ir.Rule, atom: ir.RAtom) -> ir.Rule:
    if isinstance(rule, ir.LogicalRule):
        return dataclasses.replace(rule, positive=tuple(a for a in rule.positive if a is not atom),
                                   negative=tuple(a for a in rule.negative if a is not atom))
    return dataclasses.replace(rule, terms=tuple(t for t in rule.terms if t.atom is not atom))


def symmetric(rule: ir.Rule, a: int, b: int, drop: ir.RAtom | None = None) -> bool:
    """Whether swapping variables ``a`` and ``b`` gives the same rule (ignoring ``drop``)."""
    if type(rule) is ir.LogicalRule:
        # rule_key of a logical rule: its kind, weight and exponent (unchanged by the
        # swap) and the sets of its positive and negative atom keys
        names = rule.variables
        swapped = list(names)
        swapped[a], swapped[b] = swapped[b], swapped[a]
        for atoms in (rule.positive, rule.negative):
            atoms = [x for x in atoms if x is not drop]
            if {atom_key(x, names) for x in atoms} != {atom_key(x, swapped) for x in atoms}:
                return False
        return True
    base = _without(rule, drop) if drop is not None else rule
    names = list(base.variables)
    names[a], names[b] = names[b], names[a]
    return rule_key(base) == rule_key(dataclasses.replace(base, variables=tuple(names)))


def _heads(rule: ir.Rule) -> tuple[Label, ...]:
    node = rule.node
    if not isinstance(rule, ir.LogicalRule) or not node.head:
        return ()
    span = Span(node.head[0].span.start, node.head[-1].span.end)
    return (Label(span, "not symmetric in the two variables"),)


@check("PSL203", per_rule=True)
def asymmetric_percent(ctx: LintContext):
    """``%`` grounds one direction of each pair: only right for symmetric rules."""
    for rule in ctx.rules():
        atoms = rule.positive if isinstance(rule, ir.LogicalRule) else [t.atom for t in rule.terms]
        for atom in atoms:
            if atom.special != "%" or any(x.kind == ir.ArgKind.CONST for x in atom.args):
                continue
            a, b = atom.args[0].var, atom.args[1].var
            if a == b or symmetric(rule, a, b, drop=atom):
                continue
            va, vb = rule.variables[a], rule.variables[b]
            yield ctx.diag(
                "PSL203", f"`{va} % {vb}` grounds only pairs where `{va}` sorts before `{vb}`, "
                          f"but the rule is not symmetric in them", atom.span,
                label="one direction only", labels=_heads(rule),
                help=f"write `({va} != {vb})` to ground the rule for every pair of different "
                     f"constants; keep `%` only when swapping `{va}` and `{vb}` gives the same rule",
                notes=("`%` compares the constants as strings, so `'10'` sorts before `'9'`",))
