"""The syntax tree: what the author wrote, frozen and spanned, nothing resolved.

Both arrow spellings become one :class:`LogicalRule` (``<<`` rules are stored
body-first), both negation spellings one :class:`Literal` with a count, and an
arithmetic rule keeps its two sides as lists of :class:`Summand`. Names are the
strings as written; resolution (``pslc.model.resolve``) interns them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Union

from pslc.source import SourceFile, Span


# ---------------------------------------------------------------- terms ----
@dataclass(frozen=True, slots=True)
class Variable:
    name: str
    span: Span


@dataclass(frozen=True, slots=True)
class SumVariable:
    """``+X`` in an argument position: sum over the constants found there."""

    name: str
    span: Span


@dataclass(frozen=True, slots=True)
class Constant:
    """A quoted constant, with quotes stripped and escapes replaced."""

    value: str
    span: Span


Term = Union[Variable, SumVariable, Constant]


# ---------------------------------------------------------------- atoms ----
@dataclass(frozen=True, slots=True)
class Atom:
    predicate: str
    args: tuple[Term, ...]
    span: Span
    name_span: Span

    @property
    def is_summation(self) -> bool:
        return any(isinstance(a, SumVariable) for a in self.args)


@dataclass(frozen=True, slots=True)
class SpecialAtom:
    """A grounding-only comparison: ``==``, ``!=`` (also ``~=``, ``-``), ``%`` (also ``^``)."""

    op: str  # canonical: "==", "!=", "%"
    left: Union[Variable, Constant]
    right: Union[Variable, Constant]
    span: Span


AnyAtom = Union[Atom, SpecialAtom]


@dataclass(frozen=True, slots=True)
class Literal:
    """An atom under ``negations`` negation signs (``~~A`` has 2)."""

    atom: AnyAtom
    negations: int
    span: Span

    @property
    def negated(self) -> bool:
        return self.negations % 2 == 1


# -------------------------------------------------------------- weights ----
@dataclass(frozen=True, slots=True)
class Number:
    value: float
    text: str
    span: Span


# --------------------------------------------------------- coefficients ----
@dataclass(frozen=True, slots=True)
class Cardinality:
    """``|X|``: the number of constants a summation variable ranges over."""

    variable: str
    span: Span


@dataclass(frozen=True, slots=True)
class MinMax:
    function: str  # "@Max" or "@Min"
    left: "Coefficient"
    right: "Coefficient"
    span: Span


@dataclass(frozen=True, slots=True)
class BinaryCoefficient:
    op: str  # + - * /
    left: "Coefficient"
    right: "Coefficient"
    span: Span


Coefficient = Union[Number, Cardinality, MinMax, BinaryCoefficient]


@dataclass(frozen=True, slots=True)
class Summand:
    """One signed term of a linear expression: ``coefficient * atom`` or a constant.

    ``atom`` is ``None`` for a pure coefficient (a constant term). The sign is
    folded into the coefficient.
    """

    coefficient: Coefficient
    atom: AnyAtom | None
    span: Span


# -------------------------------------------------------------- filters ----
@dataclass(frozen=True, slots=True)
class FilterNot:
    operand: "FilterFormula"
    span: Span


@dataclass(frozen=True, slots=True)
class FilterAnd:
    operands: tuple["FilterFormula", ...]
    span: Span


@dataclass(frozen=True, slots=True)
class FilterOr:
    operands: tuple["FilterFormula", ...]
    span: Span


FilterFormula = Union[Atom, SpecialAtom, FilterNot, FilterAnd, FilterOr]


@dataclass(frozen=True, slots=True)
class Filter:
    """``{X: formula}`` after an arithmetic rule."""

    variable: str
    variable_span: Span
    formula: FilterFormula
    span: Span


# ---------------------------------------------------------------- rules ----
@dataclass(frozen=True, slots=True)
class LogicalRule:
    """``w: body >> head ^2`` or ``body >> head .``; ``body`` may be empty (a bare clause).

    ``weight`` is ``None`` for a hard rule. ``body`` is a conjunction and
    ``head`` a disjunction of literals. ``arrow`` records the spelling
    (``">>"``, ``"->"``, ``"<<"``, ``"<-"`` or ``""`` for a bare clause).
    """

    weight: Number | None
    body: tuple[Literal, ...]
    head: tuple[Literal, ...]
    squared: bool
    span: Span
    arrow: str = ">>"
    exponent_span: Span | None = None

    @property
    def is_hard(self) -> bool:
        return self.weight is None


@dataclass(frozen=True, slots=True)
class ArithmeticRule:
    """``w: lhs <op> rhs ^2 {X: filter}`` or ``lhs <op> rhs . {X: filter}``."""

    weight: Number | None
    lhs: tuple[Summand, ...]
    relation: str  # "=", "<=", ">="
    rhs: tuple[Summand, ...]
    squared: bool
    filters: tuple[Filter, ...]
    span: Span
    exponent_span: Span | None = None

    @property
    def is_hard(self) -> bool:
        return self.weight is None


Rule = Union[LogicalRule, ArithmeticRule]


@dataclass(frozen=True, slots=True)
class Comment:
    text: str
    span: Span


@dataclass(frozen=True)
class Program:
    """A parsed rule file: its rules in order, its comments, and its source."""

    rules: tuple[Rule, ...]
    comments: tuple[Comment, ...]
    source: SourceFile
    #: operators written as two tokens with a space or comment between (`& &`, `! =`),
    #: which the reference accepts; the linter suggests the usual spelling (PSL213)
    spaced: tuple[Span, ...] = ()
