"""ast.Program + declarations -> ir.Model, with the reference's semantic checks (PSL1xx)."""

from __future__ import annotations

import re
from dataclasses import dataclass

from pslc._gc import gc_paused
from pslc.diagnostics import Diagnostic, Label
from pslc.model import ir
from pslc.model.schema import Schema
from pslc.source import Span
from pslc.syntax import ast
from pslc.syntax.makers import maker as _maker

_VAR_NAME = re.compile(r"^[a-zA-Z]\w*$", re.ASCII)  # the reference's lexer: ASCII only
_PRED_NAME = re.compile(r"^\w+$", re.ASCII)

_mk_ratom = _maker(ir.RAtom)
_mk_arg = _maker(ir.Arg)
_mk_logical = _maker(ir.LogicalRule)
_mk_term = _maker(ir.LinearTerm)
_mk_arithmetic = _maker(ir.ArithmeticRule)
_mk_filter_literal = _maker(ir.FilterLiteral)
_mk_binary = _maker(ast.BinaryCoefficient)
_mk_number = _maker(ast.Number)
_VAR, _CONST, _SUM = ir.ArgKind.VAR, ir.ArgKind.CONST, ir.ArgKind.SUM
_Variable, _SumVariable, _SpecialAtom = ast.Variable, ast.SumVariable, ast.SpecialAtom
_Number = ast.Number


class _RuleError(Exception):
    def __init__(self, diag: Diagnostic):
        self.diag = diag


@dataclass
class _PredTable:
    schema: Schema | None
    source: object
    preds: dict
    first_use: dict
    diags: list
    valid: set = None  # predicate spellings already checked

    def __post_init__(self):
        self.valid = set()
        self.by_id: dict[int, ir.Predicate] = {}
        self.checked: dict[str, ir.Predicate] = {}  # the predicate of each spelling in `valid`

    def lookup(self, atom: ast.Atom) -> int:
        name = atom.predicate
        pred = self.checked.get(name)
        if pred is not None and len(atom.args) == pred.arity:
            return pred.id
        upper = name.upper()
        pred = self.preds.get(upper)
        if pred is not None and len(atom.args) == pred.arity and name in self.valid:
            return pred.id
        if not _PRED_NAME.match(name):
            raise _RuleError(Diagnostic(
                "PSL106", f"invalid predicate name `{name}`", source=self.source, span=atom.name_span,
                help="predicate names may use letters, digits and `_` only"))
        if upper not in self.preds:
            decl = self.schema.get(upper) if self.schema is not None else None
            if self.schema is not None and decl is None:
                known = ", ".join(sorted(self.schema.predicates)[:8])
                raise _RuleError(Diagnostic(
                    "PSL101", f"undeclared predicate `{name}`", source=self.source, span=atom.name_span,
                    help=f"declare it in {self.schema.origin or 'the schema'}"
                         + (f" (declared: {known})" if known else "")))
            if decl is not None:
                pred = ir.Predicate(len(self.preds), upper, decl.arity, tuple(decl.args),
                                    None if decl.open is None else not decl.open, decl.domain_list(),
                                    True, self.schema.origin)
            else:
                n = len(atom.args)
                pred = ir.Predicate(len(self.preds), upper, n, tuple(f"arg{i}" for i in range(n)),
                                    None, (None,) * n, False, None)
                self.first_use[upper] = atom
            self.preds[upper] = pred
            self.by_id[pred.id] = pred
        pred = self.preds[upper]
        self.valid.add(name)
        self.checked[name] = pred
        if len(atom.args) != pred.arity:
            where = (f"declared as `{pred.signature()}` in {pred.declared_in}" if pred.declared
                     else "it is used with {} argument{} earlier".format(pred.arity, "" if pred.arity == 1 else "s"))
            labels = ()
            first = self.first_use.get(upper)
            if first is not None and not pred.declared:
                labels = (Label(first.span, f"first used with {pred.arity} here"),)
            raise _RuleError(Diagnostic(
                "PSL102", f"`{pred.name}` takes {pred.arity} argument{'s' if pred.arity != 1 else ''}, "
                          f"but {len(atom.args)} {'were' if len(atom.args) != 1 else 'was'} given",
                source=self.source, span=atom.span, label=f"{len(atom.args)} given", labels=labels,
                help=where))
        return pred.id


class _Resolver:
    def __init__(self, program: ast.Program, schema: Schema | None):
        self.program = program
        self.source = program.source
        self.table = _PredTable(schema, self.source, {}, {}, [])
        self.checked = self.table.checked
        self.diags: list[Diagnostic] = []
        self.valid_vars: set[str] = set()
        self.args: dict = {}
        self.var_args: list[ir.Arg] = []
        self.var_keys: dict[str, tuple] = {}
        self.const_args: dict[str, ir.Arg] = {}

    def err(self, code, message, span, help=None, label=""):
        return _RuleError(Diagnostic(code, message, source=self.source, span=span, help=help, label=label))

    # -- terms -----------------------------------------------------------
    def var_index(self, name: str, span: Span, names: dict) -> int:
        index = names.get(name)
        if index is not None:
            return index
        if name not in self.valid_vars:
            if not _VAR_NAME.match(name):
                raise self.err("PSL105", f"invalid variable name `{name}`", span,
                               help="variables start with a letter and use letters, digits and `_`")
            self.valid_vars.add(name)
        index = names[name] = len(names)
        return index

    def arg(self, kind, var: int = -1, value: str = "") -> ir.Arg:
        key = (kind, var, value)
        a = self.args.get(key)
        if a is None:
            a = self.args[key] = _mk_arg(kind, var, value)
        return a

    def ratom(self, atom: ast.AnyAtom, names: dict, allow_sum: bool = False) -> ir.RAtom:
        return self.ratom_key(atom, names)[0]

    def ratom_key(self, atom: ast.AnyAtom, names: dict) -> tuple[ir.RAtom, tuple]:
        """The resolved atom and its part of :func:`rule_key` (variables by name)."""
        args = []
        parts = []
        special = type(atom) is _SpecialAtom
        terms = (atom.left, atom.right) if special else atom.args
        var_args = self.var_args
        var_keys = self.var_keys
        n_args = len(var_args)
        for t in terms:
            tt = type(t)
            if tt is _Variable:
                name = t.name
                i = names.get(name)
                if i is None:
                    i = self.var_index(name, t.span, names)
                if i >= n_args:
                    while i >= len(var_args):
                        var_args.append(_mk_arg(_VAR, len(var_args), ""))
                    n_args = len(var_args)
                args.append(var_args[i])
                k = var_keys.get(name)
                if k is None:
                    k = var_keys[name] = (_VAR, name)
                parts.append(k)
            elif tt is _SumVariable:
                args.append(self.arg(_SUM, self.var_index(t.name, t.span, names)))
                parts.append((_SUM, t.name))
            else:
                a = self.const_args.get(t.value)
                if a is None:
                    a = self.const_args[t.value] = _mk_arg(_CONST, -1, t.value)
                args.append(a)
                parts.append((_CONST, t.value))
        if special:
            return _mk_ratom(-1, tuple(args), atom.span, atom.op), (-1, atom.op, tuple(parts))
        pred = self.checked.get(atom.predicate)  # _PredTable.lookup's first test, inline
        if pred is not None and len(terms) == pred.arity:
            pid = pred.id
        else:
            pid = self.table.lookup(atom)
        return _mk_ratom(pid, tuple(args), atom.span, ""), (pid, "", tuple(parts))

    # -- logical -----------------------------------------------------------
    def logical(self, index: int, rule: ast.LogicalRule) -> ir.LogicalRule:
        names: dict[str, int] = {}
        pos, neg = [], []
        pos_keys, neg_keys = [], []
        ratom_key = self.ratom_key
        for in_body, lits in ((True, rule.body), (False, rule.head)):
            seen = set()
            for lit in lits:
                ra, akey = ratom_key(lit.atom, names)
                negated = lit.negations % 2 == 1
                # == (ra.predicate, ra.special, ra.args, negated): within a rule the
                # key's variable names stand for the argument indices one to one
                n_seen = len(seen)
                seen.add((akey, negated))
                if len(seen) == n_seen:  # seen before
                    # The reference builds `A & B & C` as ((A & B) & C), merging repeated
                    # literals at each step: a repetition in the first pair leaves one
                    # formula where it needs two ("Must provide at least two formulas").
                    if lit is lits[1] and lits[0].negations == lit.negations:
                        raise self.err(
                            "PSL114", "the same literal twice", lit.span,
                            help="the reference merges repeated literals and then has a single "
                                 "literal where it needs two; remove the repetition",
                            label="repeats an earlier literal")
                    continue
                if in_body != negated:
                    pos.append(ra)
                    pos_keys.append(akey)
                else:
                    neg.append(ra)
                    neg_keys.append(akey)
        variables = tuple(names)
        if not variables:
            raise self.err("PSL104", "rule has no variables", rule.span,
                           help="a rule of constants only contributes a constant; use variables, "
                                "or observe the atoms directly")
        bound = {a.var for r in pos if r.predicate >= 0 for a in r.args if a.kind is _VAR}
        unbound = sorted(v for i, v in enumerate(variables) if i not in bound) \
            if len(bound) != len(variables) else ()
        if unbound:
            spans = [t.span for lit in rule.body + rule.head for t in _terms(lit.atom)
                     if isinstance(t, ast.Variable) and t.name in unbound]
            listed = ", ".join(f"`{v}`" for v in unbound)
            raise _RuleError(Diagnostic(
                "PSL103", f"variable{'s' if len(unbound) > 1 else ''} {listed} not bound by a positive literal",
                source=self.source, span=spans[0] if spans else rule.span,
                labels=tuple(Label(s, "") for s in spans[1:]),
                help="every variable must occur in a non-negated body atom (or a negated head atom) "
                     "of a real predicate; `==`, `!=` and `%` do not bind. For a positive prior use "
                     "an observed prior predicate or `w: P(A) = 0.3`",
                label="only here"))
        weight = rule.weight.value if rule.weight is not None else None
        self.last_key = ("L", weight is None, rule.squared, frozenset(pos_keys), frozenset(neg_keys))
        return _mk_logical(index, weight, rule.squared, variables, tuple(pos), tuple(neg),
                           rule.span, rule)

    # -- arithmetic ------------------------------------------------------------
    def arithmetic(self, index: int, rule: ast.ArithmeticRule) -> list[ir.ArithmeticRule]:
        names: dict[str, int] = {}
        sum_vars: dict[str, Span] = {}
        plain: dict[str, Span] = {}
        terms: list[ir.LinearTerm] = []
        const_parts: list[tuple[int, ast.Coefficient]] = []
        # every summation variable of the rule, wherever it is written: `|Y| * A(X) + B(+Y)` is valid
        summed = {t.name for side in (rule.lhs, rule.rhs) for s in side if s.atom is not None
                  for t in _terms(s.atom) if isinstance(t, ast.SumVariable)}
        for sign, side in ((1, rule.lhs), (-1, rule.rhs)):
            for s in side:
                if s.atom is None:
                    const_parts.append((-sign, s.coefficient))
                    continue
                for t in _terms(s.atom):
                    if isinstance(t, ast.SumVariable):
                        if t.name in sum_vars:
                            raise self.err("PSL107", f"summation variable `+{t.name}` used twice", t.span,
                                           help="each `+X` may appear once per rule; use another name")
                        sum_vars[t.name] = t.span
                    elif isinstance(t, ast.Variable):
                        plain.setdefault(t.name, t.span)
                ra = self.ratom(s.atom, names, allow_sum=True)
                coef = s.coefficient if sign > 0 else _mk_binary(
                    "*", _mk_number(-1.0, "-1", s.span), s.coefficient, s.coefficient.span)
                terms.append(_mk_term(coef, self.fold(coef, summed), ra))
        if len(terms) > 1 and len({(t.atom.predicate, t.atom.special, t.atom.args) for t in terms}) == 1:
            raise self.err("PSL114", "the same atom in every term", rule.span,
                           help="the reference cannot ground this rule (its grounding query merges the "
                                "repeated atom and fails); combine the terms: `2 * A(X)` for `A(X) + A(X)`")
        self.check_bound(rule, terms, names, sum_vars)
        for name in sum_vars:
            if name in plain:
                raise self.err("PSL108", f"summation variable `+{name}` also used as `{name}`", plain[name],
                               help="a summation variable cannot be a normal variable; rename one of them")
        for sign, c in const_parts:
            self.check_cardinality(c, sum_vars)
        constant = None
        for sign, c in const_parts:
            c = c if sign > 0 else _mk_binary("*", _mk_number(-1.0, "-1", c.span), c, c.span)
            constant = c if constant is None else _mk_binary("+", constant, c, c.span)
        if constant is None:
            constant = _mk_number(0.0, "0", rule.span)
        constant_value = self.fold(constant, sum_vars)
        # filters
        clauses_per_filter = []
        for f in rule.filters:
            _check_filter_repeats(self, f.formula)
            if not sum_vars:
                raise self.err("PSL112", "filter on a rule without summation", f.span,
                               help="filters restrict `+X` summation variables; this rule has none")
            if f.variable not in sum_vars:
                raise self.err("PSL110", f"filter key `{f.variable}` is not a summation variable",
                               f.variable_span,
                               help=f"summation variables here: {', '.join('+' + v for v in sum_vars)}")
            clauses = []
            for clause in _dnf(f.formula):
                lits = []
                for atom, negated in clause:
                    for t in _terms(atom):
                        if isinstance(t, ast.Variable) and t.name != f.variable and t.name not in names:
                            raise self.err("PSL111", f"unknown variable `{t.name}` in filter", t.span,
                                           help="a filter may use its key and the rule's variables")
                    ra = self.ratom(atom, names)
                    if not ra.is_special and self.table.preds_by_id(ra.predicate).closed is False:
                        p = self.table.preds_by_id(ra.predicate)
                        raise self.err("PSL113", f"open predicate `{p.name}` in a filter", atom.span,
                                       help="filters are evaluated on observed data; use a closed predicate")
                    lits.append(_mk_filter_literal(ra, negated))
                clauses.append((names[f.variable], tuple(lits)))
            clauses_per_filter.append(clauses)
        variables = tuple(names)
        weight = rule.weight.value if rule.weight is not None else None
        sv = frozenset(names[v] for v in sum_vars)
        combos = [[]]
        for clauses in clauses_per_filter:
            combos = [c + [cl] for c in combos for cl in clauses]
        out = []
        for combo in combos:
            out.append(_mk_arithmetic(index, weight, rule.squared, variables, sv, tuple(terms),
                                         rule.relation, constant, constant_value, tuple(combo),
                                         rule.span, rule, split_of=index if len(combos) > 1 else None))
        return out

    def check_bound(self, rule: ast.ArithmeticRule, terms, names: dict, sum_vars) -> None:
        """Every variable of an arithmetic rule occurs in an atom of a real predicate (the
        reference rejects the rule when it grounds it)."""
        bound = {a.var for t in terms if not t.atom.is_special for a in t.atom.args if a.kind is not _CONST}
        unbound = [v for v, i in names.items() if i not in bound and v not in sum_vars]
        if not unbound:
            return
        spans = [t.span for s in (*rule.lhs, *rule.rhs) if isinstance(s.atom, ast.SpecialAtom)
                 for t in _terms(s.atom) if isinstance(t, ast.Variable) and t.name in unbound]
        listed = ", ".join(f"`{v}`" for v in unbound)
        raise _RuleError(Diagnostic(
            "PSL103", f"variable{'s' if len(unbound) > 1 else ''} {listed} not bound by an atom",
            source=self.source, span=spans[0] if spans else rule.span,
            labels=tuple(Label(s, "") for s in spans[1:]), label="only in a comparison",
            help="every variable of an arithmetic rule must occur in an atom of a real predicate: "
                 "`(X - Y)`, `(X != Y)`, `(X == Y)` and `(X % Y)` compare constants and bind nothing "
                 "(the reference rejects the rule when it grounds it)"))

    def check_cardinality(self, c: ast.Coefficient, sum_vars) -> None:
        if type(c) is _Number:  # the common case: nothing to check
            return
        for node in _coef_nodes(c):
            if isinstance(node, ast.Cardinality) and node.variable not in sum_vars:
                raise self.err("PSL109", f"`|{node.variable}|` of a variable that is not summed", node.span,
                               help=f"cardinality counts the constants of a summation variable `+{node.variable}`")

    def fold(self, c: ast.Coefficient, sum_vars) -> float | None:
        """Evaluate a coefficient without cardinalities; ``None`` if it needs ``|X|``."""
        if type(c) is _Number:  # the common case
            return c.value
        self.check_cardinality(c, sum_vars)
        try:
            return evaluate_coefficient(c, None)
        except _NeedsCardinality:
            # a divisor that is zero whatever the counts (`|A| - |A|`) fails every grounding
            names = [n.variable for n in _coef_nodes(c) if isinstance(n, ast.Cardinality)]
            for k in (1, 2, 3, 7):
                try:
                    evaluate_coefficient(c, {v: k for v in names})
                    return None
                except ZeroDivisionError as e:
                    span = e.args[0] if e.args and isinstance(e.args[0], Span) else c.span
            raise self.err("PSL012", "division by zero", span,
                           help="the divisor is zero whatever the number of constants; the reference "
                                "throws `ArithmeticException` when it grounds the rule")
        except ZeroDivisionError as e:
            span = e.args[0] if e.args and isinstance(e.args[0], Span) else c.span
            raise self.err("PSL012", "division by zero", span,
                           help="the divisor evaluates to 0; the reference throws `ArithmeticException`")

    # -- program ------------------------------------------------------------------
    def run(self) -> tuple[ir.Model, list[Diagnostic]]:
        rules: list[ir.Rule] = []
        dups: list[ir.Duplicate] = []
        keys: dict = {}
        for node in self.program.rules:
            try:
                if type(node) is ast.LogicalRule:
                    built = [self.logical(len(rules), node)]
                    key = self.last_key  # == rule_key(built[0]), built on the way
                else:
                    built = self.arithmetic(len(rules), node)
                    key = rule_key(built[0]) if len(built) == 1 else tuple(rule_key(b) for b in built)
            except _RuleError as e:
                self.diags.append(e.diag)
                continue
            if key in keys:
                dups.append(ir.Duplicate(keys[key], node, built[0].weight))
                continue
            keys[key] = len(rules)
            base = len(rules)
            if len(built) == 1:
                b = built[0]
                rules.append(b if b.index == base else _reindex(b, base))
                continue
            for b in built:
                rules.append(_reindex(b, base + built.index(b)))
        preds = tuple(sorted(self.table.preds.values(), key=lambda p: p.id))
        model = ir.Model(preds, tuple(rules), self.program, tuple(dups),
                         self.table.schema.origin if self.table.schema else None,
                         self.table.schema.partition_by if self.table.schema else None)
        return model, self.diags


def _reindex(rule, index):
    from dataclasses import replace

    return rule if rule.index == index else replace(rule, index=index)


def _preds_by_id(self, pid: int) -> ir.Predicate:
    return self.by_id[pid]


_PredTable.preds_by_id = _preds_by_id


def _terms(atom):
    if isinstance(atom, ast.SpecialAtom):
        return (atom.left, atom.right)
    return atom.args


def _coef_nodes(c):
    yield c
    if isinstance(c, (ast.BinaryCoefficient, ast.MinMax)):
        yield from _coef_nodes(c.left)
        yield from _coef_nodes(c.right)


class _NeedsCardinality(Exception):
    pass


def evaluate_coefficient(c: ast.Coefficient, cardinality: dict[str, int] | None) -> float:
    """Evaluate a coefficient; ``cardinality`` maps summation variable names to counts."""
    if isinstance(c, ast.Number):
        return c.value
    if isinstance(c, ast.Cardinality):
        if cardinality is None:
            raise _NeedsCardinality()
        return float(cardinality[c.variable])
    if isinstance(c, ast.MinMax):
        a = evaluate_coefficient(c.left, cardinality)
        b = evaluate_coefficient(c.right, cardinality)
        return max(a, b) if c.function == "@Max" else min(a, b)
    a = evaluate_coefficient(c.left, cardinality)
    b = evaluate_coefficient(c.right, cardinality)
    if c.op == "+":
        return a + b
    if c.op == "-":
        return a - b
    if c.op == "*":
        return a * b
    if b == 0.0:
        raise ZeroDivisionError(c.right.span)
    return a / b


def _dnf(f) -> list[list[tuple[ast.AnyAtom, bool]]]:
    """Disjunctive normal form of a filter formula, as clauses of (atom, negated)."""
    def go(node, neg):
        if isinstance(node, ast.FilterNot):
            return go(node.operand, not neg)
        if isinstance(node, (ast.FilterAnd, ast.FilterOr)):
            conj = isinstance(node, ast.FilterAnd) != neg
            parts = [go(o, neg) for o in node.operands]
            if conj:
                out = [[]]
                for p in parts:
                    out = [a + b for a in out for b in p]
                return out
            return [c for p in parts for c in p]
        return [[(node, neg)]]
    return go(f, False)


def atom_key(a: ir.RAtom, names: tuple[str, ...]):
    return (a.predicate, a.special,
            tuple((x.kind, names[x.var] if x.kind is not _CONST else x.value) for x in a.args))


def rule_key(rule: ir.Rule):
    """Equality as the reference's ``equals`` (weight ignored)."""
    n = rule.variables
    if isinstance(rule, ir.LogicalRule):
        return ("L", rule.is_hard, rule.squared, frozenset(atom_key(a, n) for a in rule.positive),
                frozenset(atom_key(a, n) for a in rule.negative))
    # terms in order: the reference keeps `A + B = 1` and `B + A = 1` as two rules
    constant = rule.constant_value if rule.constant_value is not None else _coef_key(rule.constant)
    return ("A", rule.is_hard, rule.squared, rule.comparator, constant,
            tuple((t.value if t.value is not None else _coef_key(t.coefficient), atom_key(t.atom, n))
                  for t in rule.terms),
            frozenset((n[v], frozenset((atom_key(l.atom, n), l.negated) for l in lits))
                      for v, lits in rule.filters))


def _coef_key(c: ast.Coefficient):
    """A coefficient's structure without its spans."""
    if isinstance(c, ast.Number):
        return c.value
    if isinstance(c, ast.Cardinality):
        return ("|", c.variable)
    if isinstance(c, ast.MinMax):
        return (c.function, _coef_key(c.left), _coef_key(c.right))
    return (c.op, _coef_key(c.left), _coef_key(c.right))


def _filter_key(f):
    if isinstance(f, ast.FilterNot):
        return ("~", _filter_key(f.operand))
    if isinstance(f, (ast.FilterAnd, ast.FilterOr)):
        return (type(f).__name__, frozenset(_filter_key(x) for x in _flat_filter(f)))
    if isinstance(f, ast.SpecialAtom):
        return (f.op, _term_key(f.left), _term_key(f.right))
    return (f.predicate.upper(), tuple(_term_key(t) for t in f.args))


def _term_key(t):
    return (type(t).__name__, getattr(t, "name", None), getattr(t, "value", None))


def _flat_filter(f):
    out = []
    for x in f.operands:
        if type(x) is type(f):
            out.extend(_flat_filter(x))
        else:
            out.append(x)
    return out


def _check_filter_repeats(resolver, f) -> None:
    """The reference merges repeated parts of `&`/`|` in a filter and fails when one is left."""
    if isinstance(f, ast.FilterNot):
        _check_filter_repeats(resolver, f.operand)
    elif isinstance(f, (ast.FilterAnd, ast.FilterOr)):
        for x in f.operands:
            _check_filter_repeats(resolver, x)
        if len({_filter_key(x) for x in _flat_filter(f)}) < 2:
            raise resolver.err("PSL114", "the same literal twice", f.span,
                               help="the reference merges repeated literals and then has a single "
                                    "literal where it needs two; remove the repetition")


def resolve(program: ast.Program, schema: Schema | None = None) -> tuple[ir.Model, list[Diagnostic]]:
    """Resolve names and check rules as the reference does.

    Returns the model of the valid rules and the diagnostics; the caller decides
    whether errors are fatal. Without a schema, declarations are inferred from use.

    Example:
        >>> from pslc.syntax.parse import parse
        >>> model, diags = resolve(parse("1: Knows(A, B) >> Knows(B, A) ^2"))
        >>> [p.name for p in model.predicates], diags
        (['KNOWS'], [])
    """
    with gc_paused():  # the model is a large acyclic structure
        return _Resolver(program, schema).run()
