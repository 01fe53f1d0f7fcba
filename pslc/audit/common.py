"""Helpers shared by the symbolic checks (rules of a model, lines, terms)."""

from __future__ import annotations

from pslc.model import ir
from pslc.source import Span
from pslc.syntax import ast

Term = tuple  # ("v", name) | ("c", value) | ("s", name)  # ("v", name) | ("c", value) | ("s", name)


# ------------------------------------------------------------------ helpers ----
def _rules(model: ir.Model) -> list[ir.Rule]:
    """One IR rule per source rule (a split arithmetic rule once)."""
    seen, out = set(), []
    for r in model.rules:
        if id(r.node) not in seen:
            seen.add(id(r.node))
            out.append(r)
    return out


def _line(model: ir.Model, span: Span) -> int:
    return model.source.line_col(span.start)[0]


def _term(rule: ir.Rule, arg: ir.Arg, tag: str = "") -> Term:
    if arg.kind == ir.ArgKind.CONST:
        return ("c", arg.value)
    kind = "v" if arg.kind == ir.ArgKind.VAR else "s"
    return (kind, rule.variables[arg.var] + tag)


def _weight_text(rule: ir.Rule) -> str:
    if rule.weight is None:
        return "hard"
    return f"weight {rule.node.weight.text}" if rule.node.weight is not None else f"weight {rule.weight:g}"


def _closed(model: ir.Model) -> dict[int, bool]:
    """Whether each predicate is observed: declared closed, or (undeclared) never inferred."""
    inferred = set()
    for r in model.rules:
        if isinstance(r, ir.LogicalRule):
            for lit in r.node.head:
                if isinstance(lit.atom, ast.Atom):
                    p = model.predicate(lit.atom.predicate)
                    if p is not None:
                        inferred.add(p.id)
        else:
            inferred.update(t.atom.predicate for t in r.terms if not t.atom.is_special)
    return {p.id: (p.closed if p.closed is not None else p.id not in inferred) for p in model.predicates}
