"""Rule text -> :class:`pslc.syntax.ast.Program`, with every error as a diagnostic.

Parsing runs in three steps:

1. lex the whole text (lark's basic lexer), recovering after a bad character,
   an unterminated string or an unterminated comment;
2. cut the token stream into chunks at places where a new rule must start
   (a weight ``w:``, or after ``.``/``^2``/``}`` that no filter follows), so a
   broken rule does not hide the errors in the rules after it;
3. parse each chunk with the LALR parser and turn its tree into AST rules
   (:class:`_Builder`), checking the shape the reference grammar imposes.

Only this module knows lark trees.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Iterator

from pslc import codes as _codes  # noqa: F401  (registry must be importable)
from pslc.diagnostics import Diagnostic
from pslc.errors import ParseError
from pslc.source import SourceFile, Span
from pslc.syntax import ast
from pslc.syntax.grammar import parser as _parser

_READABLE = {
    "IDENT": "a name", "NUMBER": "a number", "STRING": "a quoted constant",
    "EXPONENT": "`^2`", "THEN": "`>>`", "IMPLIEDBY": "`<<`", "AND": "`&`", "OR": "`|`",
    "NOT": "`~`", "TERM_OPERATOR": "`==`, `!=` or `%`", "RELATION": "`=`, `<=` or `>=`",
    "MIN_MAX": "`@Max`/`@Min`", "PLUS": "`+`", "MINUS": "`-`", "STAR": "`*`", "SLASH": "`/`",
    "DOT": "`.`", "LPAR": "`(`", "RPAR": "`)`", "LBRACE": "`{`", "RBRACE": "`}`",
    "LSQB": "`[`", "RSQB": "`]`", "COMMA": "`,`", "COLON": "`:`", "$END": "the end of the rule",
}


def _describe(expected: set[str]) -> str:
    names = sorted({_READABLE.get(e, e) for e in expected})
    if len(names) > 6:
        return "a rule element"
    return ", ".join(names[:-1]) + (" or " if len(names) > 1 else "") + names[-1]


class _Failure(Exception):
    """A shape error found while building the AST of one rule."""

    def __init__(self, code: str, message: str, span: Span, help: str | None = None,
                 label: str = ""):
        super().__init__(message)
        self.code, self.message, self.span, self.help, self.label = code, message, span, help, label


# ------------------------------------------------------------------ lexing ----
def _lex(source: SourceFile, diags: list[Diagnostic], comments: list[ast.Comment]) -> list:
    lark = _parser()
    text = source.text
    out: list = []
    pos = 0
    import lark as lark_mod
    import lark.exceptions as lx

    while pos <= len(text):
        try:
            for t in lark.lex(text[pos:], dont_ignore=True):
                s = pos + t.start_pos
                e = pos + t.end_pos
                typ = t.type
                if typ == "WS":
                    continue
                if typ in ("LINE_COMMENT", "BLOCK_COMMENT"):
                    comments.append(ast.Comment(str(t), Span(s, e)))
                    continue
                if pos:
                    t = lark_mod.Token(typ, str(t), start_pos=s, end_pos=e)
                out.append(t)
            break
        except lx.UnexpectedCharacters as err:
            at = pos + err.pos_in_stream
            ch = text[at]
            if ch in "'\"":
                nl = text.find("\n", at)
                stop = len(text) if nl == -1 else nl
                diags.append(Diagnostic(
                    "PSL005", "unterminated string", source=source, span=Span(at, stop),
                    label="the quote is never closed",
                    help=f"close the constant with a matching {ch}, or escape quotes inside it as \\{ch}"))
                pos = stop
            else:
                diags.append(Diagnostic(
                    "PSL004", f"unexpected character `{ch}`", source=source, span=Span(at, at + 1),
                    help="PSL rules use names, quoted constants, numbers and the operators "
                         "`& | ~ ! >> -> << <- == != % = <= >= + - * / ^2 :`"))
                pos = at + 1
    # An unterminated /* lexes as SLASH STAR (a closed one is a BLOCK_COMMENT).
    for i, t in enumerate(out):
        if t.type == "SLASH" and text.startswith("/*", t.start_pos):
            diags.append(Diagnostic(
                "PSL006", "unterminated block comment", source=source,
                span=Span(t.start_pos, t.start_pos + 2), label="this `/*` is never closed",
                help="close the comment with `*/`"))
            comments.append(ast.Comment(text[t.start_pos:], Span(t.start_pos, len(text))))
            del out[i:]
            break
    return out


def _chunks(toks: list) -> Iterator[list]:
    """Cut tokens where a new rule must begin."""
    start = 0
    n = len(toks)
    i = 0
    while i < n:
        t = toks[i]
        boundary_before = i > start and (
            (t.type == "NUMBER" and i + 1 < n and toks[i + 1].type == "COLON"
             and not (toks[i - 1].type == "DOT" and toks[i - 1].end_pos == t.start_pos))
            or (t.type == "MINUS" and i + 2 < n and toks[i + 1].type == "NUMBER"
                and toks[i + 2].type == "COLON"))
        if boundary_before:
            yield toks[start:i]
            start = i
        if t.type in ("DOT", "EXPONENT", "RBRACE") and not (i + 1 < n and toks[i + 1].type == "LBRACE"):
            # `.` inside a broken number like `.1` or `1.e5` is not a terminator
            if not (t.type == "DOT" and i + 1 < n and toks[i + 1].type == "NUMBER"
                    and toks[i + 1].start_pos == t.end_pos):
                yield toks[start:i + 1]
                start = i + 1
        i += 1
    if start < n:
        yield toks[start:]


# ----------------------------------------------------------------- parsing ----
def _syntax_error(source: SourceFile, chunk: list, idx: int | None,
                  expected: set[str]) -> Diagnostic:
    text = source.text
    if idx is None:  # ran out of tokens
        last = chunk[-1]
        span = Span(last.start_pos, last.end_pos)
        weighted = len(chunk) > 1 and chunk[1].type == "COLON" or (
            len(chunk) > 2 and chunk[0].type == "MINUS" and chunk[2].type == "COLON")
        if "DOT" in expected:
            for k in range(1, len(chunk)):
                a, b = chunk[k - 1], chunk[k]
                if weighted and a.type == "RPAR" and b.type == "IDENT" and \
                        "\n" not in text[a.end_pos:b.start_pos]:
                    return Diagnostic(
                        "PSL001", "missing operator between two atoms", source=source,
                        span=Span(a.end_pos, b.start_pos + 1), label="`&`, `|` or `>>` expected here",
                        help="the text after the first atom was read as a second rule without `.`")
            if not weighted:
                return Diagnostic(
                    "PSL002", "rule without a weight must end with `.`", source=source, span=span,
                    label="a `.` is expected after this",
                    help="add ` .` to make it a hard constraint, or put a weight such as `1.0: ` in front")
        return Diagnostic("PSL017", "rule ends too early", source=source, span=span,
                          label=f"expected {_describe(expected)} after this",
                          help="complete the rule; a rule looks like `1.0: A(X) >> B(X) ^2`")
    tok = chunk[idx]
    span = Span(tok.start_pos, tok.end_pos)
    nxt = chunk[idx + 1] if idx + 1 < len(chunk) else None
    if tok.type == "TERM_OPERATOR" and tok.value == "^" or (
            tok.type == "EXPONENT" and "EXPONENT" not in expected and "DOT" not in expected):
        end = nxt.end_pos if nxt is not None and nxt.start_pos <= tok.end_pos + 1 else tok.end_pos
        return Diagnostic("PSL007", f"invalid exponent `{text[tok.start_pos:end]}`", source=source,
                          span=Span(tok.start_pos, end),
                          help="the exponent is `^2` (squared) or `^1` (linear), written without a space")
    if tok.type == "EXPONENT" and "DOT" in expected and "EXPONENT" not in expected:
        return Diagnostic("PSL013", "hard rule cannot be squared", source=source, span=span,
                          help="remove `^2`, or give the rule a weight such as `1.0: ` to make it soft")
    if tok.type == "DOT" and nxt is not None and nxt.type == "NUMBER" and nxt.start_pos == tok.end_pos:
        return Diagnostic("PSL008", f"number `.{nxt.value}` has no leading digit", source=source,
                          span=Span(tok.start_pos, nxt.end_pos), help=f"write `0.{nxt.value}`")
    if tok.type == "IDENT" and tok.value[:1] in "eE" and idx > 0 and chunk[idx - 1].type == "NUMBER" \
            and chunk[idx - 1].end_pos == tok.start_pos:
        prev = chunk[idx - 1]
        return Diagnostic("PSL008", "exponent of a number cannot have `+`", source=source,
                          span=Span(prev.start_pos, nxt.end_pos if nxt else tok.end_pos),
                          help="PSL numbers allow `1e5` or `1e-5` but not `1e+5`; drop the `+`")
    if tok.type == "RELATION" and "RELATION" not in expected:
        return Diagnostic("PSL011", f"unexpected `{tok.value}`", source=source, span=span,
                          label="a relation cannot appear here",
                          help="an arithmetic rule has one relation: `lhs = rhs`, `lhs <= rhs` or `lhs >= rhs`")
    if tok.type == "STAR" and idx > 0 and chunk[idx - 1].type == "RPAR":
        pass
    prev = chunk[idx - 1] if idx > 0 else None
    weighted = len(chunk) > 1 and chunk[1].type == "COLON"
    if "DOT" in expected and prev is not None and not weighted and \
            text.count("\n", prev.end_pos, tok.start_pos) > 0:
        return Diagnostic(
            "PSL002", "rule without a weight must end with `.`", source=source,
            span=Span(prev.start_pos, prev.end_pos), label="a `.` is expected after this",
            help="add ` .` to make it a hard constraint, or put a weight such as `1.0: ` in front")
    message = "unmatched `)`" if tok.type == "RPAR" else f"unexpected `{tok.value}`"
    return Diagnostic("PSL001", message, source=source, span=span,
                      label=f"expected {_describe(expected)}",
                      help=_hint(tok, expected))


def _hint(tok, expected: set[str]) -> str:
    if "COMMA" in expected and "RPAR" in expected:
        return "separate arguments with `,` and close the atom with `)`"
    if "RPAR" in expected:
        return "a `(` is not closed"
    if "COLON" in expected:
        return "a weight is written `1.0: ` before the rule"
    if tok.type == "LPAR" and "THEN" in expected:
        return "use `&` between body atoms and `>>` before the head"
    return "a logical rule is `w: A(X) & B(X) >> C(X) ^2` or `A(X) >> C(X) .`; " \
           "an arithmetic rule is `w: 2 * A(X) + B(X) <= 1` or `A(+X) = 1 .`"


def _parse_chunk(source: SourceFile, chunk: list):
    """Parse one chunk; returns (tree | None, diagnostic | None)."""
    import lark
    from lark.exceptions import UnexpectedToken

    ip = _parser().parse_interactive("")
    i = 0
    try:
        for i, t in enumerate(chunk):
            ip.feed_token(t)
        tree = ip.feed_eof(chunk[-1] if chunk else None)
        return tree, None, None
    except UnexpectedToken as e:
        at_end = e.token.type == "$END"
        idx = None if at_end else i
        return None, _syntax_error(source, chunk, idx, set(e.expected)), len(chunk) - 1 if at_end else i


_RULE_STARTS = frozenset({"IDENT", "NUMBER", "MINUS", "NOT", "LPAR", "STRING", "OR", "MIN_MAX"})


def _split_around(text: str, chunk: list, at: int) -> tuple[list, list]:
    """Tokens of the whole lines before token ``at``, and of the lines after its line
    (starting at the first line that can begin a rule)."""
    def line_start(k: int) -> bool:
        return k == 0 or "\n" in text[chunk[k - 1].end_pos:chunk[k].start_pos]

    k = at
    while k > 0 and not line_start(k):
        k -= 1
    before = chunk[:k] if k > 0 else []
    j = at + 1
    while j < len(chunk) and not (line_start(j) and chunk[j].type in _RULE_STARTS):
        j += 1
    return before, chunk[j:]


# ------------------------------------------------------------- AST building ----
def _span(node) -> Span:
    if hasattr(node, "meta") and not node.meta.empty:
        return Span(node.meta.start_pos, node.meta.end_pos)
    return Span(node.start_pos, node.end_pos)


class _Builder:
    """Turns one lark rule tree into an AST rule, raising :class:`_Failure`."""

    def __init__(self, source: SourceFile):
        self.source = source

    # -- rules ---------------------------------------------------------------
    def rule(self, tree) -> ast.Rule:
        kind = tree.data
        kids = tree.children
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
            if getattr(k, "type", None) == "EXPONENT":
                squared = k.value == "^2"
                exp_span = Span(k.start_pos, k.end_pos)
            elif getattr(k, "data", None) == "filter":
                filters.append(k)
        span = _span(tree)
        if getattr(expr, "data", None) == "relation":
            return self.arithmetic(weight, expr, squared, filters, span, exp_span)
        if filters:
            f = filters[0]
            raise _Failure("PSL014", "filter on a logical rule", _span(f),
                           help="filters `{X: ...}` restrict summation variables of arithmetic rules only")
        return self.logical(weight, expr, squared, span, exp_span)

    def weight(self, tree) -> ast.Number:
        sn = tree.children[0]
        text = "".join(str(t) for t in sn.children)
        return ast.Number(float(text), text, _span(sn))

    # -- logical ---------------------------------------------------------------
    def logical(self, weight, expr, squared, span, exp_span) -> ast.LogicalRule:
        kind = getattr(expr, "data", None)
        if kind == "implies":
            body = self.conjunction(expr.children[0])
            head = self.disjunction(expr.children[2])
            arrow = str(expr.children[1])
        elif kind == "implied_by":
            head = self.disjunction(expr.children[0])
            body = self.conjunction(expr.children[2])
            arrow = str(expr.children[1])
        else:
            if kind == "and_" and not _contains(expr, ("or_",)):
                raise _Failure("PSL003", "a rule without `>>` must be a disjunction", _span(expr),
                               help="write an implication `A(X) >> B(X)`, or a clause `~A(X) | B(X)`; "
                                    "a bare conjunction is not a PSL rule")
            body, head, arrow = (), self.disjunction(expr), ""
        return ast.LogicalRule(weight, body, head, squared, span, arrow, exp_span)

    def conjunction(self, node) -> tuple[ast.Literal, ...]:
        kind = getattr(node, "data", None)
        if kind == "and_":
            return self.conjunction(node.children[0]) + self.conjunction(node.children[2])
        if kind == "paren" and _is_compound(node.children[0]):
            return self.conjunction(node.children[0])
        if kind == "or_":
            raise _Failure("PSL003", "`|` in a rule body", _span(node),
                           label="the body must be a conjunction",
                           help="split the rule into one rule per alternative, or move the "
                                "alternatives to the head as negated literals")
        if kind in ("implies", "implied_by"):
            raise _Failure("PSL016", "nested implication", _span(node),
                           help="a rule has one `>>` (or `<<`)")
        return (self.literal(node),)

    def disjunction(self, node) -> tuple[ast.Literal, ...]:
        kind = getattr(node, "data", None)
        if kind == "or_":
            return self.disjunction(node.children[0]) + self.disjunction(node.children[2])
        if kind == "paren" and _is_compound(node.children[0]):
            return self.disjunction(node.children[0])
        if kind == "and_":
            raise _Failure("PSL003", "`&` in a rule head", _span(node),
                           label="the head must be a disjunction",
                           help="use one rule per head atom: `A >> B & C` means `A >> B` and `A >> C`")
        if kind in ("implies", "implied_by"):
            raise _Failure("PSL016", "nested implication", _span(node),
                           help="a rule has one `>>` (or `<<`)")
        return (self.literal(node),)

    def literal(self, node) -> ast.Literal:
        negations = 0
        start = _span(node).start
        while True:
            kind = getattr(node, "data", None)
            if kind == "negation":
                negations += 1
                node = node.children[1]
            elif kind == "paren":
                inner = node.children[0]
                if negations and _is_compound(inner):
                    raise _Failure("PSL010", "negation of a compound formula", _span(node),
                                   help="negate single atoms: `~(A & B)` is `~A | ~B`; "
                                        "write the rule with the negated atoms")
                node = inner
            else:
                break
        atom = self.atom_like(node, logical=True)
        return ast.Literal(atom, negations, Span(start, atom.span.end if negations == 0 else
                                                 max(atom.span.end, _span(node).end)))

    def atom_like(self, node, logical: bool) -> ast.AnyAtom:
        kind = getattr(node, "data", None)
        if kind == "atom":
            return self.atom(node, allow_sum=not logical)
        if kind == "special_atom":
            return self.special(node)
        what = {"relation": "a relation", "plus": "`+`", "minus": "`-`", "times": "`*`",
                "divide": "`/`", "number": "a number", "negative_number": "a number",
                "cardinality": "`|X|`", "min_max": "`@Max`/`@Min`"}.get(kind, "this")
        if kind and kind.startswith("coef_"):
            what = "a coefficient"
        raise _Failure("PSL011", f"{what} in a logical rule", _span(node),
                       help="logical rules combine atoms with `&`, `|`, `~` and `>>`; "
                            "arithmetic needs a relation `=`, `<=` or `>=` at the top")

    def atom(self, node, allow_sum: bool) -> ast.Atom:
        name_tok = node.children[0]
        args = []
        for a in node.children[1:]:
            kind = getattr(a, "data", None)
            if kind == "summation_variable":
                tok = a.children[-1]
                if not allow_sum:
                    raise _Failure("PSL011", "summation variable in a logical rule", _span(a),
                                   help="`+X` sums over constants in arithmetic rules only")
                args.append(ast.SumVariable(str(tok), _span(a)))
            else:
                args.append(self.term(a))
        return ast.Atom(str(name_tok), tuple(args), _span(node),
                        Span(name_tok.start_pos, name_tok.end_pos))

    def term(self, node) -> ast.Variable | ast.Constant:
        tok = node.children[0]
        if node.data == "variable":
            return ast.Variable(str(tok), Span(tok.start_pos, tok.end_pos))
        return ast.Constant(_unquote(str(tok)), Span(tok.start_pos, tok.end_pos))

    def special(self, node) -> ast.SpecialAtom:
        left, op, right = node.children
        canon = {"==": "==", "!=": "!=", "~=": "!=", "-": "!=", "%": "%", "^": "%"}[str(op)]
        return ast.SpecialAtom(canon, self.term(left), self.term(right), _span(node))

    # -- arithmetic ------------------------------------------------------------
    def arithmetic(self, weight, expr, squared, filters, span, exp_span) -> ast.ArithmeticRule:
        lhs_node, rel, rhs_node = expr.children
        lhs = self.linear(lhs_node)
        rhs = self.linear(rhs_node)
        if not any(s.atom is not None for s in lhs + rhs):
            raise _Failure("PSL011", "arithmetic rule without an atom", _span(expr),
                           help="an arithmetic rule compares sums of atoms, such as `A(X) + B(X) <= 1`")
        built = tuple(self.filter(f) for f in filters)
        return ast.ArithmeticRule(weight, lhs, str(rel), rhs, squared, built, span, exp_span)

    def linear(self, node) -> tuple[ast.Summand, ...]:
        flat: list[tuple[int, object]] = []
        self._flatten_sum(node, 1, flat)
        out: list[ast.Summand] = []
        pending: list[tuple[int, object]] = []
        for sign, term in flat:
            coef, atom, prefixed, tspan = self.product(term)
            if atom is None:
                pending.append((sign, coef, tspan))
                continue
            signed = coef if sign > 0 else _negate(coef)
            if prefixed and pending:
                # PSL.g4's greedy coefficient: `1 + 2 * A` is `(1 + 2) * A`
                acc = None
                for s, c, _ in pending:
                    c = c if s > 0 else _negate(c)
                    acc = c if acc is None else ast.BinaryCoefficient("+", acc, c, Span(acc.span.start, c.span.end))
                signed = ast.BinaryCoefficient("+", acc, signed, Span(acc.span.start, signed.span.end))
                tspan = Span(pending[0][2].start, tspan.end)
                pending = []
            for s, c, sp in pending:
                out.append(ast.Summand(c if s > 0 else _negate(c), None, sp))
            pending = []
            out.append(ast.Summand(signed, atom, tspan))
        for s, c, sp in pending:
            out.append(ast.Summand(c if s > 0 else _negate(c), None, sp))
        return tuple(out)

    def _flatten_sum(self, node, sign: int, out: list) -> None:
        kind = getattr(node, "data", None)
        if kind in ("plus", "minus"):
            self._flatten_sum(node.children[0], sign, out)
            self._flatten_sum(node.children[2], sign if kind == "plus" else -sign, out)
        elif kind == "paren" and _has_atom(node.children[0]) and \
                getattr(node.children[0], "data", None) in ("plus", "minus", "paren"):
            self._flatten_sum(node.children[0], sign, out)
        else:
            out.append((sign, node))

    def product(self, node):
        """(coefficient, atom | None, coefficient written before the atom?, span)."""
        kind = getattr(node, "data", None)
        span = _span(node)
        if kind in ("times", "divide"):
            lc, la, lp, _ = self.product(node.children[0])
            right = node.children[2]
            if kind == "divide":
                if _has_atom(right):
                    raise _Failure("PSL011", "division by an atom", _span(right),
                                   help="only coefficients can divide: `A(X) / 2`")
                rc = self.coefficient(right)
                return ast.BinaryCoefficient("/", lc, rc, span), la, lp, span
            if la is not None:
                raise _Failure("PSL011", "coefficient after an atom", _span(right),
                               help="write the coefficient first: `2 * A(X)` (or divide: `A(X) / 2`)")
            if _has_atom(right):
                rc, ra, _, _ = self.product(right)
                if ra is None:
                    raise _Failure("PSL011", "invalid term", _span(right))
                if isinstance(rc, ast.Number) and rc.value == 1.0 and rc.span.start == rc.span.end:
                    return lc, ra, True, span
                return ast.BinaryCoefficient("*", lc, rc, span), ra, True, span
            return ast.BinaryCoefficient("*", lc, self.coefficient(right), span), None, False, span
        if kind and kind.startswith("coef_"):
            kids = node.children
            atom_node = kids[-1]
            head_span = Span(span.start, _span(atom_node).start)
            if kind == "coef_number":
                coef = _number(kids[0])
            elif kind == "coef_negative":
                coef = _number(kids[1], negative=kids[0])
            elif kind == "coef_cardinality":
                coef = ast.Cardinality(str(kids[1]), Span(kids[0].start_pos, kids[2].end_pos))
            elif kind == "coef_min_max":
                fn = kids[0]
                coef = ast.MinMax(str(fn), self.coefficient(kids[1]), self.coefficient(kids[2]),
                                  head_span)
            else:  # coef_paren
                coef = self.coefficient(kids[0])
            atom = self.operand_atom(atom_node)
            return coef, atom, True, span
        if kind in ("atom", "special_atom", "paren") and _has_atom(node):
            return ast.Number(1.0, "1", Span(span.start, span.start)), self.operand_atom(node), False, span
        if kind == "negation":
            raise _Failure("PSL011", "negation in an arithmetic rule", span,
                           help="use `1 - A(X)` for the complement of an atom in arithmetic")
        return self.coefficient(node), None, False, span

    def operand_atom(self, node) -> ast.AnyAtom:
        while getattr(node, "data", None) == "paren":
            node = node.children[0]
        kind = getattr(node, "data", None)
        if kind == "atom":
            return self.atom(node, allow_sum=True)
        if kind == "special_atom":
            return self.special(node)
        raise _Failure("PSL011", "expected an atom", _span(node),
                       help="a term of a sum is `coefficient * Atom(...)` or a coefficient")

    def coefficient(self, node) -> ast.Coefficient:
        kind = getattr(node, "data", None)
        span = _span(node)
        if kind in ("number", "negative_number"):
            if kind == "number":
                return _number(node.children[0])
            return _number(node.children[1], negative=node.children[0])
        if kind == "cardinality":
            return ast.Cardinality(str(node.children[1]), span)
        if kind == "min_max":
            kids = node.children
            return ast.MinMax(str(kids[0]), self.coefficient(kids[1]), self.coefficient(kids[2]), span)
        if kind == "paren":
            return self.coefficient(node.children[0])
        if kind in ("plus", "minus", "times", "divide"):
            op = {"plus": "+", "minus": "-", "times": "*", "divide": "/"}[kind]
            return ast.BinaryCoefficient(op, self.coefficient(node.children[0]),
                                         self.coefficient(node.children[2]), span)
        if kind in ("atom", "special_atom"):
            raise _Failure("PSL011", "atom where a coefficient is expected", span,
                           help="coefficients are numbers, `|X|`, `@Max[a, b]`, `@Min[a, b]`")
        raise _Failure("PSL011", "invalid arithmetic expression", span,
                       help="an arithmetic rule is a linear sum: `2 * A(X) + B(X) <= 1`")

    # -- filters ----------------------------------------------------------------
    def filter(self, node) -> ast.Filter:
        var_tok = node.children[0]
        formula = self.filter_formula(node.children[1])
        return ast.Filter(str(var_tok), Span(var_tok.start_pos, var_tok.end_pos), formula, _span(node))

    def filter_formula(self, node) -> ast.FilterFormula:
        kind = getattr(node, "data", None)
        span = _span(node)
        if kind == "and_":
            return ast.FilterAnd((self.filter_formula(node.children[0]),
                                  self.filter_formula(node.children[2])), span)
        if kind == "or_":
            return ast.FilterOr((self.filter_formula(node.children[0]),
                                 self.filter_formula(node.children[2])), span)
        if kind == "negation":
            return ast.FilterNot(self.filter_formula(node.children[1]), span)
        if kind == "paren":
            return self.filter_formula(node.children[0])
        if kind == "atom":
            return self.atom(node, allow_sum=False)
        if kind == "special_atom":
            return self.special(node)
        raise _Failure("PSL011", "invalid filter", span,
                       help="a filter is a formula of atoms with `&`, `|` and `~`: `{X: Cat(X) & ~Old(X)}`")


def _contains(tree, kinds) -> bool:
    return any(getattr(t, "data", None) in kinds for t in tree.iter_subtrees())


def _is_compound(node) -> bool:
    return getattr(node, "data", None) in ("and_", "or_", "implies", "implied_by") or (
        getattr(node, "data", None) == "paren" and _is_compound(node.children[0]))


def _has_atom(node) -> bool:
    if not hasattr(node, "iter_subtrees"):
        return False
    return any(t.data in ("atom", "special_atom") for t in node.iter_subtrees())


def _number(tok, negative=None) -> ast.Number:
    text = str(tok)
    start = negative.start_pos if negative is not None else tok.start_pos
    value = float(text)
    if negative is not None:
        value, text = -value, "-" + text
    return ast.Number(value, text, Span(start, tok.end_pos))


def _negate(c: ast.Coefficient) -> ast.Coefficient:
    if isinstance(c, ast.Number):
        text = c.text[1:] if c.text.startswith("-") else "-" + c.text
        return ast.Number(-c.value, text, c.span)
    return ast.BinaryCoefficient("*", ast.Number(-1.0, "-1", c.span), c, c.span)


_ESCAPES = {"\\": "\\", "'": "'", '"': '"', "t": "\t", "n": "\n", "r": "\r"}


def _unquote(text: str) -> str:
    body = text[1:-1]
    if "\\" not in body:
        return body
    out = []
    i = 0
    while i < len(body):
        ch = body[i]
        if ch == "\\" and i + 1 < len(body):
            nxt = body[i + 1]
            out.append(_ESCAPES.get(nxt, "\\" + nxt))
            i += 2
        else:
            out.append(ch)
            i += 1
    return "".join(out)


# -------------------------------------------------------------------- entry ----
def parse_source(source: SourceFile) -> tuple[ast.Program, list[Diagnostic]]:
    """Parse a source file; returns the program (good rules only) and all diagnostics."""
    diags: list[Diagnostic] = []
    comments: list[ast.Comment] = []
    toks = _lex(source, diags, comments)
    lex_errors = [d.span.start for d in diags]
    builder = _Builder(source)
    rules: list[ast.Rule] = []
    text = source.text
    pending = list(_chunks(toks))
    pending.reverse()
    while pending:
        chunk = pending.pop()
        tree, err, at = _parse_chunk(source, chunk)
        if err is not None:
            lo = chunk[0].start_pos
            nl = text.find("\n", chunk[-1].end_pos)
            hi = len(text) if nl == -1 else nl
            if not any(lo <= p <= hi for p in lex_errors):
                diags.append(err)
            # recover: the complete lines before the error, and the lines after it
            before, after = _split_around(text, chunk, at)
            if after:
                pending.append(after)
            if before:
                pending.append(before)
            continue
        for rt in tree.children:
            try:
                rules.append(builder.rule(rt))
            except _Failure as f:
                diags.append(Diagnostic(f.code, f.message, source=source, span=f.span,
                                        help=f.help, label=f.label))
    if not rules and not diags:
        stripped = source.text.strip()
        what = "is empty" if not stripped else "holds only comments"
        diags.append(Diagnostic("PSL009", f"file {what}: no rules", source=source,
                                span=Span(0, min(len(source.text), 1)),
                                help="a rule file needs at least one rule, such as "
                                     "`1.0: A(X) >> B(X) ^2`"))
    comments.sort(key=lambda c: c.span.start)
    return ast.Program(tuple(rules), tuple(comments), source), diags


def parse(text: str, path: str | None = None) -> ast.Program:
    """Parse rule text into a :class:`~pslc.syntax.ast.Program`.

    Raises:
        ParseError: with every syntax diagnostic of the text.

    Example:
        >>> program = parse("5: Lived(P, L) >> Home(P, L) ^2")
        >>> program.rules[0].squared
        True
    """
    source = SourceFile(path or "<string>", text)
    program, diags = parse_source(source)
    errors = [d for d in diags if d.severity.value == "error"]
    if errors:
        raise ParseError(diags)
    return program
