"""How each predicate is used by the rules: read, inferred, pushed up or down."""

from __future__ import annotations

from dataclasses import dataclass

from pslc.lint.context import LintContext, ast_atoms
from pslc.model import ir
from pslc.source import Span
from pslc.syntax import ast


@dataclass
class Roles:
    """Uses of one predicate. ``up``: some rule can raise its atoms (a non-negated head
    or negated body literal, or an arithmetic term bounded from below); ``down``: some
    rule can lower them; ``inferred``: it is in a head or an arithmetic rule; ``first``:
    where a rule first names it."""

    up: bool = False
    down: bool = False
    inferred: bool = False
    first: Span | None = None


def _directions(comparator: str, value: float | None) -> tuple[bool, bool]:
    if comparator == "=" or value is None:
        return True, True
    raises = (value > 0) == (comparator == ">=")
    return raises, not raises


def predicate_roles(ctx: LintContext) -> dict[int, Roles]:
    """Roles of every predicate of the model, keyed by predicate id (computed once per
    context: several checks read them; the language server's lint cache may give them,
    see :func:`use_roles`)."""
    found = ctx.__dict__.get("_predicate_roles")
    if found is None:
        found = ctx.__dict__["_predicate_roles"] = _predicate_roles(ctx)
    return found


def use_roles(ctx: LintContext, roles: dict[int, Roles]) -> None:
    """Give ``ctx`` its roles, made elsewhere (``pslc.lint.incremental``: from each rule's
    :func:`rule_roles`, kept between lints)."""
    ctx.__dict__["_predicate_roles"] = roles


def _predicate_roles(ctx: LintContext) -> dict[int, Roles]:
    out: dict[int, Roles] = {p.id: Roles() for p in ctx.model.predicates}
    by_id = out
    if list(out) == list(range(len(out))):
        by_id = list(out.values())  # ids are positions: index a list
    _add_roles(ctx, ctx.rules(), out, by_id)
    return out


class _Each(dict):
    def __missing__(self, pid: int) -> Roles:
        found = self[pid] = Roles()
        return found


def rule_roles(ctx: LintContext, rule: ir.Rule) -> dict[int, Roles]:
    """The roles one rule alone gives its predicates (:func:`predicate_roles` is, per
    predicate, their ``or``, with the ``first`` of the first rule that has one)."""
    out = _Each()
    _add_roles(ctx, (rule,), out, out)
    return out


def _add_roles(ctx: LintContext, rules, out, by_id) -> None:
    lookup = ctx.lookup
    Atom = ast.Atom

    def first_use(node: ast.Rule, pid: int) -> Span | None:
        for atom in ast_atoms(node):
            if isinstance(atom, Atom):
                p = lookup(atom.predicate)
                if p is not None and p.id == pid:
                    return atom.name_span
        return None  # pragma: no cover - every predicate of a rule is named in its source

    for rule in rules:
        node = rule.node
        if isinstance(rule, ir.LogicalRule):
            # the predicates of a logical rule's atoms are those named in its source
            # (repeated literals are merged, special atoms have none)
            for atom in rule.negative:
                p = atom.predicate
                if p >= 0:
                    roles = by_id[p]
                    roles.up = True
                    if roles.first is None:
                        roles.first = first_use(node, p)
            for atom in rule.positive:
                p = atom.predicate
                if p >= 0:
                    roles = by_id[p]
                    roles.down = True
                    if roles.first is None:
                        roles.first = first_use(node, p)
            for lit in node.head:
                a = lit.atom
                p = lookup(a.predicate) if isinstance(a, Atom) else None
                if p is not None:
                    out[p.id].inferred = True
            continue
        for t in rule.terms:
            if t.atom.is_special:
                continue
            roles = out[t.atom.predicate]
            up, down = _directions(rule.comparator, t.value)
            roles.up |= up
            roles.down |= down
            roles.inferred = True
        # a split rule's filters hold one clause only: read the atoms from the source
        for atom in ast_atoms(node):
            p = lookup(atom.predicate) if isinstance(atom, Atom) else None
            if p is not None:
                roles = out[p.id]
                if roles.first is None:
                    roles.first = atom.name_span
