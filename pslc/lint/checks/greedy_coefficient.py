"""PSL211: a constant that the grammar reads as part of the next atom's coefficient."""

from __future__ import annotations

from pslc.lint.context import LintContext
from pslc.lint.registry import check
from pslc.model.resolve import evaluate_coefficient
from pslc.syntax import ast
from pslc.syntax.unparse import atom_text, coefficient_text, split_sign


def _needs_cardinality(c: ast.Coefficient) -> bool:
    if isinstance(c, ast.Cardinality):
        return True
    if isinstance(c, (ast.BinaryCoefficient, ast.MinMax)):
        return _needs_cardinality(c.left) or _needs_cardinality(c.right)
    return False


def _value(c: ast.Coefficient) -> float | None:
    """The folded value, or ``None`` when it needs ``|X|`` or divides by zero."""
    if _needs_cardinality(c):
        return None
    try:
        return evaluate_coefficient(c, None)
    except ZeroDivisionError:  # reported by the resolver
        return None


def _greedy(s: ast.Summand) -> bool:
    c = s.coefficient
    return (s.atom is not None and isinstance(c, ast.BinaryCoefficient) and c.op == "+"
            and c.span.start == s.span.start and _value(c.left) != 0.0)


@check("PSL211", per_rule=True)
def greedy_coefficient(ctx: LintContext):
    """``1 + 2 * A(X)`` is ``(1 + 2) * A(X)``: show the reading and two unambiguous spellings."""
    for rule in ctx.rules():
        node = rule.node
        if not isinstance(node, ast.ArithmeticRule):
            continue
        for s in node.lhs + node.rhs:
            if not _greedy(s):
                continue
            c = s.coefficient
            atom = atom_text(s.atom)
            written = " ".join(ctx.source.text[s.span.start:s.span.end].split())
            total = _value(c)
            reading = f"({coefficient_text(c)}) * {atom}"
            value = f", that is `{total:g} * {atom}`" if total is not None else ""
            sign_r, mag_r = split_sign(c.right)
            sign_l, mag_l = split_sign(c.left)
            term = ("-" if sign_r == "-" else "") + f"{coefficient_text(mag_r, 2)} * {atom}"
            separate = f"{term} {sign_l} {coefficient_text(mag_l, 2)}"
            yield ctx.diag(
                "PSL211", f"`{written}` is read as `{reading}`{value}", s.span,
                label="the constant joins the coefficient",
                help=f"to add a constant, write it after the atom: `{separate}`; to keep this "
                     f"reading, write `{reading}`")
