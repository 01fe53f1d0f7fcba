"""Skeletons -> AST: rules, logical rules, literals and atoms (arithmetic: :mod:`pslc.syntax.arith`)."""

from __future__ import annotations

import re

from pslc.diagnostics import Diagnostic
from pslc.source import SourceFile, Span
from pslc.syntax import ast
from pslc.syntax.lexer import Tokens, lex_spec, unquote
from pslc.syntax.makers import (
    mk_atom,
    mk_const,
    mk_literal,
    mk_logical,
    mk_number,
    mk_span,
    mk_special,
    mk_sumvar,
    mk_var,
)
from pslc.syntax.plans import has_kind, is_compound, node_kind
from pslc.syntax.shapes import ATOM_KIND


class Failure(Exception):
    """A shape error found while building the AST of one rule."""

    def __init__(self, code: str, message: str, span: Span, help: str | None = None,
                 label: str = ""):
        super().__init__(message)
        self.code, self.message, self.span, self.help, self.label = code, message, span, help, label

    def diagnostic(self, source: SourceFile) -> Diagnostic:
        return Diagnostic(self.code, self.message, source=source, span=self.span, help=self.help, label=self.label)



# ------------------------------------------------------------- AST building ----
# An atom with plain arguments is built by a function made for its token types (such as
# `i(i,s,i)`, at most _ATOM_MAX_ARGS arguments): the same objects as Builder.atom's loop,
# with the slots written directly. Token spans never need Span's `end >= start` fix.
_ATOM_MAX_ARGS = 12
_ATOM_MAKERS: dict[str, object] = {}
_MISSING = object()
_ATOM_CODE = re.compile(r"i\([is](?:,[is])*\)")


def _new_atom_maker(code: str):
    """The function ``(V, S, E, t0) -> ast.Atom`` for atoms of token types ``code``, or
    ``None`` when they are built by the generic loop (summation variables, many
    arguments)."""
    fn = None
    n = (len(code) - 2) // 2
    if _ATOM_ENV is not None and n <= _ATOM_MAX_ARGS and _ATOM_CODE.fullmatch(code):
        lines = ["def make(V, S, E, t0):"]
        names = []
        for k in range(n):
            lines.append(f"    t = t0 + {2 + 2 * k}")
            lines.append("    sp = _new(_Span); _ss(sp, S[t]); _se(sp, E[t])")
            if code[2 + 2 * k] == "i":
                lines.append(f"    a{k} = _new(_Var); _vn(a{k}, V[t]); _vs(a{k}, sp)")
            else:
                lines.append(f"    a{k} = _new(_Const); _cv(a{k}, unquote(V[t])); _cs(a{k}, sp)")
            names.append(f"a{k}")
        lines += [
            "    s0 = S[t0]",
            f"    o = _new(_Atom); _ap(o, V[t0]); _aa(o, ({', '.join(names)},))",
            f"    sp = _new(_Span); _ss(sp, s0); _se(sp, E[t0 + {len(code) - 1}]); _as(o, sp)",
            "    sp = _new(_Span); _ss(sp, s0); _se(sp, E[t0]); _an(o, sp)",
            "    return o",
        ]
        env = dict(_ATOM_ENV)
        exec("\n".join(lines) + "\n", env)  # noqa: S102 - generated from the type codes above
        fn = env["make"]
    if len(_ATOM_MAKERS) < 10_000:
        _ATOM_MAKERS[code] = fn
    return fn


def _slot_setter(cls: type, name: str):
    return cls.__dict__[name].__set__


_ATOM_ENV: dict | None = {
    "_new": object.__new__, "unquote": None,  # set below, once unquote is defined
    "_Span": Span, "_ss": _slot_setter(Span, "start"), "_se": _slot_setter(Span, "end"),
    "_Var": ast.Variable, "_vn": _slot_setter(ast.Variable, "name"),
    "_vs": _slot_setter(ast.Variable, "span"),
    "_Const": ast.Constant, "_cv": _slot_setter(ast.Constant, "value"),
    "_cs": _slot_setter(ast.Constant, "span"),
    "_Atom": ast.Atom, "_ap": _slot_setter(ast.Atom, "predicate"),
    "_aa": _slot_setter(ast.Atom, "args"), "_as": _slot_setter(ast.Atom, "span"),
    "_an": _slot_setter(ast.Atom, "name_span"),
} if all("__slots__" in c.__dict__ for c in (Span, ast.Variable, ast.Constant, ast.Atom)) else None


class RuleBuilder:
    """Turns rule skeletons into AST rules, raising :class:`Failure`.

    Positions in a skeleton are shape positions relative to ``base``; ``ks``/``ke``
    give the first/last token index of each shape position.
    """

    def __init__(self, source: SourceFile, toks: Tokens):
        self.source = source
        self.C, self.V, self.S, self.E = toks.code, toks.values, toks.starts, toks.ends
        self.name_of = lex_spec().name_of
        self.base = 0
        self.ks: list[int] | range = range(len(toks))
        self.ke: list[int] | range = self.ks

    # -- positions -------------------------------------------------------------
    def span(self, node) -> Span:
        b = self.base
        if type(node) is int:
            t = self.ks[b + node]
            return mk_span(self.S[t], self.E[t])
        return mk_span(self.S[self.ks[b + node[1]]], self.E[self.ke[b + node[2]]])

    def tok(self, pos: int) -> int:
        return self.ks[self.base + pos]

    def value(self, pos: int) -> str:
        return self.V[self.ks[self.base + pos]]

    def type(self, node) -> str | None:
        if type(node) is int:
            return self.name_of[self.C[self.ks[self.base + node]]]
        return None

    # -- rules ---------------------------------------------------------------
    def planned(self, plan) -> ast.LogicalRule:
        """Build a logical rule from its plan (see :func:`logical_plan`)."""
        weight, body, head, head_first, arrow, exponent, first, last = plan
        b, ks, V, S, E = self.base, self.ks, self.V, self.S, self.E
        w = None
        if weight is not None:
            lo, hi, parts = weight
            text = V[ks[b + parts[0]]] if len(parts) == 1 else "".join(V[ks[b + p]] for p in parts)
            w = mk_number(float(text), text, mk_span(S[ks[b + lo]], E[self.ke[b + hi]]))
        if head_first:
            h = self._planned_literals(head)
            bd = self._planned_literals(body)
        else:
            bd = self._planned_literals(body)
            h = self._planned_literals(head)
        squared = False
        exp_span = None
        if exponent is not None:
            t = ks[b + exponent]
            squared = V[t] == "^2"
            exp_span = mk_span(S[t], E[t])
        return mk_logical(w, bd, h, squared, mk_span(S[ks[b + first]], E[self.ke[b + last]]),
                           V[ks[b + arrow]] if arrow is not None else "", exp_span)

    def _planned_literals(self, plans) -> tuple[ast.Literal, ...]:
        out = []
        b, ks, ke, C, V, S, E = self.base, self.ks, self.ke, self.C, self.V, self.S, self.E
        makers = _ATOM_MAKERS
        for is_atom, x, negations, lo in plans:
            if is_atom:  # self.atom((ATOM_KIND, x, x), False), its common case inline
                t0 = ks[b + x]
                make = makers.get(C[t0:ke[b + x] + 1])
                atom = make(V, S, E, t0) if make is not None else self.atom((ATOM_KIND, x, x), False)
                if negations == 0 and lo == x:
                    out.append(mk_literal(atom, 0, atom.span))
                    continue
            else:
                atom = self.special(x)
            start = S[ks[b + lo]]
            out.append(mk_literal(atom, negations, mk_span(start, atom.span.end)))
        return tuple(out)

    def rule(self, node) -> ast.Rule:
        kind = node[0]
        kids = node[3:]
        if kind == "weighted_rule":
            weight = self.weight(kids[0])
            expr = kids[1]
            rest = kids[2:]
        else:
            weight = None
            expr = kids[0]
            rest = kids[2:]  # kids[1] is the DOT
        squared = False
        exp_span = None
        filters = []
        for k in rest:
            if type(k) is int:
                if self.type(k) == "EXPONENT":
                    squared = self.value(k) == "^2"
                    exp_span = self.span(k)
            elif k[0] == "filter":
                filters.append(k)
        span = self.span(node)
        if node_kind(expr) == "relation":
            return self.arithmetic(weight, expr, squared, filters, span, exp_span)
        if filters:
            raise Failure("PSL014", "filter on a logical rule", self.span(filters[0]),
                           help="filters `{X: ...}` restrict summation variables of arithmetic rules only")
        return self.logical(weight, expr, squared, span, exp_span)

    def weight(self, node) -> ast.Number:
        sn = node[3]
        text = "".join(self.value(t) for t in sn[3:])
        return mk_number(float(text), text, self.span(sn))

    # -- logical ---------------------------------------------------------------
    def logical(self, weight, expr, squared, span, exp_span) -> ast.LogicalRule:
        kind = node_kind(expr)
        if kind == "implies":
            body = self.conjunction(expr[3])
            head = self.disjunction(expr[5])
            arrow = self.value(expr[4])
        elif kind == "implied_by":
            head = self.disjunction(expr[3])
            body = self.conjunction(expr[5])
            arrow = self.value(expr[4])
        else:
            if kind == "and_" and not has_kind(expr, ("or_",)):
                raise Failure("PSL003", "a rule without `>>` must be a disjunction", self.span(expr),
                               help="write an implication `A(X) >> B(X)`, or a clause `~A(X) | B(X)`; "
                                    "a bare conjunction is not a PSL rule")
            body, head, arrow = (), self.disjunction(expr), ""
        return mk_logical(weight, body, head, squared, span, arrow, exp_span)

    def conjunction(self, node) -> tuple[ast.Literal, ...]:
        out: list[ast.Literal] = []
        self._flatten(node, "and_", "or_", out)
        return tuple(out)

    def disjunction(self, node) -> tuple[ast.Literal, ...]:
        out: list[ast.Literal] = []
        self._flatten(node, "or_", "and_", out)
        return tuple(out)

    def _wrong_connective(self, node, kind: str) -> Failure:
        if kind == "or_":
            return Failure("PSL003", "`|` in a rule body", self.span(node),
                           label="the body must be a conjunction",
                           help="split the rule into one rule per alternative, or move the "
                                "alternatives to the head as negated literals")
        return Failure("PSL003", "`&` in a rule head", self.span(node),
                       label="the head must be a disjunction",
                       help="use one rule per head atom: `A >> B & C` means `A >> B` and `A >> C`")

    def _flatten(self, node, joiner: str, wrong: str, out: list) -> None:
        """The literals of a chain of ``joiner`` (``and_`` for a body, ``or_`` for a head),
        left to right and iteratively (any number of literals); ``wrong`` is the other
        connective, an error here."""
        stack = [node]
        while stack:
            node = stack.pop()
            kind = node_kind(node)
            if kind == joiner:
                stack.append(node[5])
                stack.append(node[3])
                continue
            if kind == "paren" and is_compound(node[3]):
                stack.append(node[3])
                continue
            if kind == wrong:
                raise self._wrong_connective(node, kind)
            if kind in ("implies", "implied_by"):
                raise Failure("PSL016", "nested implication", self.span(node),
                              help="a rule has one `>>` (or `<<`)")
            out.append(self.literal(node))

    def literal(self, node) -> ast.Literal:
        if node[0] == ATOM_KIND:  # the common case: a plain atom
            atom = self.atom(node, False)
            return mk_literal(atom, 0, atom.span)
        negations = 0
        start = self.S[self.ks[self.base + node[1]]]
        while True:
            kind = node_kind(node)
            if kind == "negation":
                negations += 1
                node = node[4]
            elif kind == "paren":
                inner = node[3]
                if negations and is_compound(inner):
                    raise Failure("PSL010", "negation of a compound formula", self.span(node),
                                   help="negate single atoms: `~(A & B)` is `~A | ~B`; "
                                        "write the rule with the negated atoms")
                node = inner
            else:
                break
        atom = self.atom_like(node, logical=True)
        end = atom.span.end if negations == 0 else max(atom.span.end, self.span(node).end)
        return mk_literal(atom, negations, mk_span(start, end))

    def atom_like(self, node, logical: bool) -> ast.AnyAtom:
        kind = node_kind(node)
        if kind == ATOM_KIND:
            return self.atom(node, allow_sum=not logical)
        if kind == "special_atom":
            return self.special(node)
        what = {"relation": "a relation", "plus": "`+`", "minus": "`-`", "times": "`*`",
                "divide": "`/`", "number": "a number", "negative_number": "a number",
                "cardinality": "`|X|`", "min_max": "`@Max`/`@Min`"}.get(kind, "this")
        if kind and kind.startswith("coef_"):
            what = "a coefficient"
        raise Failure("PSL011", f"{what} in a logical rule", self.span(node),
                       help="logical rules combine atoms with `&`, `|`, `~` and `>>`; "
                            "arithmetic needs a relation `=`, `<=` or `>=` at the top")

    def atom(self, node, allow_sum: bool) -> ast.Atom:
        b = self.base
        t0 = self.ks[b + node[1]]
        t1 = self.ke[b + node[2]]
        C, V, S, E = self.C, self.V, self.S, self.E
        code = C[t0:t1 + 1]
        make = _ATOM_MAKERS.get(code, _MISSING)
        if make is _MISSING:
            make = _new_atom_maker(code)
        if make is not None:
            return make(V, S, E, t0)
        args = []
        t = t0 + 2
        while t < t1:
            typ = C[t]
            if typ == "i":
                args.append(mk_var(V[t], mk_span(S[t], E[t])))
            elif typ == "s":
                args.append(mk_const(unquote(V[t]), mk_span(S[t], E[t])))
            else:  # PLUS IDENT
                span = mk_span(S[t], E[t + 1])
                if not allow_sum:
                    raise Failure("PSL011", "summation variable in a logical rule", span,
                                   help="`+X` sums over constants in arithmetic rules only")
                t += 1
                args.append(mk_sumvar(V[t], span))
            t += 2  # the argument and the `,` (or `)`)
        s0 = S[t0]
        return mk_atom(V[t0], tuple(args), mk_span(s0, E[t1]), mk_span(s0, E[t0]))

    def term(self, node) -> ast.Variable | ast.Constant:
        t = self.tok(node[3])
        span = mk_span(self.S[t], self.E[t])
        if node[0] == "variable":
            return mk_var(self.V[t], span)
        return mk_const(unquote(self.V[t]), span)

    def special(self, node) -> ast.SpecialAtom:
        left, op, right = node[3:]
        canon = _SPECIAL_OPS[self.value(op)]
        return mk_special(canon, self.term(left), self.term(right), self.span(node))


_SPECIAL_OPS = {"==": "==", "!=": "!=", "~=": "!=", "-": "!=", "%": "%", "^": "%"}



if _ATOM_ENV is not None:
    _ATOM_ENV["unquote"] = unquote
