"""Which argument partitions a model: a variable that every atom of every rule shares.

A model is *partitioned* by argument position ``p[P]`` of each predicate ``P``
when, in every rule, one variable stands at ``p[P]`` of every atom (of every
predicate ``P`` the rule uses, filters included). Then every ground rule's atoms
share one constant there, no ground rule links two constants, and the program is
the disjoint union of one program per constant: each can be grounded from its own
rows, solved and written alone, with the same optimum (the paper's model is
partitioned by the image ``I``).

Detection is a small search over positions (predicates in id order, positions in
order; the first assignment that fits wins), or, with ``variable``, the positions
where the rules put the variable of that name, or (:func:`by_argument`) the
argument the schema names with ``partition_by``.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import product

from pslc.diagnostics import Diagnostic
from pslc.model import ir
from pslc.model.partition import first_break, rule_atoms

MAX_TRIES = 100_000  # position assignments tried before giving up


@dataclass(frozen=True)
class Partitioning:
    """Argument position of the partition constant, per predicate name (upper case)."""

    positions: dict[str, int]
    variable: str  # the name the first rule gives the partition variable

    def position(self, predicate: str) -> int | None:
        return self.positions.get(predicate.upper())


def _var_at(atom: ir.RAtom, pos: int) -> int | None:
    a = atom.args[pos]
    return a.var if a.kind == ir.ArgKind.VAR else None


def _fits(rules: list[list[ir.RAtom]], pos: dict[int, int]) -> bool:
    for atoms in rules:
        vars_ = {_var_at(a, pos[a.predicate]) for a in atoms}
        if len(vars_) != 1 or None in vars_:
            return False
    return True


def detect(model: ir.Model, variable: str | None = None) -> tuple[Partitioning | None, str]:
    """The partitioning of ``model``, or ``None`` and the reason there is none."""
    rules = [rule_atoms(r) for r in model.rules]
    if not rules or any(not atoms for atoms in rules):
        return None, "a rule has no predicate atoms" if rules else "the model has no rules"
    used = sorted({a.predicate for atoms in rules for a in atoms})
    if variable is not None:
        return _by_name(model, rules, used, variable)
    # candidate positions of each predicate: a plain variable in every occurrence
    cands: dict[int, list[int]] = {}
    for p in used:
        occ = [a for atoms in rules for a in atoms if a.predicate == p]
        cands[p] = [i for i in range(model.predicates[p].arity) if all(_var_at(a, i) is not None for a in occ)]
        if not cands[p]:
            return None, f"{model.predicates[p].name} has no argument that is a variable in every rule"
    for k, choice in enumerate(product(*(cands[p] for p in used))):
        if k >= MAX_TRIES:
            return None, f"no partitioning found in {MAX_TRIES:,} position assignments"
        pos = dict(zip(used, choice))
        if _fits(rules, pos):
            return _result(model, rules, pos), ""
    return None, "no variable is shared by every atom of every rule"


def _by_name(model: ir.Model, rules, used, variable: str) -> tuple[Partitioning | None, str]:
    pos: dict[int, int] = {}
    for r, atoms in zip(model.rules, rules):
        if variable not in r.variables:
            return None, f"the rule on line {model.rule_line(r)} has no variable {variable}"
        v = r.variables.index(variable)
        for a in atoms:
            at = [i for i, arg in enumerate(a.args) if arg.kind == ir.ArgKind.VAR and arg.var == v]
            name = model.predicates[a.predicate].name
            if not at:
                return None, f"{name} on line {model.rule_line(r)} does not have {variable} as an argument"
            if pos.setdefault(a.predicate, at[0]) != at[0] or len(at) > 1:
                return None, f"{variable} is not at one argument position of {name} in every rule"
    return _result(model, rules, pos), ""


def by_argument(model: ir.Model, arg: str) -> tuple[Partitioning | None, Diagnostic | None]:
    """The partitioning by the argument named ``arg`` (the schema's ``partition_by``): every
    atom of every rule must have that argument, a plain variable there, one per rule; else
    a PSL462 diagnostic at the first atom (or rule) that breaks it."""
    pos: dict[int, int] = {}
    first: str | None = None

    def bad(node, message: str, label: str) -> tuple[None, Diagnostic]:
        return None, Diagnostic("PSL462", f"the rules are not partitioned by `{arg}` (the schema's partition_by): "
                                          f"{message}", source=model.source, span=node.span, label=label,
                                help="fix the rule or the declaration, or drop `partition_by` from the schema")

    if not model.rules:
        return None, Diagnostic("PSL462", "the model has no rules to partition", path=model.source.name)
    for rule in model.rules:
        found = first_break(model, rule, arg, pos)
        if found is not None:
            return bad(*found)
        first = first or _var_of(rule, arg, model)
    return Partitioning({model.predicates[p].name: i for p, i in pos.items()}, first), None


def _var_of(rule: ir.Rule, arg: str, model: ir.Model) -> str:
    """The name of the variable a rule that keeps to the partitioning puts at ``arg``."""
    a = rule_atoms(rule)[0]
    return rule.variables[a.args[model.predicates[a.predicate].arg_names.index(arg)].var]


def _result(model: ir.Model, rules, pos: dict[int, int]) -> Partitioning:
    first = model.rules[0]
    a = rules[0][0]
    name = first.variables[_var_at(a, pos[a.predicate])]
    return Partitioning({model.predicates[p].name: i for p, i in pos.items()}, name)
