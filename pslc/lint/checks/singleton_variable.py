"""PSL201: a variable that appears only once in a rule of two or more atoms."""

from __future__ import annotations

from pslc.lint.context import LintContext, ast_atoms
from pslc.lint.registry import check
from pslc.syntax import ast


def _atom_count(node: ast.Rule) -> int:
    if isinstance(node, ast.ArithmeticRule):  # filters restrict a sum; they are not terms
        return sum(s.atom is not None for s in node.lhs + node.rhs)
    if isinstance(node, ast.LogicalRule):  # one atom per literal
        return len(node.body) + len(node.head)
    return len(ast_atoms(node))


@check("PSL201", per_rule=True)
def singleton_variable(ctx: LintContext):
    """Variables used once in a rule with at least two atoms (priors are exempt)."""
    counts_of = ctx.variable_counts
    texts: dict[str, tuple[str, str]] = {}  # message and help by variable name
    for rule in ctx.rules():
        if _atom_count(rule.node) < 2:
            continue
        counts = counts_of(rule)
        if 1 not in counts.values():
            continue
        singles = [rule.variables[v] for v, n in counts.items() if n == 1]
        spans = ctx.variable_spans(rule)
        for name in singles:
            if len(spans.get(name, ())) == 1:
                text = texts.get(name)
                if text is None:
                    text = texts[name] = (
                        f"variable `{name}` appears only once in its rule",
                        (f"use `{name}` again to join two atoms, or replace it by a constant; "
                         f"as written the rule is grounded once per value of `{name}`"))
                yield ctx.diag("PSL201", text[0], spans[name][0], label="used only here",
                               help=text[1])
