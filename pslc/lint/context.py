"""What a check sees: the model, the configuration, the schema and shared analyses."""

from __future__ import annotations

import functools
from collections.abc import Iterator
from dataclasses import dataclass, field

from pslc.config import LintConfig
from pslc.diagnostics import Diagnostic, Label
from pslc.model import ir
from pslc.model.schema import Schema
from pslc.source import Span
from pslc.syntax import ast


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

    # -- access ----------------------------------------------------------------
    @property
    def source(self):
        return self.model.source

    def predicate(self, pid: int) -> ir.Predicate:
        return self.model.predicates[pid]

    @functools.cached_property
    def _by_name(self) -> dict[str, ir.Predicate]:
        return {p.name: p for p in self.model.predicates}

    def lookup(self, name: str) -> ir.Predicate | None:
        """The predicate of a name as written (case-insensitive)."""
        return self._by_name.get(name.upper())

    def line(self, span: Span) -> int:
        return self.source.line_col(span.start)[0]

    def diag(self, code: str, message: str, span: Span, *, label: str = "",
             labels: tuple[Label, ...] = (), help: str | None = None,
             notes: tuple[str, ...] = ()) -> Diagnostic:
        return Diagnostic(code, message, source=self.source, span=span, label=label,
                          labels=labels, help=help, notes=notes)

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
    def slot_types(self) -> dict[tuple[int, int], int]:
        """Argument positions ``(predicate id, index)`` grouped into types.

        Two positions have the same type when one variable fills both in some
        rule, or two variables filling them are compared with ``==``/``!=``/``%``.
        """
        offset, n = [], 0
        for p in self.model.predicates:
            offset.append(n)
            n += p.arity
        parent = list(range(n))

        def find(x: int) -> int:
            while parent[x] != x:
                parent[x] = parent[parent[x]]
                x = parent[x]
            return x

        for rule in self.rules():
            first: dict[int, int] = {}
            compared = []
            for atom in rule_atoms(rule):
                if atom.is_special:
                    compared.append(atom)
                    continue
                base = offset[atom.predicate]
                for i, arg in enumerate(atom.args):
                    if arg.kind == ir.ArgKind.CONST:
                        continue
                    slot = base + i
                    seen = first.setdefault(arg.var, slot)
                    if seen != slot:
                        parent[find(slot)] = find(seen)
            for atom in compared:
                a, b = atom.args
                if a.var in first and b.var in first and ir.ArgKind.CONST not in (a.kind, b.kind):
                    parent[find(first[a.var])] = find(first[b.var])
        return {(p.id, i): find(offset[p.id] + i) for p in self.model.predicates for i in range(p.arity)}

    def facts(self, rule: ir.Rule) -> RuleFacts:
        """Variable counts, types and pairings of one rule (computed once)."""
        cache = self.__dict__.setdefault("_facts", {})
        key = id(rule.node)
        found = cache.get(key)
        if found is None:
            found = cache[key] = _facts(rule, self.slot_types)
        return found

    def variable_types(self, rule: ir.Rule) -> dict[int, int]:
        """Each variable of a rule mapped to the type of the positions it fills."""
        return self.facts(rule).types

    def variable_counts(self, rule: ir.Rule) -> dict[int, int]:
        """How often each plain (non-summation) variable occurs in a rule's atoms."""
        return self.facts(rule).counts

    def variable_spans(self, rule: ir.Rule) -> dict[str, list[Span]]:
        """Spans of each plain variable's occurrences in a rule's source (cached)."""
        cache = self.__dict__.setdefault("_spans", {})
        key = id(rule.node)
        if key not in cache:
            cache[key] = variable_spans(rule.node)
        return cache[key]


@dataclass
class RuleFacts:
    """Per-rule variable facts: ``counts`` of plain variables, their ``types``, the
    pairs that share a predicate atom (``together``) and the pairs compared by
    ``==``/``!=``/``%`` (``apart``); pairs are ``(a, b)`` with ``a < b``."""

    counts: dict[int, int]
    types: dict[int, int]
    together: set[tuple[int, int]]
    apart: set[tuple[int, int]]


_VAR, _CONST = ir.ArgKind.VAR, ir.ArgKind.CONST


def _facts(rule: ir.Rule, slot_types: dict[tuple[int, int], int]) -> RuleFacts:
    sums = getattr(rule, "sum_variables", frozenset())
    counts: dict[int, int] = {}
    types: dict[int, int] = {}
    together: set[tuple[int, int]] = set()
    apart: set[tuple[int, int]] = set()
    for atom in rule_atoms(rule):
        vs = []
        for i, arg in enumerate(atom.args):
            if arg.kind is _CONST:
                continue
            v = arg.var
            vs.append(v)
            if arg.kind is _VAR and v not in sums:
                counts[v] = counts.get(v, 0) + 1
            if atom.predicate >= 0 and v not in types:
                types[v] = slot_types[(atom.predicate, i)]
        if len(vs) > 1:
            pairs = together if atom.predicate >= 0 else apart
            for j, a in enumerate(vs):
                for b in vs[j + 1:]:
                    if a != b:
                        pairs.add((a, b) if a < b else (b, a))
    return RuleFacts(counts, types, together, apart)


def rule_atoms(rule: ir.Rule) -> list[ir.RAtom]:
    """Every atom of a rule: literals, or terms and filter atoms."""
    if isinstance(rule, ir.LogicalRule):
        return list(rule.positive) + list(rule.negative)
    atoms = [t.atom for t in rule.terms]
    for _, lits in rule.filters:
        atoms += [lit.atom for lit in lits]
    return atoms


def ast_atoms(node: ast.Rule) -> list[ast.AnyAtom]:
    """Every atom of a source rule, in source order."""
    if isinstance(node, ast.LogicalRule):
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
    for atom in ast_atoms(node):
        for t in atom_terms(atom):
            if isinstance(t, ast.Variable):
                out.setdefault(t.name, []).append(t.span)
    return out
