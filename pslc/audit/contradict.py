"""PSL301: contradicting rules, by clause subsumption up to renaming variables."""

from __future__ import annotations

import itertools
from dataclasses import dataclass

from pslc.audit.common import Term, _line, _rules, _term, _weight_text
from pslc.diagnostics import Diagnostic, Label
from pslc.model import ir
from pslc.source import Span
from pslc.syntax import ast
from pslc.syntax.unparse import literal_text


# ---------------------------------------------------------- PSL301 clauses ----
@dataclass(frozen=True)
class _Lit:
    pred: int
    special: str
    args: tuple[Term, ...]
    positive: bool  # polarity in the clause (the rule holds iff some literal is true)
    head: bool
    span: Span


def _clause(model: ir.Model, rule: ir.LogicalRule, tag: str) -> list[_Lit]:
    head_keys = set()
    for lit in rule.node.head:
        a = lit.atom
        if isinstance(a, ast.Atom):
            key = (a.predicate.upper(), tuple(("c", t.value) if isinstance(t, ast.Constant) else ("v", t.name)
                                              for t in a.args))
            head_keys.add((key, not lit.negated))
    out = []
    for atoms, positive in ((rule.positive, False), (rule.negative, True)):
        for a in atoms:
            name = model.predicates[a.predicate].name if not a.is_special else ""
            plain = tuple(_term(rule, x) for x in a.args)
            is_head = not a.is_special and ((name, plain), positive) in head_keys
            out.append(_Lit(a.predicate, a.special, tuple(_term(rule, x, tag) for x in a.args), positive,
                            is_head, a.span))
    return out


def _match_lit(la: _Lit, lb: _Lit, sigma: dict, flip: bool = False) -> dict | None:
    if la.pred != lb.pred or la.special != lb.special or len(la.args) != len(lb.args):
        return None
    if (la.positive != lb.positive) != flip:
        return None
    orders = [lb.args]
    if la.special in ("==", "!="):
        orders.append(lb.args[::-1])
    for targs in orders:
        s = dict(sigma)
        ok = True
        for ta, tb in zip(la.args, targs):
            if ta[0] == "c":
                ok = tb == ta
            elif ta in s:
                ok = s[ta] == tb
            else:
                s[ta] = tb
            if not ok:
                break
        if ok:
            return s
    return None


def _subsumes(lits_a: list[_Lit], lits_b: list[_Lit], sigma: dict) -> dict | None:
    """A substitution (extending ``sigma``) mapping every literal of A onto one of B."""
    if not lits_a:
        return sigma
    first, rest = lits_a[0], lits_a[1:]
    for lb in lits_b:
        s = _match_lit(first, lb, sigma)
        if s is not None:
            r = _subsumes(rest, lits_b, s)
            if r is not None:
                return r
    return None


def contradicting_rules(model: ir.Model) -> list[Diagnostic]:
    """PSL301: ``A >> H`` and ``A & B >> ~H`` (same or subsumed body, opposite heads)."""
    rules = [r for r in _rules(model) if isinstance(r, ir.LogicalRule)]
    clauses = {r.index: _clause(model, r, f"@{r.index}") for r in rules}
    found: dict[tuple[int, int], tuple] = {}
    for ra, rb in itertools.permutations(rules, 2):
        if ra.is_hard and rb.is_hard:
            continue  # hard pairs: PSL302/PSL303 decide them with an LP
        ca, cb = clauses[ra.index], clauses[rb.index]
        for ha in (l for l in ca if l.head):
            for hb in (l for l in cb if l.head):
                sigma = _match_lit(ha, hb, {}, flip=True)
                if sigma is None:
                    continue
                rest_a = [l for l in ca if l is not ha]
                rest_b = [l for l in cb if l is not hb]
                if not rest_a and rest_b:
                    continue  # a prior (one literal) is meant to be overridden by evidence
                if _subsumes(rest_a, rest_b, sigma) is not None:
                    found[(ra.index, rb.index)] = (ha, hb)
    out = []
    done = set()
    by_index = {r.index: r for r in rules}
    for (ia, ib), (ha, hb) in sorted(found.items(), key=lambda kv: (max(kv[0]), min(kv[0]))):
        pair = frozenset((ia, ib))
        if pair in done:
            continue
        done.add(pair)
        same = (ib, ia) in found
        a, b = by_index[ia], by_index[ib]  # b's body holds whenever... a's body is part of b's
        if same and _line(model, a.span) > _line(model, b.span):
            a, b, ha, hb = b, a, found[(ib, ia)][0], found[(ib, ia)][1]
        out.append(_contradiction(model, a, b, hb, same))
    return out


def _contradiction(model: ir.Model, a: ir.LogicalRule, b: ir.LogicalRule, hb: _Lit, same: bool) -> Diagnostic:
    """``a``'s body is ``b``'s or part of it; ``hb`` is ``b``'s head literal."""
    la, lb = _line(model, a.span), _line(model, b.span)
    atom = next((lit.atom for lit in b.node.head if lit.atom.span == hb.span), None)
    atom_s = f"`{literal_text(ast.Literal(atom, 0, atom.span))}`" if atom is not None else "the head atom"
    b_raises = hb.positive
    up, down = (b, a) if b_raises else (a, b)
    cond = " & ".join(literal_text(lit) for lit in b.node.body) or "always"
    when = "whenever" if cond != "always" else ""
    body_word = "the same body" if same else f"the body of line {lb} includes that of line {la}"
    la, lb = sorted((la, lb))
    message = (f"rules on lines {la} and {lb} push {atom_s} in opposite directions {when} `{cond}` holds"
               if when else f"rules on lines {la} and {lb} push {atom_s} in opposite directions")
    notes = [f"line {_line(model, up.span)} ({_weight_text(up)}) raises it; line {_line(model, down.span)} "
             f"({_weight_text(down)}) lowers it; {body_word}"]
    if up.is_hard or down.is_hard:
        hard, soft = (up, down) if up.is_hard else (down, up)
        notes.append(f"the hard rule on line {_line(model, hard.span)} always wins: the rule on line "
                     f"{_line(model, soft.span)} is violated wherever both ground")
    elif up.squared and down.squared:
        wu, wd = up.weight, down.weight
        if wu + wd > 0:
            notes.append(f"with `{cond}` true and no other rule acting, the optimum is "
                         f"{wu:g} / ({wu:g} + {wd:g}) = {wu / (wu + wd):.3g}")
    elif not up.squared and not down.squared and up.weight != down.weight:
        win = up if up.weight > down.weight else down
        notes.append(f"both are linear: the heavier rule (line {_line(model, win.span)}) wins outright")
    return Diagnostic("PSL301", message, source=model.source, span=b.span, label="",
                      labels=(Label(a.span, f"opposite head ({_weight_text(a)})"),), notes=tuple(notes),
                      help="make the bodies exclusive (add the negation of the extra condition to the "
                           "shorter rule), or keep only the rule you mean")
