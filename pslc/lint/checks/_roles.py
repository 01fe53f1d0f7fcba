"""How each predicate is used by the rules: read, inferred, pushed up or down."""

from __future__ import annotations

from dataclasses import dataclass, field

from pslc.lint.context import LintContext, ast_atoms
from pslc.model import ir
from pslc.source import Span
from pslc.syntax import ast


@dataclass
class Roles:
    """Uses of one predicate. ``up``: some rule can raise its atoms (a non-negated head
    or negated body literal, or an arithmetic term bounded from below); ``down``: some
    rule can lower them; ``inferred``: it is in a head or an arithmetic rule."""

    up: bool = False
    down: bool = False
    inferred: bool = False
    first: Span | None = None
    rules: list[int] = field(default_factory=list)


def _directions(comparator: str, value: float | None) -> tuple[bool, bool]:
    if comparator == "=" or value is None:
        return True, True
    raises = (value > 0) == (comparator == ">=")
    return raises, not raises


def predicate_roles(ctx: LintContext) -> dict[int, Roles]:
    """Roles of every predicate of the model, keyed by predicate id."""
    out: dict[int, Roles] = {p.id: Roles() for p in ctx.model.predicates}
    for rule in ctx.rules():
        if isinstance(rule, ir.LogicalRule):
            for atom in rule.negative:
                if not atom.is_special:
                    out[atom.predicate].up = True
            for atom in rule.positive:
                if not atom.is_special:
                    out[atom.predicate].down = True
            for lit in rule.node.head:
                p = ctx.lookup(lit.atom.predicate) if isinstance(lit.atom, ast.Atom) else None
                if p is not None:
                    out[p.id].inferred = True
        else:
            for t in rule.terms:
                if t.atom.is_special:
                    continue
                roles = out[t.atom.predicate]
                up, down = _directions(rule.comparator, t.value)
                roles.up |= up
                roles.down |= down
                roles.inferred = True
        for atom in ast_atoms(rule.node):
            p = ctx.lookup(atom.predicate) if isinstance(atom, ast.Atom) else None
            if p is not None:
                roles = out[p.id]
                if roles.first is None:
                    roles.first = atom.name_span
                if not roles.rules or roles.rules[-1] != rule.index:
                    roles.rules.append(rule.index)
    return out
