"""The resolved model: predicates interned to ids, rules in the reference's
normal form (negated-DNF literals for logical rules, a linear form with all
atoms on the left for arithmetic rules), each with its source span.

This is the contract between the front end and everything after it
(lint, audit, grounding, learning).
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field
from typing import Union

from pslc.source import SourceFile, Span
from pslc.syntax import ast


@dataclass(frozen=True)
class Predicate:
    """A predicate: upper-cased name (PSL names are case-insensitive), arity,
    argument names, open/closed (``None`` when not declared) and optional
    constant domains per argument."""

    id: int
    name: str
    arity: int
    arg_names: tuple[str, ...]
    closed: bool | None
    domains: tuple[frozenset[str] | None, ...]
    declared: bool = True
    declared_in: str | None = None

    @property
    def open(self) -> bool:
        return self.closed is False

    def signature(self) -> str:
        return f"{self.name}({', '.join(self.arg_names)})"


class ArgKind(enum.IntEnum):
    VAR = 0
    CONST = 1
    SUM = 2


@dataclass(frozen=True, slots=True)
class Arg:
    """An atom argument: a rule variable (index into ``Rule.variables``), a
    constant, or a summation variable (index into ``Rule.variables``)."""

    kind: ArgKind
    var: int = -1
    value: str = ""


SPECIAL_OPS = ("==", "!=", "%")

# The largest rule weight pslc solves with (exactly: the solver works on the weights divided by
# the largest, and the objective, a sum of w * distance^p, stays finite). The reference reads
# weights as float32 (at most 3.4028235E38; `1e40` becomes Infinity).
MAX_WEIGHT = 1e300


@dataclass(frozen=True, slots=True)
class RAtom:
    """An atom in a rule. ``predicate`` is a predicate id, or -1 for a
    grounding-only comparison whose operator is in ``special``."""

    predicate: int
    args: tuple[Arg, ...]
    span: Span
    special: str = ""

    @property
    def is_special(self) -> bool:
        return self.predicate < 0


@dataclass(frozen=True)
class LogicalRule:
    """A logical rule as the negated DNF clause ``P & ~N``.

    ``positive`` holds the non-negated body atoms and the negated head atoms
    (they bind variables and drive grounding); ``negative`` the negated body
    atoms and the non-negated head atoms. The ground potential is
    ``1 - |P| + sum(P) - sum(N)`` (hinged when the ground rule has two or more
    literals).
    """

    index: int
    weight: float | None
    squared: bool
    variables: tuple[str, ...]
    positive: tuple[RAtom, ...]
    negative: tuple[RAtom, ...]
    span: Span
    node: ast.LogicalRule = field(repr=False, compare=False)

    kind = "logical"

    @property
    def is_hard(self) -> bool:
        return self.weight is None


@dataclass(frozen=True)
class LinearTerm:
    """``coefficient * atom``; ``value`` is the folded coefficient, or ``None``
    when it needs ``|X|`` at grounding time (then evaluate ``coefficient``)."""

    coefficient: ast.Coefficient
    value: float | None
    atom: RAtom


@dataclass(frozen=True)
class FilterLiteral:
    atom: RAtom
    negated: bool


@dataclass(frozen=True)
class ArithmeticRule:
    """``sum(terms) <comparator> constant`` with every atom on the left.

    ``filters`` maps a summation variable (index into ``variables``) to one
    conjunctive clause; disjunctive filters are split into several rules, as
    the reference does.
    """

    index: int
    weight: float | None
    squared: bool
    variables: tuple[str, ...]
    sum_variables: frozenset[int]
    terms: tuple[LinearTerm, ...]
    comparator: str
    constant: ast.Coefficient
    constant_value: float | None
    filters: tuple[tuple[int, tuple[FilterLiteral, ...]], ...]
    span: Span
    node: ast.ArithmeticRule = field(repr=False, compare=False)
    split_of: int | None = None

    kind = "arithmetic"

    @property
    def is_hard(self) -> bool:
        return self.weight is None


Rule = Union[LogicalRule, ArithmeticRule]


@dataclass(frozen=True)
class Duplicate:
    """A rule the reference would drop: it equals ``kept`` (weight ignored)."""

    kept: int  # index in Model.rules
    node: ast.Rule
    weight: float | None


@dataclass(frozen=True)
class Model:
    """A resolved rule file."""

    predicates: tuple[Predicate, ...]
    rules: tuple[Rule, ...]
    program: ast.Program
    duplicates: tuple[Duplicate, ...] = ()
    schema_origin: str | None = None
    partition_by: str | None = None  # the schema's `partition_by` argument name (docs/scale.md)

    @property
    def source(self) -> SourceFile:
        return self.program.source

    def predicate(self, name: str) -> Predicate | None:
        upper = name.upper()
        for p in self.predicates:
            if p.name == upper:
                return p
        return None

    def rule_line(self, rule: Rule) -> int:
        return self.source.line_col(rule.span.start)[0]

    def rule_text(self, rule: Rule) -> str:
        return self.source.text[rule.span.start:rule.span.end]

    @property
    def weights(self) -> tuple[float | None, ...]:
        return tuple(r.weight for r in self.rules)
