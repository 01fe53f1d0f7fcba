"""What a check sees: the model, the configuration, the schema and shared analyses.

The analyses that several checks need (variable counts, types and spans per rule,
argument-position types, how predicates are used) are computed once per
:class:`LintContext` and shared, so a large file is walked a few times in all
rather than once per check.
"""

from __future__ import annotations

import functools
from collections.abc import Iterator
from dataclasses import dataclass, field

from pslc.config import LintConfig
from pslc.diagnostics import Diagnostic, Label, make_diagnostic
from pslc.model import ir
from pslc.model.partition import every_atom as rule_atoms
from pslc.model.schema import Schema
from pslc.source import Span
from pslc.syntax import ast

_LogicalAST = ast.LogicalRule
_Variable = ast.Variable
_SpecialAtom = ast.SpecialAtom


@dataclass
class LintContext:
    """The input of every check.

    Attributes:
        model: the resolved model (valid rules only, duplicates removed).
        config: the lint settings.
        schema: the declarations, or ``None`` when they were inferred from use.
        has_errors: whether parsing or resolution reported errors (whole-model
            checks are then skipped: the failed rules are missing from ``model``).
    """

    model: ir.Model
    config: LintConfig = field(default_factory=LintConfig)
    schema: Schema | None = None
    has_errors: bool = False
    #: ``(previous, next)``: per rule node, its variable counts and joins (see :attr:`_index`)
    #: kept between lints of one document with the same predicates (``None``: no memo)
    memo: tuple[dict, dict] | None = None
    #: the context of the whole model, when this one sees some of its rules only: the
    #: whole-model analyses (:attr:`_slot_table`) are the whole context's
    whole: LintContext | None = None

    def restricted(self, rules) -> LintContext:
        """The context of some of the model's rules, sharing the whole-model analyses."""
        import dataclasses

        return LintContext(dataclasses.replace(self.model, rules=tuple(rules)), self.config,
                           self.schema, self.has_errors, whole=self.whole or self)

    # -- access ----------------------------------------------------------------
    @property
    def source(self):
        return self.model.source

    def predicate(self, pid: int) -> ir.Predicate:
        return self.model.predicates[pid]

    @functools.cached_property
    def _by_name(self) -> dict[str, ir.Predicate]:
        return {p.name: p for p in self.model.predicates}

    @functools.cached_property
    def _by_spelling(self) -> dict[str, ir.Predicate | None]:
        return {}

    def lookup(self, name: str) -> ir.Predicate | None:
        """The predicate of a name as written (case-insensitive)."""
        memo = self._by_spelling
        try:
            return memo[name]
        except KeyError:
            found = memo[name] = self._by_name.get(name.upper())
            return found

    def line(self, span: Span) -> int:
        return self.source.line_col(span.start)[0]

    def diag(self, code: str, message: str, span: Span, *, label: str = "",
             labels: tuple[Label, ...] = (), help: str | None = None,
             notes: tuple[str, ...] = ()) -> Diagnostic:
        return make_diagnostic(code, message, self.model.program.source, span, label, labels,
                               help, notes)

    def rules(self) -> list[ir.Rule]:
        """One IR rule per source rule (a split arithmetic rule is given once)."""
        return self._unique_rules

    @functools.cached_property
    def _unique_rules(self) -> list[ir.Rule]:
        seen: set[int] = set()
        out = []
        for r in self.model.rules:
            if id(r.node) not in seen:
                seen.add(id(r.node))
                out.append(r)
        return out

    # -- shared analyses ---------------------------------------------------------
    @functools.cached_property
    def _slot_table(self) -> list[list[int]]:
        """Argument positions grouped into types, as ``table[predicate id][index]``.

        Two positions have the same type when one variable fills both in some
        rule, or two variables filling them are compared with ``==``/``!=``/``%``.
        """
        if self.whole is not None:
            return self.whole._slot_table
        offset = self._offsets
        n = offset[-1] + self.model.predicates[-1].arity if offset else 0
        parent = list(range(n))

        def find(x: int) -> int:
            while parent[x] != x:
                parent[x] = parent[parent[x]]
                x = parent[x]
            return x

        for a, b in sorted(self._index[1]):
            ra, rb = find(a), find(b)
            if ra != rb:
                parent[ra] = rb
        return [[find(offset[p.id] + i) for i in range(p.arity)] for p in self.model.predicates]

    @functools.cached_property
    def _offsets(self) -> list[int]:
        offset, n = [], 0
        for p in self.model.predicates:
            offset.append(n)
            n += p.arity
        return offset

    @functools.cached_property
    def _index(self) -> tuple[dict[int, dict[int, int]], set[tuple[int, int]]]:
        """One pass over every rule's atoms: the variable counts of each rule (by
        ``id(rule.node)``, see :meth:`variable_counts`) and the pairs of argument
        positions that some rule joins (see :attr:`_slot_table`; rules repeat the
        same joins, so they are collected once and merged afterwards)."""
        offset = self._offsets
        counts_of: dict[int, dict[int, int]] = {}
        joins: set[tuple[int, int]] = set()
        old, new = self.memo if self.memo is not None else ({}, None)
        for rule in self.rules():
            node = rule.node
            hit = old.get(id(node))
            if hit is None or hit[0] is not node:
                hit = (node, *_rule_index(rule, offset))
            if new is not None:
                new[id(node)] = hit
            counts_of[id(node)] = hit[1]
            joins.update(hit[2])
        return counts_of, joins

    def variable_counts(self, rule: ir.Rule) -> dict[int, int]:
        """How often each plain (non-summation) variable occurs in a rule's atoms."""
        found = self._index[0].get(id(rule.node))
        if found is None:  # not a rule of the model
            found = _counts(rule)
        return found

    @functools.cached_property
    def _spans_cache(self) -> dict[int, dict[str, list[Span]]]:
        return {}

    def variable_spans(self, rule: ir.Rule) -> dict[str, list[Span]]:
        """Spans of each plain variable's occurrences in a rule's source (cached)."""
        cache = self._spans_cache
        key = id(rule.node)
        found = cache.get(key)
        if found is None:
            found = cache[key] = variable_spans(rule.node)
        return found


_VAR, _CONST = ir.ArgKind.VAR, ir.ArgKind.CONST
_NO_SUMS: frozenset[int] = frozenset()


def _rule_index(rule: ir.Rule, offset: list[int]) -> tuple[dict[int, int], set[tuple[int, int]]]:
    """A rule's part of :attr:`LintContext._index`: its variable counts and the pairs of
    argument positions it joins."""
    sums = getattr(rule, "sum_variables", _NO_SUMS)
    counts: dict[int, int] = {}
    get = counts.get
    joins: set[tuple[int, int]] = set()
    add = joins.add
    first: dict[int, int] = {}  # variable -> the first position it fills
    compared = None
    for atom in rule_atoms(rule):
        p = atom.predicate
        if p < 0:
            for arg in atom.args:
                if arg.kind is _VAR:
                    v = arg.var
                    if v not in sums:
                        counts[v] = get(v, 0) + 1
            if compared is None:
                compared = [atom]
            else:
                compared.append(atom)
            continue
        slot = offset[p]
        for arg in atom.args:
            kind = arg.kind
            if kind is not _CONST:
                v = arg.var
                if kind is _VAR and v not in sums:
                    counts[v] = get(v, 0) + 1
                seen = first.get(v)
                if seen is None:
                    first[v] = slot
                elif seen != slot:
                    add((slot, seen))
            slot += 1
    if compared is not None:
        for atom in compared:
            a, b = atom.args
            if a.var in first and b.var in first and a.kind != _CONST and b.kind != _CONST:
                add((first[a.var], first[b.var]))
    return counts, joins


def _counts(rule: ir.Rule) -> dict[int, int]:
    """How often each plain (non-summation) variable occurs in the rule's atoms."""
    sums = getattr(rule, "sum_variables", _NO_SUMS)
    counts: dict[int, int] = {}
    get = counts.get
    for atom in rule_atoms(rule):
        for arg in atom.args:
            if arg.kind is _VAR:
                v = arg.var
                if v not in sums:
                    counts[v] = get(v, 0) + 1
    return counts


def ast_atoms(node: ast.Rule) -> list[ast.AnyAtom]:
    """Every atom of a source rule, in source order."""
    if type(node) is _LogicalAST or isinstance(node, ast.LogicalRule):
        return [lit.atom for lit in node.body + node.head]
    atoms = [s.atom for s in node.lhs + node.rhs if s.atom is not None]
    for f in node.filters:
        atoms += list(_filter_atoms(f.formula))
    return atoms


def _filter_atoms(f: ast.FilterFormula) -> Iterator[ast.AnyAtom]:
    if isinstance(f, ast.FilterNot):
        yield from _filter_atoms(f.operand)
    elif isinstance(f, (ast.FilterAnd, ast.FilterOr)):
        for o in f.operands:
            yield from _filter_atoms(o)
    else:
        yield f


def atom_terms(atom: ast.AnyAtom) -> tuple[ast.Term, ...]:
    if isinstance(atom, ast.SpecialAtom):
        return (atom.left, atom.right)
    return atom.args


def variable_spans(node: ast.Rule) -> dict[str, list[Span]]:
    """Spans of each plain variable's occurrences in a source rule."""
    out: dict[str, list[Span]] = {}
    get = out.get
    if type(node) is _LogicalAST:
        atoms = [lit.atom for lit in node.body]
        atoms += [lit.atom for lit in node.head]
    else:
        atoms = ast_atoms(node)
    for atom in atoms:
        terms = (atom.left, atom.right) if type(atom) is _SpecialAtom else atom_terms(atom)
        for t in terms:
            if type(t) is _Variable or isinstance(t, ast.Variable):
                spans = get(t.name)
                if spans is None:
                    out[t.name] = [t.span]
                else:
                    spans.append(t.span)
    return out
