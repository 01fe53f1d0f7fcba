"""PSL202: a rule equal to an earlier one, or to its contrapositive (weight ignored)."""

from __future__ import annotations

from pslc.diagnostics import Label
from pslc.lint.context import LintContext
from pslc.model.policy import merged_weight
from pslc.lint.registry import check
from pslc.source import Span
from pslc.syntax import ast
from pslc.syntax.unparse import literal_text


def _sides(node: ast.LogicalRule) -> tuple[frozenset, frozenset]:
    key = lambda lit: (literal_text(lit).upper(), lit.negated)
    return frozenset(map(key, node.body)), frozenset(map(key, node.head))


def _first_line(ctx: LintContext, node: ast.Rule) -> Span:
    """The weight, or for a hard rule the rule's text on its first line."""
    if node.weight is not None:
        return node.weight.span
    nl = ctx.source.text.find("\n", node.span.start, node.span.end)
    return Span(node.span.start, node.span.end if nl == -1 else nl)


def _weight(node: ast.Rule) -> str:
    return f"weight `{node.weight.text}`" if node.weight is not None else "hard rule"


@check("PSL202")
def duplicate_rule(ctx: LintContext):
    """The duplicates the resolver dropped, with both locations and weights."""
    policy = ctx.config.duplicates
    for dup in ctx.model.duplicates:
        kept = ctx.model.rules[dup.kept].node
        node = dup.node
        what = "duplicate"
        if isinstance(node, ast.LogicalRule) and isinstance(kept, ast.LogicalRule) \
                and _sides(node) != _sides(kept):
            what = "contrapositive"
        line = ctx.line(kept.span)
        if policy == "sum" and node.weight is not None:
            total = merged_weight(ctx.model, dup.kept)
            message = f"{what} of the rule on line {line}: weights `{kept.weight.text}` and " \
                      f"`{node.weight.text}` are summed"
            help = f"merge the two rules into one with weight `{total:g}`"
        elif node.weight is not None:
            message = f"{what} of the rule on line {line}: weight `{node.weight.text}` is ignored, " \
                      f"`{kept.weight.text}` is kept"
            help = ("delete one of the two rules; the reference keeps the first. To add the weights "
                    "instead, set `duplicates = \"sum\"` in `[tool.pslc.lint]`")
        else:
            message = f"{what} of the hard rule on line {line}"
            help = "delete one of the two rules"
        notes = ()
        if what == "contrapositive":
            notes = ("`A >> B` and `~B >> ~A` are the same rule: both give one clause `~A | B`",)
        yield ctx.diag("PSL202", message, _first_line(ctx, node), label=f"{_weight(node)}, dropped"
                       if policy != "sum" else _weight(node),
                       labels=(Label(_first_line(ctx, kept), f"first defined here, {_weight(kept)}"),),
                       help=help, notes=notes)
