"""PSL214: a rule that breaks the schema's ``partition_by`` (``pslc infer --stream`` refuses it, PSL462).

The test is :func:`pslc.stream.partition.by_argument`'s, rule by rule: every atom of the rule
(filters included) has the argument the schema names, a plain variable there, the same
variable in every atom. The first atom that breaks it is reported, with the message and at
the position ``infer --stream`` gives (tests/test_lint_partition.py holds the two together;
``pslc.stream`` sits above the linter, so the linter cannot call it).
"""

from __future__ import annotations

from pslc.lint.context import LintContext
from pslc.lint.registry import check
from pslc.model import ir


def _atoms(rule: ir.Rule) -> list[ir.RAtom]:
    """Every predicate atom of a rule (comparisons left out), filters included, in
    the order :func:`pslc.stream.partition.rule_atoms` gives them."""
    if isinstance(rule, ir.LogicalRule):
        atoms = list(rule.positive) + list(rule.negative)
    else:
        atoms = [t.atom for t in rule.terms]
        atoms += [lit.atom for _, clause in rule.filters for lit in clause]
    return [a for a in atoms if not a.is_special]


def breaks(model: ir.Model, rule: ir.Rule, arg: str):
    """``(node, message, label)`` of the first atom of ``rule`` that breaks the
    partitioning by the argument named ``arg``, or ``None``."""
    atoms = _atoms(rule)
    if not atoms:
        return rule, "this rule has no predicate atoms", "no atoms"
    var: int | None = None
    for a in atoms:
        p = model.predicates[a.predicate]
        if arg not in p.arg_names:
            return a, f"{p.name} has no argument `{arg}` (its arguments: {', '.join(p.arg_names)})", \
                f"no `{arg}` here"
        x = a.args[p.arg_names.index(arg)]
        if x.kind != ir.ArgKind.VAR:
            what = "a constant" if x.kind == ir.ArgKind.CONST else "a summed variable"
            return a, f"`{arg}` of {p.name} is {what} here, not a variable", f"{what} at `{arg}`"
        if var is not None and x.var != var:
            return a, (f"this rule has two different variables at `{arg}` ({rule.variables[var]} and "
                       f"{rule.variables[x.var]}): a ground rule would link two partitions"), \
                f"{rule.variables[x.var]}, not {rule.variables[var]}"
        var = x.var
    return None


@check("PSL214", needs_schema=True, per_rule=True)
def breaks_partition(ctx: LintContext):
    """Rules that ``partition_by`` in the schema says are partitioned, and are not."""
    arg = ctx.model.partition_by
    if not arg:
        return
    for rule in ctx.rules():
        found = breaks(ctx.model, rule, arg)
        if found is None:
            continue
        node, message, label = found
        yield ctx.diag(
            "PSL214", f"the rule is not partitioned by `{arg}` (the schema's partition_by): {message}",
            node.span, label=label,
            help="`pslc infer --stream` refuses these rules (PSL462); fix the rule or the declaration, "
                 "or drop `partition_by` from the schema")
