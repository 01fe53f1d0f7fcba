"""Syntax errors: the diagnostic for a chunk that does not parse, and where to resume."""

from __future__ import annotations

from pslc.diagnostics import Diagnostic
from pslc.source import SourceFile, Span
from pslc.syntax.grammar import lark_parser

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



# ----------------------------------------------------------------- parsing ----
def syntax_error(source: SourceFile, chunk: list, idx: int | None,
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
    weighted = len(chunk) > 1 and chunk[1].type == "COLON" or (
        len(chunk) > 2 and chunk[0].type == "MINUS" and chunk[2].type == "COLON")
    if weighted and "DOT" in expected:
        # `w: A(X) B(X) ...`: the first atom ended the rule; the rest read as a hard rule
        for k in range(1, idx):
            a, b = chunk[k - 1], chunk[k]
            if a.type == "RPAR" and b.type == "IDENT" and "\n" not in text[a.end_pos:b.start_pos]:
                return Diagnostic(
                    "PSL001", "missing operator between two atoms", source=source,
                    span=Span(a.end_pos, b.start_pos + 1), label="`&`, `|` or `>>` expected here",
                    help="the text after the first atom was read as a second rule without `.`")
    if tok.type == "PLUS" and idx >= 2 and chunk[idx - 1].type == "IDENT" and \
            chunk[idx - 1].value in ("e", "E") and chunk[idx - 2].type == "NUMBER" and \
            chunk[idx - 2].end_pos == chunk[idx - 1].start_pos == tok.start_pos - 1:
        prev = chunk[idx - 2]
        return Diagnostic("PSL008", "exponent of a number cannot have `+`", source=source,
                          span=Span(prev.start_pos, nxt.end_pos if nxt else tok.end_pos),
                          help="PSL numbers allow `1e5` or `1e-5` but not `1e+5`; drop the `+`")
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


def parse_chunk(source: SourceFile, chunk: list):
    """Parse one chunk of lark tokens; returns (tree | None, diagnostic | None, index)."""
    from lark.exceptions import UnexpectedToken

    ip = lark_parser().parse_interactive("")
    i = 0
    try:
        for i, t in enumerate(chunk):
            ip.feed_token(t)
        tree = ip.feed_eof(chunk[-1] if chunk else None)
        return tree, None, None
    except UnexpectedToken as e:
        at_end = e.token.type == "$END"
        idx = None if at_end else i
        return None, syntax_error(source, chunk, idx, set(e.expected)), len(chunk) - 1 if at_end else i


RULE_STARTS = frozenset({"IDENT", "NUMBER", "MINUS", "NOT", "LPAR", "STRING", "OR", "MIN_MAX"})


def split_around(text: str, chunk: list, at: int) -> tuple[list, list]:
    """Tokens of the whole lines before token ``at``, and of the lines after its line
    (starting at the first line that can begin a rule)."""
    def line_start(k: int) -> bool:
        return k == 0 or "\n" in text[chunk[k - 1].end_pos:chunk[k].start_pos]

    k = at
    while k > 0 and not line_start(k):
        k -= 1
    before = chunk[:k] if k > 0 else []
    j = at + 1
    while j < len(chunk) and not (line_start(j) and chunk[j].type in RULE_STARTS):
        j += 1
    return before, chunk[j:]
