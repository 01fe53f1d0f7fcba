"""Whether a rule keeps to a partitioning by a named argument (the schema's ``partition_by``).

One test, used by ``pslc infer --stream`` (:func:`pslc.stream.partition.by_argument`, PSL462)
and by the linter (PSL214), so the two always agree: every predicate atom of the rule
(filters included) has the argument, a plain variable there, and the same variable in
every atom. Then no ground rule of it links two values of that argument.
"""

from __future__ import annotations

from pslc.model import ir

_Logical = ir.LogicalRule


def every_atom(rule: ir.Rule) -> list[ir.RAtom]:
    """Every atom of a rule: literals, or terms and filter atoms (the linter's per-rule walk)."""
    if type(rule) is _Logical or isinstance(rule, ir.LogicalRule):
        return list(rule.positive) + list(rule.negative)
    atoms = [t.atom for t in rule.terms]
    for _, lits in rule.filters:
        atoms += [lit.atom for lit in lits]
    return atoms


def rule_atoms(rule: ir.Rule) -> list[ir.RAtom]:
    """Every predicate atom of a rule (comparisons left out), filters included."""
    return [a for a in every_atom(rule) if not a.is_special]


def first_break(model: ir.Model, rule: ir.Rule, arg: str, positions: dict[int, int] | None = None):
    """``(node, message, label)`` of the first atom of ``rule`` that breaks the partitioning
    by the argument named ``arg`` (the rule itself when it has no atoms), or ``None``.
    ``positions`` (predicate id → argument index) is filled in for the atoms that keep to it."""
    atoms = rule_atoms(rule)
    if not atoms:
        return rule, "this rule has no predicate atoms", "no atoms"
    var: int | None = None
    for a in atoms:
        p = model.predicates[a.predicate]
        if arg not in p.arg_names:
            return a, f"{p.name} has no argument `{arg}` (its arguments: {', '.join(p.arg_names)})", \
                f"no `{arg}` here"
        i = p.arg_names.index(arg)
        x = a.args[i]
        if x.kind != ir.ArgKind.VAR:
            what = "a constant" if x.kind == ir.ArgKind.CONST else "a summed variable"
            return a, f"`{arg}` of {p.name} is {what} here, not a variable", f"{what} at `{arg}`"
        if var is not None and x.var != var:
            return a, (f"this rule has two different variables at `{arg}` ({rule.variables[var]} and "
                       f"{rule.variables[x.var]}): a ground rule would link two partitions"), \
                f"{rule.variables[x.var]}, not {rule.variables[var]}"
        var = x.var
        if positions is not None:
            positions[a.predicate] = i
    return None
