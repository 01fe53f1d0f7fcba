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
    """Roles of every predicate of the model, keyed by predicate id (computed once per
    context: several checks read them)."""
    found = ctx.__dict__.get("_predicate_roles")
    if found is None:
        found = ctx.__dict__["_predicate_roles"] = _predicate_roles(ctx)
    return found


def _predicate_roles(ctx: LintContext) -> dict[int, Roles]:
    out: dict[int, Roles] = {p.id: Roles() for p in ctx.model.predicates}
    lookup = ctx.lookup
    of_name: dict[str, Roles | None] = {}  # roles by predicate name as written

    def roles_of(name: str) -> Roles | None:
        p = lookup(name)
        r = of_name[name] = out[p.id] if p is not None else None
        return r

    Atom = ast.Atom
    for rule in ctx.rules():
        node = rule.node
        if isinstance(rule, ir.LogicalRule):
            for atom in rule.negative:
                if atom.predicate >= 0:
                    out[atom.predicate].up = True
            for atom in rule.positive:
                if atom.predicate >= 0:
                    out[atom.predicate].down = True
            for lit in node.head:
                a = lit.atom
                if isinstance(a, Atom):
                    roles = of_name[a.predicate] if a.predicate in of_name else roles_of(a.predicate)
                    if roles is not None:
                        roles.inferred = True
        else:
            for t in rule.terms:
                if t.atom.is_special:
                    continue
                roles = out[t.atom.predicate]
                up, down = _directions(rule.comparator, t.value)
                roles.up |= up
                roles.down |= down
                roles.inferred = True
        index = rule.index
        for atom in ast_atoms(node):
            if isinstance(atom, Atom):
                name = atom.predicate
                roles = of_name[name] if name in of_name else roles_of(name)
                if roles is not None:
                    if roles.first is None:
                        roles.first = atom.name_span
                    rl = roles.rules
                    if not rl or rl[-1] != index:
                        rl.append(index)
    return out
