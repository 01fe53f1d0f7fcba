"""Checks on the rules alone (no data): PSL301-PSL305.

* PSL301 contradicting rules: clause subsumption up to renaming variables (:mod:`pslc.audit.contradict`).
* PSL302/PSL303 hard rules that cannot hold together: the smallest grounding in which
  two hard rules share atoms (a most general unifier of one or more atom pairs), decided
  with an LP over that prototype, first with every atom free, then with the observed
  atoms true.
* PSL304 target atoms that no rule can push up (or down), per constant pattern such as
  ``ISTYPE(_, 'tr_signal', _)``.
* PSL305 rules that can never ground (always-false comparisons, disjoint domains).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import numpy as np

from pslc.audit.common import Term, _closed, _line, _rules, _term
from pslc.audit.contradict import contradicting_rules
from pslc.diagnostics import Diagnostic, Label
from pslc.model import ir
from pslc.source import Span
from pslc.syntax.unparse import constant_text

__all__ = ["contradicting_rules", "hard_conflicts", "never_grounding", "symbolic_diagnostics", "unpushed_targets"]



# ------------------------------------------------------ PSL302/PSL303 LP -------
class _UF:
    def __init__(self):
        self.parent: dict = {}

    def copy(self) -> _UF:
        u = _UF()
        u.parent = dict(self.parent)
        return u

    def find(self, t):
        p = self.parent
        while p.get(t, t) != t:
            t = p[t]
        return t

    def union(self, a, b) -> bool:
        ra, rb = self.find(a), self.find(b)
        if ra == rb:
            return True
        if ra[0] == "c" and rb[0] == "c":
            return False
        if rb[0] == "c":
            ra, rb = rb, ra
        self.parent[rb] = ra  # constants (and the first rule's names) become representatives
        return True


@dataclass
class _Part:
    """An atom occurrence of a hard rule in a prototype grounding."""

    rule: ir.Rule
    atom: ir.RAtom
    tag: str

    @property
    def args(self) -> tuple[Term, ...]:
        return tuple(_term(self.rule, a, self.tag) for a in self.atom.args)


def _unify(uf: _UF, a: _Part, b: _Part) -> bool:
    if a.atom.predicate != b.atom.predicate or a.atom.is_special or b.atom.is_special:
        return False
    for ta, tb in zip(a.args, b.args):
        if ta[0] == "s" or tb[0] == "s":
            continue  # a summation position: the other atom is one element of the sum
        if not uf.union(ta, tb):
            return False
    return True


def _supported(rule: ir.Rule) -> bool:
    if isinstance(rule, ir.LogicalRule):
        return True
    return rule.constant_value is not None and not rule.filters and all(t.value is not None for t in rule.terms)


def _special_truth(uf: _UF, atom: ir.RAtom, rule: ir.Rule, tag: str) -> bool | None:
    l, r = (uf.find(_term(rule, a, tag)) for a in atom.args)
    if l[0] == "c" and r[0] == "c":
        if atom.special == "==":
            return l[1] == r[1]
        if atom.special == "!=":
            return l[1] != r[1]
        return l[1] < r[1]
    if l == r:
        return atom.special == "=="
    return True if atom.special in ("!=", "%") else None


@dataclass
class _Instance:
    rows: list  # (coef dict key->a, sense "<=" or "=", rhs, rule)
    keys: list  # atom keys in order
    rest: int  # number of summation rest variables
    fixed: dict = field(default_factory=dict)


def _key(uf: _UF, part: _Part) -> tuple:
    return (part.atom.predicate, tuple(uf.find(t) for t in part.args))


def _element_key(uf: _UF, sum_part: _Part, other: _Part, k: int) -> tuple:
    args = []
    for pos, (ta, tb) in enumerate(zip(sum_part.args, other.args)):
        if ta[0] == "s" and tb[0] == "s":
            args.append(("v", f"_{k}_{pos}"))
        elif ta[0] == "s":
            args.append(uf.find(tb))
        else:
            args.append(uf.find(ta))
    return (sum_part.atom.predicate, tuple(args))


def _build(rules: list[tuple[ir.Rule, str]], uf: _UF, pairings: list[tuple[_Part, _Part]]) -> _Instance | None:
    """The prototype grounding's constraints; ``None`` when a rule cannot ground this way."""
    uf = uf.copy()
    for rule, tag in rules:  # `==` in the grounding query: the two terms are the same constant
        atoms = rule.positive if isinstance(rule, ir.LogicalRule) else [t.atom for t in rule.terms]
        for a in atoms:
            if a.special == "==":
                if not uf.union(*(_term(rule, x, tag) for x in a.args)):
                    return None
    rows, keys, index = [], [], {}
    rest = 0

    def var(key):
        if key not in index:
            index[key] = len(keys)
            keys.append(key)
        return ("x", index[key])

    for rule, tag in rules:
        coef: dict = {}
        if isinstance(rule, ir.LogicalRule):
            satisfied = False
            n_pos = 0
            signs: dict = {}
            for sign, atoms in ((1.0, rule.positive), (-1.0, rule.negative)):
                for a in atoms:
                    if a.is_special:
                        truth = _special_truth(uf, a, rule, tag)
                        if sign > 0 and truth is False:
                            return None
                        if sign < 0 and truth is True:
                            satisfied = True
                        continue
                    if sign > 0:
                        n_pos += 1
                    v = var(_key(uf, _Part(rule, a, tag)))
                    coef[v] = coef.get(v, 0.0) + sign
                    signs.setdefault(v, set()).add(sign)
            if satisfied or any(len(sg) > 1 for sg in signs.values()):
                continue  # a true comparison, or the same atom on both sides (a tautology)
            rows.append((coef, "<=", n_pos - 1.0, rule))
        else:
            for t in rule.terms:
                a = t.atom
                if a.is_special:
                    if _special_truth(uf, a, rule, tag) is False:
                        return None
                    continue
                part = _Part(rule, a, tag)
                if any(x.kind == ir.ArgKind.SUM for x in a.args):
                    elems = set()
                    for k, (p, q) in enumerate(pairings):
                        if p.atom is a and p.tag == tag:
                            elems.add(_element_key(uf, p, q, k))
                        elif q.atom is a and q.tag == tag:
                            elems.add(_element_key(uf, q, p, k))
                    for e in elems:
                        v = var(e)
                        coef[v] = coef.get(v, 0.0) + t.value
                    r = ("r", rest)
                    rest += 1
                    coef[r] = t.value
                else:
                    v = var(_key(uf, part))
                    coef[v] = coef.get(v, 0.0) + t.value
            c = rule.constant_value
            if rule.comparator == ">=":
                rows.append(({k: -a for k, a in coef.items()}, "<=", -c, rule))
            else:
                rows.append((coef, "=" if rule.comparator == "=" else "<=", c, rule))
    return _Instance(rows, keys, rest)


def _lp_feasible(inst: _Instance, fixed: dict[int, float]) -> bool:
    from scipy.optimize import linprog

    n, k = len(inst.keys), inst.rest
    size = n + k
    if size == 0:
        return all((rhs >= 0 if sense == "<=" else rhs == 0) for _, sense, rhs, _ in inst.rows)

    def col(v):
        return v[1] if v[0] == "x" else n + v[1]

    A_ub, b_ub, A_eq, b_eq = [], [], [], []
    for coef, sense, rhs, _ in inst.rows:
        row = np.zeros(size)
        for v, a in coef.items():
            row[col(v)] += a
        (A_eq if sense == "=" else A_ub).append(row)
        (b_eq if sense == "=" else b_ub).append(rhs)
    bounds = [(fixed[i], fixed[i]) if i in fixed else (0.0, 1.0) for i in range(n)] + [(0.0, None)] * k
    res = linprog(np.zeros(size), A_ub=np.array(A_ub) if A_ub else None, b_ub=b_ub or None,
                  A_eq=np.array(A_eq) if A_eq else None, b_eq=b_eq or None, bounds=bounds, method="highs")
    return res.status != 2


def _observed_values(inst: _Instance, closed: dict[int, bool]) -> dict[int, float]:
    """Observed atoms at their most demanding value: 1 in a body (P), 0 in a head (N)."""
    want: dict[int, set] = {}
    for coef, sense, _, rule in inst.rows:
        if not isinstance(rule, ir.LogicalRule):
            continue
        for v, a in coef.items():
            if v[0] == "x" and closed.get(inst.keys[v[1]][0], False):
                want.setdefault(v[1], set()).add(1.0 if a > 0 else 0.0)
    return {i: next(iter(vals)) for i, vals in want.items() if len(vals) == 1}


class _Names:
    """Display names for the representatives of a prototype grounding."""

    def __init__(self):
        self.names: dict = {}
        self.used: set = set()

    def __call__(self, t: Term) -> str:
        if t[0] == "c":
            return constant_text(t[1])
        if t not in self.names:
            base = t[1].split("@")[0]
            if base.startswith("_"):
                base = "C"
            name = base
            while name in self.used:
                name += "'"
            self.used.add(name)
            self.names[t] = name
        return self.names[t]


def _atom_text(model: ir.Model, key: tuple, names: _Names) -> str:
    return f"{model.predicates[key[0]].name}({', '.join(names(t) for t in key[1])})"


def _row_text(model: ir.Model, inst: _Instance, coef: dict, sense: str, rhs: float, names: _Names) -> str:
    items = [(a, v) for v, a in coef.items() if a != 0]
    if sense == "<=" and items and all(a < 0 for a, _ in items):
        items, rhs, sense = [(-a, v) for a, v in items], -rhs, ">="
    parts = []
    for k, (a, v) in enumerate(items):
        name = _atom_text(model, inst.keys[v[1]], names) if v[0] == "x" else "(the other terms of the sum)"
        term = name if abs(a) == 1 else f"{abs(a):g} {name}"
        parts.append((("-" if a < 0 else "") if k == 0 else ("- " if a < 0 else "+ ")) + term)
    return f"{' '.join(parts) or '0'} {sense} {rhs + 0.0:g}"


def _prototype_pairs(r1: ir.Rule, r2: ir.Rule):
    """Unifiers of the atoms of two hard rules: each single atom pair, and its greedy extension."""
    p1 = [_Part(r1, a, "@1") for a in _rule_atoms(r1) if not a.is_special]
    p2 = [_Part(r2, a, "@2") for a in _rule_atoms(r2) if not a.is_special]
    pairs = [(a, b) for a in p1 for b in p2 if a.atom.predicate == b.atom.predicate]
    seen = set()
    for i, (a, b) in enumerate(pairs):
        uf = _UF()
        if not _unify(uf, a, b):
            continue
        chosen = [(a, b)]
        yield uf, list(chosen)
        ext = uf.copy()
        for j, (c, d) in enumerate(pairs):
            if j == i:
                continue
            trial = ext.copy()
            if _unify(trial, c, d):
                ext = trial
                chosen.append((c, d))
        key = tuple(sorted((id(c.atom), id(d.atom)) for c, d in chosen))
        if len(chosen) > 1 and key not in seen:
            seen.add(key)
            yield ext, chosen


def _rule_atoms(rule: ir.Rule) -> list[ir.RAtom]:
    if isinstance(rule, ir.LogicalRule):
        return list(rule.positive) + list(rule.negative)
    return [t.atom for t in rule.terms]


def hard_conflicts(model: ir.Model) -> list[Diagnostic]:
    """PSL302 (never hold together) and PSL303 (conflict when observed atoms are true)."""
    closed = _closed(model)
    hard = [r for r in _rules(model) if r.is_hard and _supported(r)]
    out = []
    for r in hard:  # one hard arithmetic rule alone, with every atom free
        if isinstance(r, ir.ArithmeticRule):
            inst = _build([(r, "@1")], _UF(), [])
            if inst is not None and not _lp_feasible(inst, {}):
                out.append(Diagnostic(
                    "PSL302", f"hard rule on line {_line(model, r.span)} can never hold: no values in "
                              "[0, 1] satisfy it", source=model.source, span=r.span,
                    label="infeasible for every grounding",
                    help="check the constant and the coefficients; every atom is between 0 and 1"))
    for r1, r2 in itertools.combinations(hard, 2):
        best = None
        for uf, pairings in _prototype_pairs(r1, r2):
            inst = _build([(r1, "@1"), (r2, "@2")], uf, pairings)
            if inst is None or len(inst.rows) < 2:
                continue
            if not _lp_feasible(inst, {}):
                best = ("PSL302", inst, {})
                break
            fixed = _observed_values(inst, closed)
            if fixed and best is None and not _lp_feasible(inst, fixed):
                best = ("PSL303", inst, fixed)
        if best is not None:
            out.append(_hard_diag(model, [r1, r2], *best))
    out += _cluster_conflicts(model, hard)
    return out


def _uf_from(pairings: list[tuple[_Part, _Part]]) -> _UF | None:
    uf = _UF()
    for a, b in pairings:
        if not _unify(uf, a, b):
            return None
    return uf


def _cluster_conflicts(model: ir.Model, hard: list[ir.Rule]) -> list[Diagnostic]:
    """Three or more hard rules around one hub (typically a sum-to-one and several rules
    that each fix one of its atoms): grown greedily, checked, shrunk to a minimal set."""
    out, reported = [], set()
    for hub in hard:
        members = [(hub, "@0")]
        parts = [_Part(hub, a, "@0") for a in _rule_atoms(hub) if not a.is_special]
        pairings: list[tuple[_Part, _Part]] = []
        uf = _UF()
        for k, q in enumerate((r for r in hard if r is not hub), start=1):
            tag = f"@{k}"
            qparts = [_Part(q, a, tag) for a in _rule_atoms(q) if not a.is_special]
            joined = False
            for cp in parts:
                for qp in qparts:
                    trial = uf.copy()
                    if cp.atom.predicate == qp.atom.predicate and _unify(trial, cp, qp):
                        uf, joined = trial, True
                        pairings.append((cp, qp))
                        break
                if joined:
                    break
            if joined:
                members.append((q, tag))
                parts += qparts
        if len(members) < 3:
            continue

        def infeasible(sub):
            tags = {t for _, t in sub}
            pp = [(a, b) for a, b in pairings if a.tag in tags and b.tag in tags]
            u = _uf_from(pp)
            inst = _build(sub, u, pp) if u is not None else None
            return inst if inst is not None and len(inst.rows) == len(sub) and not _lp_feasible(inst, {}) \
                else None

        if infeasible(members) is None:
            continue
        keep = list(members)
        for m in members:
            trial = [x for x in keep if x is not m]
            if len(trial) >= 2 and infeasible(trial) is not None:
                keep = trial
        key = frozenset(r.index for r, _ in keep)
        if len(keep) < 3 or key in reported:
            continue
        reported.add(key)
        out.append(_hard_diag(model, [r for r, _ in keep], "PSL302", infeasible(keep), {}))
    return out


def _and(items: list[str]) -> str:
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " and " + items[-1]


def _hard_diag(model: ir.Model, rules: list[ir.Rule], code: str, inst: _Instance, fixed: dict) -> Diagnostic:
    names = _Names()
    rules = sorted(rules, key=lambda r: r.span.start)
    lines = [str(_line(model, r.span)) for r in rules]
    rows = [f"line {_line(model, rule.span)}: {_row_text(model, inst, coef, sense, rhs, names)}"
            for coef, sense, rhs, rule in sorted(inst.rows, key=lambda row: row[3].span.start)]
    per_rule = [{_atom_text(model, inst.keys[v[1]], names) for coef, _, _, rule in inst.rows
                 if rule is r for v in coef if v[0] == "x"} for r in rules]
    counts: dict[str, int] = {}
    for atoms in per_rule:
        for a in atoms:
            counts[a] = counts.get(a, 0) + 1
    shared = sorted(a for a, c in counts.items() if c > 1)
    share = f" on `{'`, `'.join(shared)}`" if shared else ""
    if code == "PSL302":
        message = f"hard rules on lines {_and(lines)} can never hold together{share}"
        notes = [f"whenever they ground{share}, their constraints read:"] + rows
        notes.append("no values in [0, 1] satisfy them all, whatever the data")
        help = "remove or weaken one of these rules (give it a weight)"
    else:
        true = [_atom_text(model, inst.keys[i], names) for i, v in sorted(fixed.items()) if v == 1.0]
        false = [_atom_text(model, inst.keys[i], names) for i, v in sorted(fixed.items()) if v == 0.0]
        cond = []
        if true:
            cond.append(f"`{'` and `'.join(true)}` {'is' if len(true) == 1 else 'are'} observed true")
        if false:
            cond.append(f"`{'` and `'.join(false)}` {'is' if len(false) == 1 else 'are'} observed false")
        message = f"hard rules on lines {_and(lines)} cannot both hold when {' and '.join(cond)}"
        notes = ["with those observations their constraints read:"] + rows
        help = ("`pslc audit --data DATA` names the constants where the data does this; exclude the "
                "case in one rule's body, or make one of the rules weighted")
    last = rules[-1]
    labels = tuple(Label(r.span, f"conflicts with line {_line(model, last.span)}") for r in rules[:-1])
    return Diagnostic(code, message, source=model.source, span=last.span, labels=labels,
                      notes=tuple(notes), help=help)


# ------------------------------------------------------------------ PSL304 ----
@dataclass
class _Use:
    rule: ir.Rule
    atom: ir.RAtom
    up: bool
    down: bool
    constraint: bool  # a hard arithmetic rule
    where: str  # "body", "head", "arithmetic"


def _uses(model: ir.Model) -> dict[int, list[_Use]]:
    out: dict[int, list[_Use]] = {}
    for rule in _rules(model):
        if isinstance(rule, ir.LogicalRule):
            heads = {lit.atom.span for lit in rule.node.head}
            for atoms, up in ((rule.negative, True), (rule.positive, False)):
                for a in atoms:
                    if not a.is_special:
                        out.setdefault(a.predicate, []).append(
                            _Use(rule, a, up, not up, False, "head" if a.span in heads else "body"))
        else:
            for t in rule.terms:
                a = t.atom
                if a.is_special:
                    continue
                if rule.comparator == "=" or t.value is None:
                    up = down = True
                else:
                    up = (t.value > 0) == (rule.comparator == ">=")
                    down = not up
                out.setdefault(a.predicate, []).append(_Use(rule, a, up, down, rule.is_hard, "arithmetic"))
    return out


def _matches(atom: ir.RAtom, pos: int | None, value: str | None) -> bool:
    if pos is None:
        return True
    arg = atom.args[pos]
    return arg.kind != ir.ArgKind.CONST or arg.value == value


def _lines(model: ir.Model, rules) -> str:
    ls = sorted({_line(model, r.span) for r in rules})
    return _and([str(x) for x in ls])


def pattern_text(pred: ir.Predicate, pos: int | None, value: str | None) -> str:
    args = ["_"] * pred.arity
    if pos is None:
        return f"{pred.name}({', '.join(args)})"
    args[pos] = constant_text(value)
    return f"{pred.name}({', '.join(args)})"


def unpushed_targets(model: ir.Model) -> list[Diagnostic]:
    """PSL304: per open predicate and per constant pattern, atoms that no rule raises (or lowers),
    or that only hard arithmetic constraints (a sum-to-one) raise."""
    uses = _uses(model)
    closed = _closed(model)
    out = []
    for pred in model.predicates:
        if closed.get(pred.id, True) or pred.id not in uses:
            continue
        u = uses[pred.id]
        patterns: list[tuple[int | None, str | None]] = [(None, None)]
        for pos in range(pred.arity):
            values = set(pred.domains[pos] or ())
            values |= {a.atom.args[pos].value for a in u if a.atom.args[pos].kind == ir.ArgKind.CONST}
            patterns += [(pos, v) for v in sorted(values)]
        whole = None
        for pos, value in patterns:
            hit = [x for x in u if _matches(x.atom, pos, value)]
            for direction in ("up", "down"):
                movers = [x for x in hit if getattr(x, direction)]
                soft = [x for x in movers if not x.constraint]
                if soft:
                    continue
                if pos is None and not movers and direction == "up":
                    continue  # the linter's PSL210 reports a predicate that nothing raises
                if whole is not None and whole == (direction, bool(movers)):
                    continue  # already said for the whole predicate
                if pos is None:
                    whole = (direction, bool(movers))
                out.append(_unpushed(model, pred, pos, value, direction, hit, movers))
    return out


def _unpushed(model, pred, pos, value, direction, hit: list[_Use], movers: list[_Use]) -> Diagnostic:
    pat = pattern_text(pred, pos, value)
    verb = "raised" if direction == "up" else "lowered"
    other = [x for x in hit if x not in movers]
    exact = [x for x in hit if pos is not None and x.atom.args[pos].kind == ir.ArgKind.CONST]
    anchor = (exact or other or hit or movers)
    span = anchor[0].atom.span if anchor else pred_first_span(model, pred)
    wheres = sorted({x.where for x in other})
    role = {"body": "rule bodies", "head": "negated heads" if direction == "up" else "heads",
            "arithmetic": "arithmetic rules"}
    read = " and ".join(role[w] for w in wheres)
    opp = [x.rule for x in other]
    if movers:
        lines = _lines(model, [x.rule for x in movers])
        cons = "constraint" if len({x.rule.index for x in movers}) == 1 else "constraints"
        message = (f"`{pat}` is never {verb} by a rule: it gets {'mass' if direction == 'up' else 'lowered'} "
                   f"only through the hard {cons} on line {lines}" if direction == "up" else
                   f"`{pat}` is never {verb} by a rule: only the hard {cons} on line {lines} can lower it")
        if other:
            message += f"; otherwise it appears only in {read} (line{'s' if len(set(opp)) > 1 else ''} " \
                       f"{_lines(model, opp)}), which push it {'down' if direction == 'up' else 'up'}"
        labels = tuple(Label(x.rule.span, f"the only rule that can {'raise' if direction == 'up' else 'lower'} it")
                       for x in {x.rule.index: x for x in movers}.values())
        notes = (f"its value is whatever the {cons} leave{'s' if cons == 'constraint' else ''} over once the "
                 f"other atoms are inferred: the evidence never speaks for it directly",)
    else:
        message = f"no rule can {'raise' if direction == 'up' else 'lower'} `{pat}`"
        if other:
            message += f": it appears only in {read} (line{'s' if len(set(opp)) > 1 else ''} {_lines(model, opp)})"
        labels = ()
        notes = (f"MAP inference sets these atoms as {'low' if direction == 'up' else 'high'} as the "
                 f"constraints allow ({'0' if direction == 'up' else '1'} without constraints)",)
    help = (f"add a rule with `{pat}` in its head that says when it holds" if direction == "up" else
            f"add a rule that says when `{pat}` is false (a negated head, or a prior such as `~{pat}`)")
    return Diagnostic("PSL304", message, source=model.source, span=span, label=f"never {verb}",
                      labels=labels, notes=notes, help=help)


def pred_first_span(model: ir.Model, pred: ir.Predicate) -> Span | None:
    for r in model.rules:
        for a in _rule_atoms(r):
            if a.predicate == pred.id:
                return a.span
    return None


# ------------------------------------------------------------------ PSL305 ----
def never_grounding(model: ir.Model) -> list[Diagnostic]:
    """PSL305: comparisons that are always false in the grounding query, disjoint domains."""
    out = []
    for rule in _rules(model):
        query = list(rule.positive) if isinstance(rule, ir.LogicalRule) else [t.atom for t in rule.terms]
        uf = _UF()
        reason = None
        for a in query:
            if a.special == "==":
                l, r = (_term(rule, x) for x in a.args)
                if not uf.union(l, r):
                    reason = (a.span, f"`{_special_text(rule, a)}` is always false")
        for a in query:
            if reason or not a.is_special or a.special == "==":
                continue
            if _special_truth(uf, a, rule, "") is False:
                reason = (a.span, f"`{_special_text(rule, a)}` is always false")
        if reason is None:
            reason = _domain_conflict(model, rule, query, uf)
        if reason is not None:
            span, why = reason
            out.append(Diagnostic(
                "PSL305", f"rule on line {_line(model, rule.span)} can never ground: {why}",
                source=model.source, span=span, label="never true", labels=(),
                help="fix the constant or the variable name; as written the rule has no effect on any data"))
        elif isinstance(rule, ir.LogicalRule):
            for a in rule.negative:
                if a.is_special and _special_truth(uf, a, rule, "") is True and a.args[0] == a.args[1]:
                    out.append(Diagnostic(
                        "PSL305", f"rule on line {_line(model, rule.span)} is always satisfied: "
                                  f"`{_special_text(rule, a)}` is always true", source=model.source,
                        span=a.span, label="always true",
                        help="the rule never contributes; remove it or fix the comparison"))
    return out


def _special_text(rule: ir.Rule, a: ir.RAtom) -> str:
    def t(x):
        return constant_text(x.value) if x.kind == ir.ArgKind.CONST else rule.variables[x.var]
    return f"{t(a.args[0])} {a.special} {t(a.args[1])}"


def _domain_conflict(model: ir.Model, rule: ir.Rule, query: list[ir.RAtom], uf: _UF):
    allowed: dict = {}
    where: dict = {}
    for a in query:
        if a.is_special:
            continue
        pred = model.predicates[a.predicate]
        for pos, x in enumerate(a.args):
            dom = pred.domains[pos] if pos < len(pred.domains) else None
            if dom is None or x.kind == ir.ArgKind.CONST:
                continue
            rep = uf.find(_term(rule, x))
            if rep[0] == "c":
                if rep[1] not in dom:
                    return a.span, (f"`{rule.variables[x.var]}` equals {constant_text(rep[1])}, which is not "
                                    f"in the domain of `{pred.name}` argument `{pred.arg_names[pos]}`")
                continue
            prev = allowed.get(rep)
            allowed[rep] = dom if prev is None else prev & dom
            where.setdefault(rep, []).append((pred, pos, a.span))
            if not allowed[rep]:
                (p0, i0, _), (p1, i1, s1) = where[rep][0], where[rep][-1]
                return s1, (f"`{rule.variables[x.var]}` fills `{p0.name}` argument `{p0.arg_names[i0]}` and "
                            f"`{p1.name}` argument `{p1.arg_names[i1]}`, whose domains share no constant")
    return None


def symbolic_diagnostics(model: ir.Model) -> list[Diagnostic]:
    """Every check that needs only the rules (and their declarations)."""
    return (contradicting_rules(model) + hard_conflicts(model) + unpushed_targets(model)
            + never_grounding(model))
