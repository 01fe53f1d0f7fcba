"""Lexing: one regular expression built from the grammar's own terminals.

The lexer has the same priorities and order as lark's basic lexer; the text is split
with one ``re.split`` where it has no lexical errors (:func:`lex_fast`), else token by
token with recovery after a bad character, an unterminated string or an unterminated
comment (:func:`lex_slow`). Spaced two-character operators are joined afterwards
(:func:`join_spaced`). Tokens come out as parallel lists with one type character each.
"""

from __future__ import annotations

import functools
import itertools
import re

from pslc.diagnostics import Diagnostic
from pslc.source import SourceFile, Span
from pslc.syntax import ast
from pslc.syntax.grammar import basic_lexer
from pslc.syntax.makers import mk_comment, mk_span

# ------------------------------------------------------------------ lexing ----
# One character per token type, for the shape keys and the regular expressions
# over the token stream below. Types not listed get a private-use character.
CODE_CHARS = {
    "IDENT": "i", "NUMBER": "n", "STRING": "s", "EXPONENT": "e", "THEN": ">", "IMPLIEDBY": "<",
    "AND": "&", "OR": "|", "NOT": "~", "TERM_OPERATOR": "o", "RELATION": "r", "MIN_MAX": "m",
    "PLUS": "+", "MINUS": "-", "STAR": "*", "SLASH": "/", "DOT": ".", "COLON": ":", "COMMA": ",",
    "LPAR": "(", "RPAR": ")", "LBRACE": "{", "RBRACE": "}", "LSQB": "[", "RSQB": "]",
}

def _noncapturing(regex: str) -> str | None:
    """``regex`` with every capturing group made non-capturing (``None`` if unsure)."""
    out = []
    i, n = 0, len(regex)
    in_class = False
    while i < n:
        c = regex[i]
        if c == "\\":
            out.append(regex[i:i + 2])
            i += 2
            continue
        if in_class:
            if c == "]":
                in_class = False
            out.append(c)
        elif c == "[":
            in_class = True
            out.append(c)
            j = i + 1
            if j < n and regex[j] == "^":
                out.append("^")
                j += 1
            if j < n and regex[j] == "]":
                out.append("]")
                j += 1
            i = j
            continue
        elif c == "(" and not regex.startswith("(?", i):
            out.append("(?:")
        elif c == "(" and regex.startswith("(?P<", i):
            return None
        else:
            out.append(c)
        i += 1
    result = "".join(out)
    try:
        if re.compile(result).groups:
            return None
    except re.error:
        return None
    return result


class LexSpec:
    """The lexer, derived from the grammar's terminals (lark's order and priorities)."""

    memo_limit = 500_000  # token texts remembered by :meth:`code_of` (then it starts again)

    def __init__(self):
        lexer, flags = basic_lexer()
        if lexer.callback:  # pragma: no cover - this grammar has none
            raise RuntimeError("grammar terminals need lark callbacks; extend pslc.syntax.lexer.lex")
        terms = list(lexer.terminals)  # sorted as lark's BasicLexer tries them
        self.ignore = frozenset(str(n) for n in lexer.ignore_types)
        self.names = [str(t.name) for t in terms]
        chars = dict(CODE_CHARS)
        spare = iter(chr(c) for c in range(0xE000, 0xF8FF))
        for name in self.names:
            if name not in chars:
                chars[name] = next(spare)
        self.code = chars
        self.skip = {str(t.name) for t in terms if t.name in self.ignore
                     and re.compile(t.pattern.to_regexp()).fullmatch(" ")}
        spaces = _space_chars(terms, self.skip)
        self.del_spaces = str.maketrans("", "", spaces) if spaces else None
        # slow path: one anchored match per token, with an error alternative
        alts = "|".join(f"(?P<{t.name}>{t.pattern.to_regexp()})" for t in terms)
        self.master = re.compile(f"{alts}|(?P<_ERROR>[\\s\\S])", flags)
        # fast path: re.split on all non-whitespace terminals as one group
        inner = [(str(t.name), _noncapturing(t.pattern.to_regexp()))
                 for t in terms if t.name not in self.skip]
        self.splitter = None
        if self.del_spaces is not None and all(x is not None for _, x in inner):
            self.splitter = re.compile(_split_pattern(inner, flags), flags)
        self.classify_re = re.compile(
            "|".join(f"(?P<{t.name}>{t.pattern.to_regexp()})" for t in terms if t.name not in self.skip),
            flags)
        self.name_of = {c: n for n, c in chars.items()}
        self.code_memo: dict[str, str] = {}
        comment_codes = "".join(chars[n] for n in self.ignore if n not in self.skip)
        self.comment_re = re.compile("[" + re.escape(comment_codes) + "]") if comment_codes else None

    def code_of(self, value: str) -> str:
        """The type code of a token's text (memoised: token texts repeat)."""
        c = self.code_memo.get(value)
        if c is None:
            c = self.code[self.classify_re.match(value).lastgroup]
            if len(self.code_memo) > self.memo_limit:
                self.code_memo.clear()
            self.code_memo[value] = c
        return c


# The terminals most frequent in rule text first: the splitter tries them in this order
# where that cannot change which one matches (see _split_pattern).
_FREQUENT = ("IDENT", "COMMA", "LPAR", "RPAR", "STRING", "AND", "NUMBER", "COLON", "THEN",
             "EXPONENT", "NOT", "DOT", "LINE_COMMENT")


def _split_pattern(inner: list[tuple[str, str]], flags: int) -> str:
    """One capturing group of the alternatives ``inner`` (name, regex), tried in order.

    Python's ``re`` tries the alternatives one after the other at each position, and
    the first that matches wins. Two alternatives whose matches cannot begin with the
    same character never compete, so they are reordered to try the frequent ones
    first (keeping the order of any two that can compete), and a lookahead on the
    characters a token can begin with lets the search skip whitespace quickly. Where
    the first characters are not known for sure, the order is kept as it is.
    """
    plain = "(" + "|".join(f"(?:{x})" for _, x in inner) + ")"
    firsts = [_first_chars(x, flags) for _, x in inner]
    if any(f is None for f in firsts):
        return plain
    rank = {name: i for i, name in enumerate(_FREQUENT)}
    n = len(inner)
    # alternative j must stay after every earlier alternative i that can compete with it
    before = [{i for i in range(j) if firsts[i] & firsts[j]} for j in range(n)]
    order: list[int] = []
    placed: set[int] = set()
    while len(order) < n:
        ready = [j for j in range(n) if j not in placed and before[j] <= placed]
        j = min(ready, key=lambda k: (rank.get(inner[k][0], len(rank)), k))
        order.append(j)
        placed.add(j)
    chars = sorted(set().union(*firsts))
    cls = "".join("\\" + c if c in "\\]^-[" else c for c in chars)
    return f"(?=[{cls}])(" + "|".join(f"(?:{inner[j][1]})" for j in order) + ")"


def _first_chars(regex: str, flags: int) -> frozenset[str] | None:
    """The characters a match of ``regex`` can begin with, or ``None`` when that is not
    known for sure (a construct not handled here, case folding, or an empty match)."""
    try:
        import re._constants as c
        import re._parser as sre
        parsed = sre.parse(regex, flags)
    except Exception:  # noqa: BLE001 - the optimisation is optional
        return None
    if flags & (re.IGNORECASE | re.LOCALE):
        return None

    def charset(items) -> set[str] | None:
        out: set[str] = set()
        for op, av in items:
            if op is c.LITERAL:
                out.add(chr(av))
            elif op is c.RANGE and av[1] - av[0] < 1024:
                out.update(chr(k) for k in range(av[0], av[1] + 1))
            else:  # NEGATE, CATEGORY, large ranges
                return None
        return out

    def first(seq) -> tuple[set[str] | None, bool]:
        """(first characters, whether ``seq`` can match the empty string)."""
        out: set[str] = set()
        for op, av in seq:
            if op is c.LITERAL:
                out.add(chr(av))
                return out, False
            if op is c.IN:
                cs = charset(av)
                if cs is None:
                    return None, False
                return out | cs, False
            if op is c.BRANCH:
                nullable = False
                for branch in av[1]:
                    f, e = first(branch)
                    if f is None:
                        return None, False
                    out |= f
                    nullable |= e
                if not nullable:
                    return out, False
            elif op is c.SUBPATTERN:
                if av[1] & (re.IGNORECASE | re.LOCALE):
                    return None, False
                f, e = first(av[3])
                if f is None:
                    return None, False
                out |= f
                if not e:
                    return out, False
            elif op in (c.MAX_REPEAT, c.MIN_REPEAT):
                f, e = first(av[2])
                if f is None:
                    return None, False
                out |= f
                if av[0] > 0 and not e:
                    return out, False
            else:  # ANY, NOT_LITERAL, AT, ASSERT, GROUPREF, ...
                return None, False
        return out, True

    try:
        chars, nullable = first(list(parsed))
    except Exception:  # noqa: BLE001 - an unexpected parse tree: keep the plain order
        return None
    if chars is None or nullable or not chars:
        return None
    return frozenset(chars)


def _space_chars(terms, skip) -> str | None:
    """The characters the skipped (whitespace) terminals are made of, if they are
    character runs that the fast lexer can drop between tokens."""
    pats = [re.compile(t.pattern.to_regexp()) for t in terms if t.name in skip]
    chars = "".join(chr(c) for c in range(0x3100) if any(p.fullmatch(chr(c)) for p in pats))
    if not chars or not all(p.fullmatch(chars * 2) for p in pats[:1]) or len(pats) != 1:
        return None
    return chars


@functools.cache
def lex_spec() -> LexSpec:
    return LexSpec()


class Tokens:
    """The tokens of a text as parallel lists, and their type codes as one string."""

    __slots__ = ("values", "starts", "ends", "code", "_types")

    def __init__(self, values, starts, ends, code):
        self.values, self.starts, self.ends, self.code = values, starts, ends, code
        self._types = None

    def __len__(self) -> int:
        return len(self.values)

    @property
    def types(self) -> list[str]:
        if self._types is None:
            names = lex_spec().name_of
            self._types = [names[c] for c in self.code]
        return self._types

    def lark(self, lo: int, hi: int) -> list:
        from lark import Token

        T, V, S, E = self.types, self.values, self.starts, self.ends
        return [Token(T[i], V[i], start_pos=S[i], end_pos=E[i]) for i in range(lo, hi)]


def lex(source: SourceFile, diags: list[Diagnostic], comments: list[ast.Comment],
        spaced: list[Span] | None = None) -> Tokens:
    """The tokens of ``source``; lexical errors go to ``diags``, comments to ``comments``,
    and the spans of the operators written as two tokens (`& &`) to ``spaced``."""
    spec = lex_spec()
    text = source.text
    toks = lex_fast(spec, text, comments) if spec.splitter is not None else None
    if toks is None:
        toks = lex_slow(spec, source, diags, comments)
    return join_spaced(spec, toks, spaced)


# Two-character operators the reference's lexer reads as two tokens, so that a space
# (or a comment) may stand between them: `& &`, `| |`, `= =`, `! =`, `~ =`.
_SPACED = {("&", "&"): ("AND", "&&"), ("|", "|"): ("OR", "||"), ("=", "="): ("TERM_OPERATOR", "=="),
           ("!", "="): ("TERM_OPERATOR", "!="), ("~", "="): ("TERM_OPERATOR", "~=")}


def join_spaced(spec: LexSpec, toks: Tokens, spaced: list[Span] | None = None) -> Tokens:
    """``toks`` with each spaced two-token operator joined into the one-token spelling (the
    span of each, from its first character to its last, appended to ``spaced``)."""
    c = spec.code
    pairs = re.escape(c["AND"] * 2) + "|" + re.escape(c["OR"] * 2) + "|" + \
        re.escape(c["RELATION"] * 2) + "|" + re.escape(c["NOT"] + c["RELATION"])
    code, V = toks.code, toks.values
    found = [m.start() for m in re.finditer(f"(?=({pairs}))", code)]
    found = [i for i in found if (V[i], V[i + 1]) in _SPACED]
    if not found:
        return toks
    values, starts, ends, types = [], [], [], []
    S, E = toks.starts, toks.ends
    i, n, joined = 0, len(V), set(found)
    while i < n:
        if i in joined and i + 1 < n:
            name, value = _SPACED[(V[i], V[i + 1])]
            if spaced is not None:
                spaced.append(Span(S[i], E[i + 1]))
            values.append(value)
            starts.append(S[i])
            ends.append(E[i + 1])
            types.append(c[name])
            i += 2  # in `& & &` the third `&` stays on its own (an error, as in the reference)
            continue
        values.append(V[i])
        starts.append(S[i])
        ends.append(E[i])
        types.append(code[i])
        i += 1
    return Tokens(values, starts, ends, "".join(types))


def lex_fast(spec: LexSpec, text: str, comments: list) -> Tokens | None:
    """``re.split`` lexing for text without lexical errors; ``None`` when there are some."""
    parts = spec.splitter.split(text)
    if "".join(parts[0::2]).translate(spec.del_spaces):
        return None  # something between tokens that is not whitespace: a lexical error
    values = parts[1::2]
    offs = list(itertools.accumulate(map(len, parts)))
    starts = offs[0::2]
    del starts[-1]
    ends = offs[1::2]
    memo = spec.code_memo
    try:
        code = "".join(map(memo.get, values))
    except TypeError:  # values not seen before (code_of may clear the memo as it fills)
        code = "".join(map(spec.code_of, values))
    if spec.comment_re is not None and spec.comment_re.search(code):
        idx = [m.start() for m in spec.comment_re.finditer(code)]
        for i in idx:
            comments.append(mk_comment(values[i], mk_span(starts[i], ends[i])))
        values, starts, ends = (_drop(x, idx) for x in (values, starts, ends))
        code = spec.comment_re.sub("", code)
    slash = spec.code.get("SLASH")
    if slash is not None and slash in code and "/*" in text:
        for i in (m.start() for m in re.finditer(re.escape(slash), code)):
            if text.startswith("/*", starts[i]):
                return None  # an unterminated block comment: the slow path reports it
    return Tokens(values, starts, ends, code)


def _drop(items: list, idx: list[int]) -> list:
    """``items`` without the (sorted) indices ``idx``."""
    out: list = []
    prev = 0
    for i in idx:
        out.extend(items[prev:i])
        prev = i + 1
    out.extend(items[prev:])
    return out


def lex_slow(spec: LexSpec, source: SourceFile, diags: list[Diagnostic],
              comments: list[ast.Comment]) -> Tokens:
    """Token by token, recovering after a lexical error."""
    text = source.text
    n = len(text)
    match = spec.master.match
    ign = spec.ignore
    skip = spec.skip
    types, values, starts, ends = [], [], [], []
    pos = 0
    while pos < n:
        m = match(text, pos)
        typ = m.lastgroup
        end = m.end()
        if typ == "_ERROR":
            ch = text[pos]
            loose = _LOOSE_STRING.match(text, pos) if ch in "'\"" else None
            if loose is not None:
                # a closed constant with an escape PSL does not know, such as `\x`
                bad = next((m for m in re.finditer(r"\\(.)", loose.group(), re.S)
                            if m.group(1) not in _ESCAPES), None)
            if loose is not None and bad is not None:
                at = pos + bad.start()
                diags.append(Diagnostic(
                    "PSL005", f"invalid escape `{bad.group()}` in a quoted constant", source=source,
                    span=Span(at, at + 2), label="not an escape PSL knows",
                    help="the escapes are \\\\ \\' \\\" \\t \\n \\r; write a backslash as \\\\"))
                pos = loose.end()
            elif ch in "'\"":
                nl = text.find("\n", pos)
                stop = n if nl == -1 else nl
                diags.append(Diagnostic(
                    "PSL005", "unterminated string", source=source, span=Span(pos, stop),
                    label="the quote is never closed",
                    help=f"close the constant with a matching {ch}, or escape quotes inside it as \\{ch}"))
                pos = stop
            else:
                diags.append(Diagnostic(
                    "PSL004", f"unexpected character `{ch}`", source=source, span=Span(pos, pos + 1),
                    help="PSL rules use names, quoted constants, numbers and the operators "
                         "`& | ~ ! >> -> << <- == != % = <= >= + - * / ^2 :`"))
                pos += 1
            continue
        if typ in ign:
            if typ not in skip:
                comments.append(ast.Comment(m.group(), Span(pos, end)))
        elif typ == "SLASH" and text.startswith("/*", pos):
            # An unterminated /* (a closed one is a BLOCK_COMMENT): the rest is comment.
            diags.append(Diagnostic(
                "PSL006", "unterminated block comment", source=source,
                span=Span(pos, pos + 2), label="this `/*` is never closed",
                help="close the comment with `*/`"))
            comments.append(ast.Comment(text[pos:], Span(pos, n)))
            break
        else:
            types.append(typ)
            values.append(m.group())
            starts.append(pos)
            ends.append(end)
        pos = end
    chars = spec.code
    return Tokens(values, starts, ends, "".join(map(chars.__getitem__, types)))




_ESCAPES = {"\\": "\\", "'": "'", '"': '"', "t": "\t", "n": "\n", "r": "\r"}
# a quoted constant with any escapes: tells a bad escape from a missing quote
_LOOSE_STRING = re.compile(r"'(?:\\.|[^\\'])*'" "|" r'"(?:\\.|[^\\"])*"', re.S)


def unquote(text: str) -> str:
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
