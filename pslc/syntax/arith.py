"""Skeletons -> AST for arithmetic rules: sums, coefficients and filters."""

from __future__ import annotations

from pslc.source import Span
from pslc.syntax import ast
from pslc.syntax.builder import Failure, RuleBuilder
from pslc.syntax.makers import (
    mk_arithmeticrule,
    mk_binarycoefficient,
    mk_cardinality,
    mk_filter,
    mk_filterand,
    mk_filternot,
    mk_filteror,
    mk_minmax,
    mk_number,
    mk_span,
    mk_summand,
)
from pslc.syntax.plans import ATOMIC, has_atom, node_kind
from pslc.syntax.shapes import ATOM_KIND


#: the deepest filter formula read (the AST keeps a filter's `&`/`|` binary, as the
#: reference does, so a chain of N operators nests N deep)
FILTER_DEPTH_MAX = 200


def _depth(node) -> int:
    deepest = 0
    stack = [(node, 1)]
    while stack:
        node, d = stack.pop()
        if type(node) is tuple:
            deepest = max(deepest, d)
            stack.extend((c, d + 1) for c in node[3:])
    return deepest


class Builder(RuleBuilder):
    """Turns rule skeletons into AST rules, raising :class:`~pslc.syntax.builder.Failure`."""

    # -- arithmetic ------------------------------------------------------------
    def arithmetic(self, weight, expr, squared, filters, span, exp_span) -> ast.ArithmeticRule:
        lhs_node, rel, rhs_node = expr[3:]
        lhs = self.linear(lhs_node)
        rhs = self.linear(rhs_node)
        if not any(s.atom is not None for s in lhs + rhs):
            raise Failure("PSL011", "arithmetic rule without an atom", self.span(expr),
                           help="an arithmetic rule compares sums of atoms, such as `A(X) + B(X) <= 1`")
        built = tuple(self.filter(f) for f in filters)
        return mk_arithmeticrule(weight, lhs, self.value(rel), rhs, squared, built, span, exp_span)

    def linear(self, node) -> tuple[ast.Summand, ...]:
        flat: list[tuple[int, object, int, int]] = []
        self._flatten_sum(node, 1, flat, [0], 0, 1)
        out: list[ast.Summand] = []
        pending: list[tuple[int, object, Span]] = []
        pending_group = 0
        # an atom term divided by a coefficient: PSL.g4's divisor is a whole coefficient
        # expression, so the coefficients after it belong to it: `A / 2 + 1` is `A / 3`
        open_: list | None = None  # [coefficient, atom, span, divisor, group]

        def close() -> None:
            nonlocal open_
            if open_ is not None:
                coef, atom, tspan, divisor, _ = open_
                out.append(mk_summand(mk_binarycoefficient("/", coef, divisor, tspan), atom, tspan))
                open_ = None

        for sign, term, group, gsign in flat:
            coef, atom, prefixed, tspan, divisor = self.product(term)
            if atom is None:
                if open_ is not None and open_[4] == group:
                    d = open_[3]
                    open_[3] = mk_binarycoefficient("+" if sign == gsign else "-", d, coef,
                                                     mk_span(d.span.start, coef.span.end))
                    open_[2] = mk_span(open_[2].start, tspan.end)
                    continue
                close()
                if pending and group != pending_group:
                    for s, c, sp in pending:
                        out.append(mk_summand(c if s > 0 else _negate(c), None, sp))
                    pending = []
                pending.append((sign, coef, tspan))
                pending_group = group
                continue
            close()
            signed = coef if sign > 0 else _negate(coef)
            if prefixed and pending and pending_group == group:
                # PSL.g4's greedy coefficient: `1 + 2 * A` is `(1 + 2) * A` (but a
                # parenthesised sum is an operand of its own: `1 + (2 * A)` is `1 + 2 * A`)
                acc = None
                for s, c, _ in pending:
                    c = c if s > 0 else _negate(c)
                    acc = c if acc is None else mk_binarycoefficient("+", acc, c, mk_span(acc.span.start, c.span.end))
                signed = mk_binarycoefficient("+", acc, signed, mk_span(acc.span.start, signed.span.end))
                tspan = mk_span(pending[0][2].start, tspan.end)
                pending = []
            for s, c, sp in pending:
                out.append(mk_summand(c if s > 0 else _negate(c), None, sp))
            pending = []
            if divisor is not None:
                open_ = [signed, atom, tspan, divisor, group]
            else:
                out.append(mk_summand(signed, atom, tspan))
        close()
        for s, c, sp in pending:
            out.append(mk_summand(c if s > 0 else _negate(c), None, sp))
        return tuple(out)

    def _flatten_sum(self, node, sign: int, out: list, groups: list, group: int, gsign: int) -> None:
        stack = [(node, sign, group, gsign)]  # iterative, left to right: a sum may be long
        while stack:
            node, sign, group, gsign = stack.pop()
            kind = node_kind(node)
            if kind in ("plus", "minus"):
                stack.append((node[5], sign if kind == "plus" else -sign, group, gsign))
                stack.append((node[3], sign, group, gsign))
            elif kind == "paren" and node_kind(node[3]) == "paren":
                # `((...))`: each level whose content has atoms is a group of its own (as one
                # level at a time would give), found without rescanning the content per level
                inner, levels = node, 0
                while node_kind(inner[3]) == "paren":
                    inner, levels = inner[3], levels + 1
                if not has_atom(inner[3]):
                    out.append((sign, node, group, gsign))
                    continue
                groups[0] += levels
                stack.append((inner, sign, groups[0], sign))
            elif kind == "paren" and has_atom(node[3]) and node_kind(node[3]) not in ATOMIC:
                # `( linear expression )` as an operand: its own group for the greedy rules
                groups[0] += 1
                stack.append((node[3], sign, groups[0], sign))
            else:
                out.append((sign, node, group, gsign))

    def product(self, node):
        """(coefficient, atom | None, coefficient written before the atom?, span, divisor):
        ``coefficient * atom / divisor`` (``divisor`` is ``None`` without a division)."""
        kind = node_kind(node)
        span = self.span(node)
        if kind in ("times", "divide"):
            chain = []
            base = node
            while node_kind(base) in ("times", "divide"):
                chain.append(("*" if base[0] == "times" else "/", base[5]))
                base = base[3]
            chain.reverse()
            items = [base] + [r for _, r in chain]
            with_atom = [i for i, x in enumerate(items) if has_atom(x)]
            if not with_atom:
                return self.coefficient(node), None, False, span, None
            k = with_atom[0]
            if k == 0:
                coef, atom, prefixed, _, divisor = self.product(base)
                if divisor is not None:  # pragma: no cover - a product is never an operand here
                    raise Failure("PSL011", "invalid term", span)
            else:
                op, right = chain[k - 1]
                lc = self.coefficient(base)
                for o, r in chain[:k - 1]:
                    lc = mk_binarycoefficient(o, lc, self.coefficient(r),
                                               mk_span(lc.span.start, self.span(r).end))
                if op == "/" and not (node_kind(right) or "").startswith("coef_"):
                    raise Failure("PSL011", "division by an atom", self.span(right),
                                   help="only coefficients can divide: `A(X) / 2`")
                rc, atom, _, _, divisor = self.product(right)
                if atom is None or divisor is not None:  # pragma: no cover - defensive
                    raise Failure("PSL011", "invalid term", self.span(right))
                prefixed = True
                cspan = mk_span(span.start, self.span(right).end)
                if op == "*" and isinstance(rc, ast.Number) and rc.value == 1.0 and rc.span.start == rc.span.end:
                    coef = lc
                else:
                    coef = mk_binarycoefficient(op, lc, rc, cspan)
            rest = chain[k:]
            if not rest:
                return coef, atom, prefixed, span, None
            op, right = rest[0]
            if op != "/":
                raise Failure("PSL011", "coefficient after an atom", self.span(right),
                               help="write the coefficient first: `2 * A(X)` (or divide: `A(X) / 2`)")
            for o, r in rest:
                if has_atom(r):
                    if o == "/":
                        raise Failure("PSL011", "division by an atom", self.span(r),
                                       help="only coefficients can divide: `A(X) / 2`")
                    raise Failure("PSL011", "coefficient after an atom", self.span(r),
                                   help="write the coefficient first: `2 * A(X)` (or divide: `A(X) / 2`)")
            divisor = self.coefficient(right)
            for o, r in rest[1:]:
                divisor = mk_binarycoefficient(o, divisor, self.coefficient(r),
                                                mk_span(divisor.span.start, self.span(r).end))
            return coef, atom, prefixed, span, divisor
        if kind and kind.startswith("coef_"):
            kids = node[3:]
            atom_node = kids[-1]
            head_span = mk_span(span.start, self.span(atom_node).start)
            if kind == "coef_number":
                coef = self.number(kids[0])
            elif kind == "coef_negative":
                coef = self.number(kids[1], negative=kids[0])
            elif kind == "coef_cardinality":
                coef = mk_cardinality(self.value(kids[1]),
                                       mk_span(self.span(kids[0]).start, self.span(kids[2]).end))
            elif kind == "coef_min_max":
                coef = mk_minmax(self.value(kids[0]), self.coefficient(kids[1]),
                                  self.coefficient(kids[2]), head_span)
            else:  # coef_paren
                coef = self.coefficient(kids[0])
            atom = self.operand_atom(atom_node)
            return coef, atom, True, span, None
        if kind in ("atom", "special_atom", "paren") and has_atom(node):
            return (mk_number(1.0, "1", mk_span(span.start, span.start)), self.operand_atom(node), False,
                    span, None)
        if kind == "negation":
            raise Failure("PSL011", "negation in an arithmetic rule", span,
                           help="use `1 - A(X)` for the complement of an atom in arithmetic")
        return self.coefficient(node), None, False, span, None

    def operand_atom(self, node) -> ast.AnyAtom:
        while node_kind(node) == "paren":
            node = node[3]
        kind = node_kind(node)
        if kind == ATOM_KIND:
            return self.atom(node, allow_sum=True)
        if kind == "special_atom":
            return self.special(node)
        raise Failure("PSL011", "expected an atom", self.span(node),
                       help="a term of a sum is `coefficient * Atom(...)` or a coefficient")

    def number(self, pos: int, negative: int | None = None) -> ast.Number:
        text = self.value(pos)
        end = self.span(pos).end
        start = self.span(negative).start if negative is not None else self.span(pos).start
        value = float(text)
        if negative is not None:
            value, text = -value, "-" + text
        return mk_number(value, text, mk_span(start, end))

    def coefficient(self, node) -> ast.Coefficient:
        kind = node_kind(node)
        span = self.span(node)
        if kind in ("number", "negative_number"):
            if kind == "number":
                return self.number(node[3])
            return self.number(node[4], negative=node[3])
        if kind == "cardinality":
            return mk_cardinality(self.value(node[4]), span)
        if kind == "min_max":
            kids = node[3:]
            return mk_minmax(self.value(kids[0]), self.coefficient(kids[1]),
                              self.coefficient(kids[2]), span)
        if kind == "paren":
            return self.coefficient(node[3])
        if kind in ("plus", "minus", "times", "divide"):
            op = {"plus": "+", "minus": "-", "times": "*", "divide": "/"}[kind]
            return mk_binarycoefficient(op, self.coefficient(node[3]), self.coefficient(node[5]), span)
        if kind in ("atom", "special_atom"):
            raise Failure("PSL011", "atom where a coefficient is expected", span,
                           help="coefficients are numbers, `|X|`, `@Max[a, b]`, `@Min[a, b]`")
        raise Failure("PSL011", "invalid arithmetic expression", span,
                       help="an arithmetic rule is a linear sum: `2 * A(X) + B(X) <= 1`")

    # -- filters ----------------------------------------------------------------
    def filter(self, node) -> ast.Filter:
        var = node[3]
        if _depth(node[4]) > FILTER_DEPTH_MAX:
            raise Failure("PSL018", f"filter nested deeper than {FILTER_DEPTH_MAX} levels", self.span(node),
                          help="a filter is a short formula; observe the combined condition as one "
                               "predicate and filter on it")
        formula = self.filter_formula(node[4])
        return mk_filter(self.value(var), self.span(var), formula, self.span(node))

    def filter_formula(self, node) -> ast.FilterFormula:
        kind = node_kind(node)
        span = self.span(node)
        if kind == "and_":
            return mk_filterand((self.filter_formula(node[3]), self.filter_formula(node[5])), span)
        if kind == "or_":
            return mk_filteror((self.filter_formula(node[3]), self.filter_formula(node[5])), span)
        if kind == "negation":
            inner = node[4]
            while node_kind(inner) == "paren":
                inner = inner[3]
            if node_kind(inner) in ("and_", "or_"):
                raise Failure("PSL010", "negation of a compound formula", span,
                               help="negate single atoms in a filter: `~(A & B)` is `~A | ~B`")
            return mk_filternot(self.filter_formula(node[4]), span)
        if kind == "paren":
            return self.filter_formula(node[3])
        if kind == ATOM_KIND:
            return self.atom(node, allow_sum=False)
        if kind == "special_atom":
            return self.special(node)
        raise Failure("PSL011", "invalid filter", span,
                       help="a filter is a formula of atoms with `&`, `|` and `~`: `{X: Cat(X) & ~Old(X)}`")



def _negate(c: ast.Coefficient) -> ast.Coefficient:
    if isinstance(c, ast.Number):
        text = c.text[1:] if c.text.startswith("-") else "-" + c.text
        return mk_number(-c.value, text, c.span)
    return mk_binarycoefficient("*", mk_number(-1.0, "-1", c.span), c, c.span)
