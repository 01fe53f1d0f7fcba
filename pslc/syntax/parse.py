"""Rule text -> :class:`pslc.syntax.ast.Program`, with every error as a diagnostic.

Parsing runs in four steps:

1. lex the whole text with one regular expression built from the grammar's own
   terminal definitions (same priorities and order as lark's basic lexer),
   recovering after a bad character, an unterminated string or an
   unterminated comment (:func:`_lex`);
2. cut the token stream into chunks at places where a new rule must start
   (a weight ``w:``, or after ``.``/``^2``/``}`` that no filter follows), so a
   broken rule does not hide the errors in the rules after it;
3. parse each chunk with the LALR parser. LALR parsing depends only on the
   token *types*, and an atom ``Name(arg, ...)`` always parses the same way
   wherever it occurs, so a chunk's *shape* is its type sequence with each
   atom folded into one symbol. The first chunk of each shape is parsed over
   lark's LALR table (:class:`_Driver`, resuming from the longest shape prefix
   parsed before); the result is a *skeleton* (nested tuples whose leaves are
   positions in the shape) that every later chunk of that shape reuses with
   its own tokens. Only successful parses are cached: a chunk that does not
   parse always goes through lark, so diagnostics are exactly lark's;
4. turn each skeleton into AST rules (:class:`_Builder`), checking the shape
   the reference grammar imposes.

Only this module knows lark trees.
"""

from __future__ import annotations

import functools
import itertools
import re

from pslc import codes as _codes  # noqa: F401  (registry must be importable)
from pslc._gc import gc_paused
from pslc.diagnostics import Diagnostic
from pslc.errors import ParseError
from pslc.source import SourceFile, Span
from pslc.syntax import ast
from pslc.syntax.makers import maker as _maker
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

    def diagnostic(self, source: SourceFile) -> Diagnostic:
        return Diagnostic(self.code, self.message, source=source, span=self.span, help=self.help, label=self.label)


# Fast constructors (same objects as the dataclasses' own __init__, see makers.py).
_mk_span = _maker(Span)
_mk_var = _maker(ast.Variable)
_mk_const = _maker(ast.Constant)
_mk_sumvar = _maker(ast.SumVariable)
_mk_atom = _maker(ast.Atom)
_mk_special = _maker(ast.SpecialAtom)
_mk_literal = _maker(ast.Literal)
_mk_number = _maker(ast.Number)
_mk_logical = _maker(ast.LogicalRule)
_mk_comment = _maker(ast.Comment)
_mk_cardinality = _maker(ast.Cardinality)
_mk_minmax = _maker(ast.MinMax)
_mk_binarycoefficient = _maker(ast.BinaryCoefficient)
_mk_summand = _maker(ast.Summand)
_mk_filter = _maker(ast.Filter)
_mk_filterand = _maker(ast.FilterAnd)
_mk_filteror = _maker(ast.FilterOr)
_mk_filternot = _maker(ast.FilterNot)
_mk_arithmeticrule = _maker(ast.ArithmeticRule)


# ------------------------------------------------------------------ lexing ----
# One character per token type, for the shape keys and the regular expressions
# over the token stream below. Types not listed get a private-use character.
_CODE_CHARS = {
    "IDENT": "i", "NUMBER": "n", "STRING": "s", "EXPONENT": "e", "THEN": ">", "IMPLIEDBY": "<",
    "AND": "&", "OR": "|", "NOT": "~", "TERM_OPERATOR": "o", "RELATION": "r", "MIN_MAX": "m",
    "PLUS": "+", "MINUS": "-", "STAR": "*", "SLASH": "/", "DOT": ".", "COLON": ":", "COMMA": ",",
    "LPAR": "(", "RPAR": ")", "LBRACE": "{", "RBRACE": "}", "LSQB": "[", "RSQB": "]",
}
# an atom with plain arguments: Name(X, 'c', +Y)
_ATOM_RE = re.compile(r"i\((?:\+i|[is])(?:,(?:\+i|[is]))*\)")
_END_RE = re.compile(r"[.e}](?!\{)")      # a rule may end after these (unless a filter follows)
_START_RE = re.compile(r"-?n:")           # a weight starts a rule
ATOM_KIND = "atom"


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


class _LexSpec:
    """The lexer, derived from the grammar's terminals (lark's order and priorities)."""

    memo_limit = 500_000  # token texts remembered by :meth:`code_of` (then it starts again)

    def __init__(self):
        lexer = _parser().parser.lexer
        lexer.scanner  # noqa: B018 - builds lark's callbacks (keyword-in-regex terminals)
        if lexer.callback:  # pragma: no cover - this grammar has none
            raise RuntimeError("grammar terminals need lark callbacks; extend pslc.syntax.parse._lex")
        terms = list(lexer.terminals)  # sorted as lark's BasicLexer tries them
        self.ignore = frozenset(str(n) for n in lexer.ignore_types)
        self.names = [str(t.name) for t in terms]
        chars = dict(_CODE_CHARS)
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
        self.master = re.compile(f"{alts}|(?P<_ERROR>[\\s\\S])", _parser().lexer_conf.g_regex_flags)
        # fast path: re.split on all non-whitespace terminals as one group
        flags = _parser().lexer_conf.g_regex_flags
        inner = [(str(t.name), _noncapturing(t.pattern.to_regexp()))
                 for t in terms if t.name not in self.skip]
        self.splitter = None
        if self.del_spaces is not None and all(x is not None for _, x in inner):
            self.splitter = re.compile(_split_pattern(inner, flags), flags)
        self.classify_re = re.compile(
            "|".join(f"(?P<{t.name}>{t.pattern.to_regexp()})" for t in terms if t.name not in self.skip),
            _parser().lexer_conf.g_regex_flags)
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
def _spec() -> _LexSpec:
    return _LexSpec()


class _Tokens:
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
            names = _spec().name_of
            self._types = [names[c] for c in self.code]
        return self._types

    def lark(self, lo: int, hi: int) -> list:
        from lark import Token

        T, V, S, E = self.types, self.values, self.starts, self.ends
        return [Token(T[i], V[i], start_pos=S[i], end_pos=E[i]) for i in range(lo, hi)]


def _lex(source: SourceFile, diags: list[Diagnostic], comments: list[ast.Comment]) -> _Tokens:
    spec = _spec()
    text = source.text
    toks = _lex_fast(spec, text, comments) if spec.splitter is not None else None
    if toks is None:
        toks = _lex_slow(spec, source, diags, comments)
    return _join_spaced(spec, toks)


# Two-character operators the reference's lexer reads as two tokens, so that a space
# (or a comment) may stand between them: `& &`, `| |`, `= =`, `! =`, `~ =`.
_SPACED = {("&", "&"): ("AND", "&&"), ("|", "|"): ("OR", "||"), ("=", "="): ("TERM_OPERATOR", "=="),
           ("!", "="): ("TERM_OPERATOR", "!="), ("~", "="): ("TERM_OPERATOR", "~=")}


def _join_spaced(spec: _LexSpec, toks: _Tokens) -> _Tokens:
    """``toks`` with each spaced two-token operator joined into the one-token spelling."""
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
    return _Tokens(values, starts, ends, "".join(types))


def _lex_fast(spec: _LexSpec, text: str, comments: list) -> _Tokens | None:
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
            comments.append(_mk_comment(values[i], _mk_span(starts[i], ends[i])))
        values, starts, ends = (_drop(x, idx) for x in (values, starts, ends))
        code = spec.comment_re.sub("", code)
    slash = spec.code.get("SLASH")
    if slash is not None and slash in code and "/*" in text:
        for i in (m.start() for m in re.finditer(re.escape(slash), code)):
            if text.startswith("/*", starts[i]):
                return None  # an unterminated block comment: the slow path reports it
    return _Tokens(values, starts, ends, code)


def _drop(items: list, idx: list[int]) -> list:
    """``items`` without the (sorted) indices ``idx``."""
    out: list = []
    prev = 0
    for i in idx:
        out.extend(items[prev:i])
        prev = i + 1
    out.extend(items[prev:])
    return out


def _lex_slow(spec: _LexSpec, source: SourceFile, diags: list[Diagnostic],
              comments: list[ast.Comment]) -> _Tokens:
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
    return _Tokens(values, starts, ends, "".join(map(chars.__getitem__, types)))


# ----------------------------------------------------------------- chunking ----
def _fold_atoms(toks: _Tokens) -> tuple[str, list[int], list[int]]:
    """The shape string (each plain atom folded into ``A``) and, per shape position,
    its first and last token index."""
    code = toks.code
    ks: list[int] = []
    ke: list[int] = []
    pieces = []
    prev = 0
    for m in _ATOM_RE.finditer(code):
        a, b = m.span()
        if a > prev:
            r = range(prev, a)
            ks.extend(r)
            ke.extend(r)
            pieces.append(code[prev:a])
        ks.append(a)
        ke.append(b - 1)
        pieces.append("A")
        prev = b
    n = len(code)
    if prev < n:
        r = range(prev, n)
        ks.extend(r)
        ke.extend(r)
        pieces.append(code[prev:])
    return "".join(pieces), ks, ke


def _chunk_bounds(shape: str, ks: list[int], toks: _Tokens) -> list[int]:
    """Shape positions where chunks begin (sorted, first 0, last ``len(shape)``)."""
    S, E = toks.starts, toks.ends
    cuts = {0, len(shape)}
    for m in _END_RE.finditer(shape):
        i = m.start()
        # `.` inside a broken number like `.1` or `1.e5` is not a terminator
        if shape[i] == "." and shape.startswith("n", i + 1) and S[ks[i + 1]] == E[ks[i]]:
            continue
        cuts.add(i + 1)
    for m in _START_RE.finditer(shape):
        i = m.start()
        if shape[i] == "n" and i > 0 and shape[i - 1] == "." and E[ks[i - 1]] == S[ks[i]]:
            continue  # `.5:` is a broken number, reported as such
        cuts.add(i)
    return sorted(cuts)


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


def _parse_chunk(source: SourceFile, chunk: list):
    """Parse one chunk of lark tokens; returns (tree | None, diagnostic | None, index)."""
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


# ----------------------------------------------------------------- skeletons ----
class _Inconsistent(Exception):
    """A tree that does not map onto the chunk's shape (then it is not cached)."""


def _skeleton(tree, at_start: dict, at_end: dict):
    """A lark tree as nested tuples ``(kind, first, last, *children)``: ``first`` and
    ``last`` are the positions of its first and last token (lark's span), a child is a
    node or the position of a token; an atom is ``("atom", first, last)``."""
    if not hasattr(tree, "data"):
        try:
            return at_start[tree.start_pos]
        except KeyError:
            raise _Inconsistent() from None
    meta = tree.meta
    try:
        lo = at_start[meta.start_pos]
        hi = at_end[meta.end_pos]
    except (KeyError, AttributeError):
        raise _Inconsistent() from None
    if tree.data == ATOM_KIND:
        return (ATOM_KIND, lo, hi)
    return (tree.data, lo, hi) + tuple(_skeleton(c, at_start, at_end) for c in tree.children)


def _count_atoms(node) -> int:
    if type(node) is int:
        return 0
    if node[0] == ATOM_KIND:
        return 1
    return sum(_count_atoms(c) for c in node[3:])


def _shape_skeleton(tree, shape: str, a: int, b: int, ks: list[int], ke: list[int],
                    toks: _Tokens):
    """The cacheable skeleton of a parsed chunk (shape positions relative to ``a``),
    or ``None`` if the tree does not fit the shape."""
    S, E = toks.starts, toks.ends
    at_start = {S[ks[k]]: k - a for k in range(a, b)}
    at_end = {E[ke[k]]: k - a for k in range(a, b)}
    try:
        skel = tuple(_skeleton(r, at_start, at_end) for r in tree.children)
    except _Inconsistent:
        return None
    n_atoms = shape.count("A", a, b)
    if sum(_count_atoms(r) for r in skel) != n_atoms or not _atoms_folded(skel, shape, a):
        return None
    return skel


def _atoms_folded(node, shape: str, a: int) -> bool:
    if type(node) is int:
        return True
    if node and type(node[0]) is tuple:  # a tuple of rules
        return all(_atoms_folded(r, shape, a) for r in node)
    if node[0] == ATOM_KIND:
        return node[1] == node[2] and shape[a + node[1]] == "A"
    return all(_atoms_folded(c, shape, a) for c in node[3:])


class _Driver:
    """LALR(1) over lark's own parse table, building skeletons directly.

    It mirrors lark's tree builder (``?rule`` with one child inlined, ``_rule``
    and ``__star`` helpers spliced into their parent, anonymous tokens filtered,
    a node's span from its first to its last token) but makes tuples instead of
    trees; an ``atom`` becomes ``("atom", first, last)``. A test checks it
    against lark's trees. It only says *whether* a chunk parses; the diagnostic
    for one that does not comes from lark.
    """

    def __init__(self):
        from lark.parsers.lalr_analysis import Shift

        inner = _parser().parser.parser.parser
        table = inner.parse_table
        chars = _spec().code
        self.end_code = "\x00"
        self.start = table.start_states["start"]
        self.end = table.end_states["start"]
        infos: dict = {}
        rows = {}
        for state, acts in table.states.items():
            row = {}
            for term, (action, arg) in acts.items():
                term = str(term)  # lark's names are Tokens: slow to compare
                if term == "$END":
                    term = self.end_code
                elif term in chars:
                    term = chars[term]  # terminals by their one-character code
                if action is Shift:
                    row[term] = (True, arg)
                else:
                    info = infos.get(id(arg))
                    if info is None:
                        info = infos[id(arg)] = self._rule_info(arg)
                    row[term] = (False, info)
            rows[state] = row
        self.rows = rows
        codes = set(chars.values()) | {self.end_code}
        if any(str(r.origin.name) in codes for r in _parser().rules):  # pragma: no cover
            raise RuntimeError("a grammar rule is named like a token code")

    @staticmethod
    def _rule_info(rule):
        opts = rule.options
        keep = opts.keep_all_tokens
        include = tuple((i, not sym.is_term and sym.name.startswith("_"))
                        for i, sym in enumerate(rule.expansion)
                        if keep or not (sym.is_term and sym.filter_out))
        name = str(rule.alias or opts.template_source or rule.origin.name)
        expand1 = bool(opts.expand1 and not rule.alias)
        return (str(rule.origin.name), len(rule.expansion), include, expand1, name, name == ATOM_KIND)

    def run_shape(self, key: str, prefixes: dict):
        """:meth:`run` over a chunk's *shape*: each folded atom ``A`` is fed as the
        tokens of a one-argument atom, the others as their own token.

        An atom parses the same way whatever its arguments (its value is
        ``("atom", first, last)``, one shape position), so the skeleton is the one
        the chunk's own tokens give. The parser state after each shape position
        depends only on the shape up to it: ``prefixes`` keeps it for every prefix
        parsed so far (the first ``_PREFIX_MAX`` positions), and a shape resumes
        from its longest known prefix.
        """
        rows = self.rows
        end = self.end
        end_code = self.end_code
        n = len(key)
        k0 = min(n, _PREFIX_MAX)
        while k0 > 0:
            snap = prefixes.get(key[:k0])
            if snap is not None:
                states, values = list(snap[0]), list(snap[1])
                break
            k0 -= 1
        else:
            states, values = [self.start], []
        types: list[str] = []
        positions: list[int] = []
        marks: list[int] = []  # after shifting this token, shape position k is complete
        for k in range(k0, n):
            c = key[k]
            if c == "A":
                types += _ATOM_TOKENS
                positions += (k, k, k, k)
                marks += (-1, -1, -1, k)
            else:
                types.append(c)
                positions.append(k)
                marks.append(k)
        keep = len(prefixes) < _CACHE_LIMIT
        m = len(types)
        i = 0
        while True:
            typ = types[i] if i < m else end_code
            act = rows[states[-1]].get(typ)
            if act is None:
                return None
            shift, arg = act
            if shift:
                if i >= m:  # pragma: no cover - lark never shifts $END
                    return None
                states.append(arg)
                values.append(positions[i])
                k = marks[i]
                i += 1
                if keep and 0 <= k < _PREFIX_MAX:
                    p = key[:k + 1]
                    if p not in prefixes:
                        prefixes[p] = (tuple(states), tuple(values))
                continue
            origin, size, include, expand1, name, is_atom = arg
            s = values[-size:]
            del states[-size:]
            del values[-size:]
            first, last = s[0], s[-1]
            lo = first if type(first) is int else first[1]
            hi = last if type(last) is int else last[2]
            if is_atom:
                value = (ATOM_KIND, lo, hi)
            else:
                kids: list = []
                for j, expand in include:
                    c = s[j]
                    if expand:
                        kids.extend(c[3:])
                    else:
                        kids.append(c)
                if expand1 and len(kids) == 1:
                    value = kids[0]
                else:
                    value = (name, lo, hi, *kids)
            goto = rows[states[-1]].get(origin)
            if goto is None:  # pragma: no cover - a well-formed table always has it
                return None
            states.append(goto[1])
            values.append(value)
            if i >= m and states[-1] == end:
                return tuple(values[-1][3:])


_ATOM_TOKENS = tuple("i(i)")  # a folded atom, as the driver reads it (see _Driver.run_shape)
_PREFIX_MAX = 256


@functools.cache
def _driver() -> _Driver:
    return _Driver()


_CACHE: dict[str, tuple] = {}
_CACHE_LIMIT = 100_000
_PREFIXES: dict[str, tuple] = {}  # shape prefix -> driver stacks after it (see run_shape)


def clear_cache() -> None:
    """Forget the parsed chunk shapes (for benchmarks and tests)."""
    _CACHE.clear()
    _PREFIXES.clear()


def _kind(node) -> str | None:
    return node[0] if type(node) is tuple else None


def _has_kind(node, kinds) -> bool:
    if type(node) is not tuple:
        return False
    if node[0] in kinds:
        return True
    return any(_has_kind(c, kinds) for c in node[3:])


_ATOMIC = ("atom", "special_atom")
_COMPOUND = ("and_", "or_", "implies", "implied_by")


def _is_compound(node) -> bool:
    k = _kind(node)
    return k in _COMPOUND or (k == "paren" and _is_compound(node[3]))


def _has_atom(node) -> bool:
    return _has_kind(node, _ATOMIC)


# ----------------------------------------------------------- logical plans ----
# A logical rule's skeleton, walked once per shape into a flat plan: the rule is then
# built by a loop instead of a recursive walk. A plan exists only where the walk
# cannot fail (the shape is a well-formed logical rule); a failure that depends on
# the tokens (`+X` in a logical atom) is raised by the same atom, in the same order.
class _NoPlan(Exception):
    pass


def _logical_plan(node, shape: str):
    """``(weight, body, head, head_first, arrow, exponent, first, last)`` or ``None``."""
    try:
        return _plan_rule(node, shape)
    except _NoPlan:
        return None


def _plan_rule(node, shape: str):
    kind = node[0]
    kids = node[3:]
    if kind == "weighted_rule":
        sn = kids[0][3]
        weight = (sn[1], sn[2], tuple(sn[3:]))
        expr, rest = kids[1], kids[2:]
    elif kind == "hard_rule":
        weight, expr, rest = None, kids[0], kids[2:]
    else:
        raise _NoPlan()
    exponent = None
    for k in rest:
        if type(k) is not int:
            raise _NoPlan()  # a filter: the generic builder reports it
        if shape[k] == _CODE_CHARS["EXPONENT"]:
            exponent = k
    ek = _kind(expr)
    head_first = False
    arrow = None
    if ek == "implies":
        body, head, arrow = _plan_conj(expr[3]), _plan_disj(expr[5]), expr[4]
    elif ek == "implied_by":
        head, body, arrow = _plan_disj(expr[3]), _plan_conj(expr[5]), expr[4]
        head_first = True
    elif ek == "relation" or (ek == "and_" and not _has_kind(expr, ("or_",))):
        raise _NoPlan()
    else:
        body, head = (), _plan_disj(expr)
    return (weight, body, head, head_first, arrow, exponent, node[1], node[2])


def _plan_conj(node) -> tuple:
    kind = _kind(node)
    if kind == "and_":
        return _plan_conj(node[3]) + _plan_conj(node[5])
    if kind == "paren" and _is_compound(node[3]):
        return _plan_conj(node[3])
    if kind in ("or_", "implies", "implied_by"):
        raise _NoPlan()
    return (_plan_literal(node),)


def _plan_disj(node) -> tuple:
    kind = _kind(node)
    if kind == "or_":
        return _plan_disj(node[3]) + _plan_disj(node[5])
    if kind == "paren" and _is_compound(node[3]):
        return _plan_disj(node[3])
    if kind in ("and_", "implies", "implied_by"):
        raise _NoPlan()
    return (_plan_literal(node),)


def _plan_literal(node) -> tuple:
    lo = node[1]
    negations = 0
    while True:
        kind = _kind(node)
        if kind == "negation":
            negations += 1
            node = node[4]
        elif kind == "paren":
            if negations and _is_compound(node[3]):
                raise _NoPlan()
            node = node[3]
        else:
            break
    if kind == ATOM_KIND:
        return (True, node[1], negations, lo)
    if kind == "special_atom":
        return (False, node, negations, lo)
    raise _NoPlan()


# ------------------------------------------------------------- AST building ----
# An atom with plain arguments is built by a function made for its token types (such as
# `i(i,s,i)`, at most _ATOM_MAX_ARGS arguments): the same objects as _Builder.atom's loop,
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
                lines.append(f"    a{k} = _new(_Const); _cv(a{k}, _unquote(V[t])); _cs(a{k}, sp)")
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
    "_new": object.__new__, "_unquote": None,  # set below, once _unquote is defined
    "_Span": Span, "_ss": _slot_setter(Span, "start"), "_se": _slot_setter(Span, "end"),
    "_Var": ast.Variable, "_vn": _slot_setter(ast.Variable, "name"),
    "_vs": _slot_setter(ast.Variable, "span"),
    "_Const": ast.Constant, "_cv": _slot_setter(ast.Constant, "value"),
    "_cs": _slot_setter(ast.Constant, "span"),
    "_Atom": ast.Atom, "_ap": _slot_setter(ast.Atom, "predicate"),
    "_aa": _slot_setter(ast.Atom, "args"), "_as": _slot_setter(ast.Atom, "span"),
    "_an": _slot_setter(ast.Atom, "name_span"),
} if all("__slots__" in c.__dict__ for c in (Span, ast.Variable, ast.Constant, ast.Atom)) else None


class _Builder:
    """Turns rule skeletons into AST rules, raising :class:`_Failure`.

    Positions in a skeleton are shape positions relative to ``base``; ``ks``/``ke``
    give the first/last token index of each shape position.
    """

    def __init__(self, source: SourceFile, toks: _Tokens):
        self.source = source
        self.C, self.V, self.S, self.E = toks.code, toks.values, toks.starts, toks.ends
        self.name_of = _spec().name_of
        self.base = 0
        self.ks: list[int] | range = range(len(toks))
        self.ke: list[int] | range = self.ks

    # -- positions -------------------------------------------------------------
    def span(self, node) -> Span:
        b = self.base
        if type(node) is int:
            t = self.ks[b + node]
            return _mk_span(self.S[t], self.E[t])
        return _mk_span(self.S[self.ks[b + node[1]]], self.E[self.ke[b + node[2]]])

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
        """Build a logical rule from its plan (see :func:`_logical_plan`)."""
        weight, body, head, head_first, arrow, exponent, first, last = plan
        b, ks, V, S, E = self.base, self.ks, self.V, self.S, self.E
        w = None
        if weight is not None:
            lo, hi, parts = weight
            text = V[ks[b + parts[0]]] if len(parts) == 1 else "".join(V[ks[b + p]] for p in parts)
            w = _mk_number(float(text), text, _mk_span(S[ks[b + lo]], E[self.ke[b + hi]]))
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
            exp_span = _mk_span(S[t], E[t])
        return _mk_logical(w, bd, h, squared, _mk_span(S[ks[b + first]], E[self.ke[b + last]]),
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
                    out.append(_mk_literal(atom, 0, atom.span))
                    continue
            else:
                atom = self.special(x)
            start = S[ks[b + lo]]
            out.append(_mk_literal(atom, negations, _mk_span(start, atom.span.end)))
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
        if _kind(expr) == "relation":
            return self.arithmetic(weight, expr, squared, filters, span, exp_span)
        if filters:
            raise _Failure("PSL014", "filter on a logical rule", self.span(filters[0]),
                           help="filters `{X: ...}` restrict summation variables of arithmetic rules only")
        return self.logical(weight, expr, squared, span, exp_span)

    def weight(self, node) -> ast.Number:
        sn = node[3]
        text = "".join(self.value(t) for t in sn[3:])
        return _mk_number(float(text), text, self.span(sn))

    # -- logical ---------------------------------------------------------------
    def logical(self, weight, expr, squared, span, exp_span) -> ast.LogicalRule:
        kind = _kind(expr)
        if kind == "implies":
            body = self.conjunction(expr[3])
            head = self.disjunction(expr[5])
            arrow = self.value(expr[4])
        elif kind == "implied_by":
            head = self.disjunction(expr[3])
            body = self.conjunction(expr[5])
            arrow = self.value(expr[4])
        else:
            if kind == "and_" and not _has_kind(expr, ("or_",)):
                raise _Failure("PSL003", "a rule without `>>` must be a disjunction", self.span(expr),
                               help="write an implication `A(X) >> B(X)`, or a clause `~A(X) | B(X)`; "
                                    "a bare conjunction is not a PSL rule")
            body, head, arrow = (), self.disjunction(expr), ""
        return _mk_logical(weight, body, head, squared, span, arrow, exp_span)

    def conjunction(self, node) -> tuple[ast.Literal, ...]:
        out: list[ast.Literal] = []
        self._conj(node, out)
        return tuple(out)

    def _conj(self, node, out: list) -> None:
        kind = _kind(node)
        if kind == "and_":
            self._conj(node[3], out)
            self._conj(node[5], out)
            return
        if kind == "paren" and _is_compound(node[3]):
            self._conj(node[3], out)
            return
        if kind == "or_":
            raise _Failure("PSL003", "`|` in a rule body", self.span(node),
                           label="the body must be a conjunction",
                           help="split the rule into one rule per alternative, or move the "
                                "alternatives to the head as negated literals")
        if kind in ("implies", "implied_by"):
            raise _Failure("PSL016", "nested implication", self.span(node),
                           help="a rule has one `>>` (or `<<`)")
        out.append(self.literal(node))

    def disjunction(self, node) -> tuple[ast.Literal, ...]:
        out: list[ast.Literal] = []
        self._disj(node, out)
        return tuple(out)

    def _disj(self, node, out: list) -> None:
        kind = _kind(node)
        if kind == "or_":
            self._disj(node[3], out)
            self._disj(node[5], out)
            return
        if kind == "paren" and _is_compound(node[3]):
            self._disj(node[3], out)
            return
        if kind == "and_":
            raise _Failure("PSL003", "`&` in a rule head", self.span(node),
                           label="the head must be a disjunction",
                           help="use one rule per head atom: `A >> B & C` means `A >> B` and `A >> C`")
        if kind in ("implies", "implied_by"):
            raise _Failure("PSL016", "nested implication", self.span(node),
                           help="a rule has one `>>` (or `<<`)")
        out.append(self.literal(node))

    def literal(self, node) -> ast.Literal:
        if node[0] == ATOM_KIND:  # the common case: a plain atom
            atom = self.atom(node, False)
            return _mk_literal(atom, 0, atom.span)
        negations = 0
        start = self.S[self.ks[self.base + node[1]]]
        while True:
            kind = _kind(node)
            if kind == "negation":
                negations += 1
                node = node[4]
            elif kind == "paren":
                inner = node[3]
                if negations and _is_compound(inner):
                    raise _Failure("PSL010", "negation of a compound formula", self.span(node),
                                   help="negate single atoms: `~(A & B)` is `~A | ~B`; "
                                        "write the rule with the negated atoms")
                node = inner
            else:
                break
        atom = self.atom_like(node, logical=True)
        end = atom.span.end if negations == 0 else max(atom.span.end, self.span(node).end)
        return _mk_literal(atom, negations, _mk_span(start, end))

    def atom_like(self, node, logical: bool) -> ast.AnyAtom:
        kind = _kind(node)
        if kind == ATOM_KIND:
            return self.atom(node, allow_sum=not logical)
        if kind == "special_atom":
            return self.special(node)
        what = {"relation": "a relation", "plus": "`+`", "minus": "`-`", "times": "`*`",
                "divide": "`/`", "number": "a number", "negative_number": "a number",
                "cardinality": "`|X|`", "min_max": "`@Max`/`@Min`"}.get(kind, "this")
        if kind and kind.startswith("coef_"):
            what = "a coefficient"
        raise _Failure("PSL011", f"{what} in a logical rule", self.span(node),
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
                args.append(_mk_var(V[t], _mk_span(S[t], E[t])))
            elif typ == "s":
                args.append(_mk_const(_unquote(V[t]), _mk_span(S[t], E[t])))
            else:  # PLUS IDENT
                span = _mk_span(S[t], E[t + 1])
                if not allow_sum:
                    raise _Failure("PSL011", "summation variable in a logical rule", span,
                                   help="`+X` sums over constants in arithmetic rules only")
                t += 1
                args.append(_mk_sumvar(V[t], span))
            t += 2  # the argument and the `,` (or `)`)
        s0 = S[t0]
        return _mk_atom(V[t0], tuple(args), _mk_span(s0, E[t1]), _mk_span(s0, E[t0]))

    def term(self, node) -> ast.Variable | ast.Constant:
        t = self.tok(node[3])
        span = _mk_span(self.S[t], self.E[t])
        if node[0] == "variable":
            return _mk_var(self.V[t], span)
        return _mk_const(_unquote(self.V[t]), span)

    def special(self, node) -> ast.SpecialAtom:
        left, op, right = node[3:]
        canon = _SPECIAL_OPS[self.value(op)]
        return _mk_special(canon, self.term(left), self.term(right), self.span(node))

    # -- arithmetic ------------------------------------------------------------
    def arithmetic(self, weight, expr, squared, filters, span, exp_span) -> ast.ArithmeticRule:
        lhs_node, rel, rhs_node = expr[3:]
        lhs = self.linear(lhs_node)
        rhs = self.linear(rhs_node)
        if not any(s.atom is not None for s in lhs + rhs):
            raise _Failure("PSL011", "arithmetic rule without an atom", self.span(expr),
                           help="an arithmetic rule compares sums of atoms, such as `A(X) + B(X) <= 1`")
        built = tuple(self.filter(f) for f in filters)
        return _mk_arithmeticrule(weight, lhs, self.value(rel), rhs, squared, built, span, exp_span)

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
                out.append(_mk_summand(_mk_binarycoefficient("/", coef, divisor, tspan), atom, tspan))
                open_ = None

        for sign, term, group, gsign in flat:
            coef, atom, prefixed, tspan, divisor = self.product(term)
            if atom is None:
                if open_ is not None and open_[4] == group:
                    d = open_[3]
                    open_[3] = _mk_binarycoefficient("+" if sign == gsign else "-", d, coef,
                                                     _mk_span(d.span.start, coef.span.end))
                    open_[2] = _mk_span(open_[2].start, tspan.end)
                    continue
                close()
                if pending and group != pending_group:
                    for s, c, sp in pending:
                        out.append(_mk_summand(c if s > 0 else _negate(c), None, sp))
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
                    acc = c if acc is None else _mk_binarycoefficient("+", acc, c, _mk_span(acc.span.start, c.span.end))
                signed = _mk_binarycoefficient("+", acc, signed, _mk_span(acc.span.start, signed.span.end))
                tspan = _mk_span(pending[0][2].start, tspan.end)
                pending = []
            for s, c, sp in pending:
                out.append(_mk_summand(c if s > 0 else _negate(c), None, sp))
            pending = []
            if divisor is not None:
                open_ = [signed, atom, tspan, divisor, group]
            else:
                out.append(_mk_summand(signed, atom, tspan))
        close()
        for s, c, sp in pending:
            out.append(_mk_summand(c if s > 0 else _negate(c), None, sp))
        return tuple(out)

    def _flatten_sum(self, node, sign: int, out: list, groups: list, group: int, gsign: int) -> None:
        kind = _kind(node)
        if kind in ("plus", "minus"):
            self._flatten_sum(node[3], sign, out, groups, group, gsign)
            self._flatten_sum(node[5], sign if kind == "plus" else -sign, out, groups, group, gsign)
        elif kind == "paren" and _has_atom(node[3]) and _kind(node[3]) not in _ATOMIC:
            # `( linear expression )` as an operand: its own group for the greedy rules
            groups[0] += 1
            self._flatten_sum(node[3], sign, out, groups, groups[0], sign)
        else:
            out.append((sign, node, group, gsign))

    def product(self, node):
        """(coefficient, atom | None, coefficient written before the atom?, span, divisor):
        ``coefficient * atom / divisor`` (``divisor`` is ``None`` without a division)."""
        kind = _kind(node)
        span = self.span(node)
        if kind in ("times", "divide"):
            chain = []
            base = node
            while _kind(base) in ("times", "divide"):
                chain.append(("*" if base[0] == "times" else "/", base[5]))
                base = base[3]
            chain.reverse()
            items = [base] + [r for _, r in chain]
            with_atom = [i for i, x in enumerate(items) if _has_atom(x)]
            if not with_atom:
                return self.coefficient(node), None, False, span, None
            k = with_atom[0]
            if k == 0:
                coef, atom, prefixed, _, divisor = self.product(base)
                if divisor is not None:  # pragma: no cover - a product is never an operand here
                    raise _Failure("PSL011", "invalid term", span)
            else:
                op, right = chain[k - 1]
                lc = self.coefficient(base)
                for o, r in chain[:k - 1]:
                    lc = _mk_binarycoefficient(o, lc, self.coefficient(r),
                                               _mk_span(lc.span.start, self.span(r).end))
                if op == "/" and not (_kind(right) or "").startswith("coef_"):
                    raise _Failure("PSL011", "division by an atom", self.span(right),
                                   help="only coefficients can divide: `A(X) / 2`")
                rc, atom, _, _, divisor = self.product(right)
                if atom is None or divisor is not None:  # pragma: no cover - defensive
                    raise _Failure("PSL011", "invalid term", self.span(right))
                prefixed = True
                cspan = _mk_span(span.start, self.span(right).end)
                if op == "*" and isinstance(rc, ast.Number) and rc.value == 1.0 and rc.span.start == rc.span.end:
                    coef = lc
                else:
                    coef = _mk_binarycoefficient(op, lc, rc, cspan)
            rest = chain[k:]
            if not rest:
                return coef, atom, prefixed, span, None
            op, right = rest[0]
            if op != "/":
                raise _Failure("PSL011", "coefficient after an atom", self.span(right),
                               help="write the coefficient first: `2 * A(X)` (or divide: `A(X) / 2`)")
            for o, r in rest:
                if _has_atom(r):
                    if o == "/":
                        raise _Failure("PSL011", "division by an atom", self.span(r),
                                       help="only coefficients can divide: `A(X) / 2`")
                    raise _Failure("PSL011", "coefficient after an atom", self.span(r),
                                   help="write the coefficient first: `2 * A(X)` (or divide: `A(X) / 2`)")
            divisor = self.coefficient(right)
            for o, r in rest[1:]:
                divisor = _mk_binarycoefficient(o, divisor, self.coefficient(r),
                                                _mk_span(divisor.span.start, self.span(r).end))
            return coef, atom, prefixed, span, divisor
        if kind and kind.startswith("coef_"):
            kids = node[3:]
            atom_node = kids[-1]
            head_span = _mk_span(span.start, self.span(atom_node).start)
            if kind == "coef_number":
                coef = self.number(kids[0])
            elif kind == "coef_negative":
                coef = self.number(kids[1], negative=kids[0])
            elif kind == "coef_cardinality":
                coef = _mk_cardinality(self.value(kids[1]),
                                       _mk_span(self.span(kids[0]).start, self.span(kids[2]).end))
            elif kind == "coef_min_max":
                coef = _mk_minmax(self.value(kids[0]), self.coefficient(kids[1]),
                                  self.coefficient(kids[2]), head_span)
            else:  # coef_paren
                coef = self.coefficient(kids[0])
            atom = self.operand_atom(atom_node)
            return coef, atom, True, span, None
        if kind in ("atom", "special_atom", "paren") and _has_atom(node):
            return (_mk_number(1.0, "1", _mk_span(span.start, span.start)), self.operand_atom(node), False,
                    span, None)
        if kind == "negation":
            raise _Failure("PSL011", "negation in an arithmetic rule", span,
                           help="use `1 - A(X)` for the complement of an atom in arithmetic")
        return self.coefficient(node), None, False, span, None

    def operand_atom(self, node) -> ast.AnyAtom:
        while _kind(node) == "paren":
            node = node[3]
        kind = _kind(node)
        if kind == ATOM_KIND:
            return self.atom(node, allow_sum=True)
        if kind == "special_atom":
            return self.special(node)
        raise _Failure("PSL011", "expected an atom", self.span(node),
                       help="a term of a sum is `coefficient * Atom(...)` or a coefficient")

    def number(self, pos: int, negative: int | None = None) -> ast.Number:
        text = self.value(pos)
        end = self.span(pos).end
        start = self.span(negative).start if negative is not None else self.span(pos).start
        value = float(text)
        if negative is not None:
            value, text = -value, "-" + text
        return _mk_number(value, text, _mk_span(start, end))

    def coefficient(self, node) -> ast.Coefficient:
        kind = _kind(node)
        span = self.span(node)
        if kind in ("number", "negative_number"):
            if kind == "number":
                return self.number(node[3])
            return self.number(node[4], negative=node[3])
        if kind == "cardinality":
            return _mk_cardinality(self.value(node[4]), span)
        if kind == "min_max":
            kids = node[3:]
            return _mk_minmax(self.value(kids[0]), self.coefficient(kids[1]),
                              self.coefficient(kids[2]), span)
        if kind == "paren":
            return self.coefficient(node[3])
        if kind in ("plus", "minus", "times", "divide"):
            op = {"plus": "+", "minus": "-", "times": "*", "divide": "/"}[kind]
            return _mk_binarycoefficient(op, self.coefficient(node[3]), self.coefficient(node[5]), span)
        if kind in ("atom", "special_atom"):
            raise _Failure("PSL011", "atom where a coefficient is expected", span,
                           help="coefficients are numbers, `|X|`, `@Max[a, b]`, `@Min[a, b]`")
        raise _Failure("PSL011", "invalid arithmetic expression", span,
                       help="an arithmetic rule is a linear sum: `2 * A(X) + B(X) <= 1`")

    # -- filters ----------------------------------------------------------------
    def filter(self, node) -> ast.Filter:
        var = node[3]
        formula = self.filter_formula(node[4])
        return _mk_filter(self.value(var), self.span(var), formula, self.span(node))

    def filter_formula(self, node) -> ast.FilterFormula:
        kind = _kind(node)
        span = self.span(node)
        if kind == "and_":
            return _mk_filterand((self.filter_formula(node[3]), self.filter_formula(node[5])), span)
        if kind == "or_":
            return _mk_filteror((self.filter_formula(node[3]), self.filter_formula(node[5])), span)
        if kind == "negation":
            inner = node[4]
            while _kind(inner) == "paren":
                inner = inner[3]
            if _kind(inner) in ("and_", "or_"):
                raise _Failure("PSL010", "negation of a compound formula", span,
                               help="negate single atoms in a filter: `~(A & B)` is `~A | ~B`")
            return _mk_filternot(self.filter_formula(node[4]), span)
        if kind == "paren":
            return self.filter_formula(node[3])
        if kind == ATOM_KIND:
            return self.atom(node, allow_sum=False)
        if kind == "special_atom":
            return self.special(node)
        raise _Failure("PSL011", "invalid filter", span,
                       help="a filter is a formula of atoms with `&`, `|` and `~`: `{X: Cat(X) & ~Old(X)}`")


_SPECIAL_OPS = {"==": "==", "!=": "!=", "~=": "!=", "-": "!=", "%": "%", "^": "%"}


def _negate(c: ast.Coefficient) -> ast.Coefficient:
    if isinstance(c, ast.Number):
        text = c.text[1:] if c.text.startswith("-") else "-" + c.text
        return _mk_number(-c.value, text, c.span)
    return _mk_binarycoefficient("*", _mk_number(-1.0, "-1", c.span), c, c.span)


_ESCAPES = {"\\": "\\", "'": "'", '"': '"', "t": "\t", "n": "\n", "r": "\r"}
# a quoted constant with any escapes: tells a bad escape from a missing quote
_LOOSE_STRING = re.compile(r"'(?:\\.|[^\\'])*'" "|" r'"(?:\\.|[^\\"])*"', re.S)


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


if _ATOM_ENV is not None:
    _ATOM_ENV["_unquote"] = _unquote


# -------------------------------------------------------------------- entry ----
def parse_source(source: SourceFile) -> tuple[ast.Program, list[Diagnostic]]:
    """Parse a source file; returns the program (good rules only) and all diagnostics."""
    with gc_paused():  # the AST is a large acyclic structure
        return _parse_source(source)


def _parse_source(source: SourceFile) -> tuple[ast.Program, list[Diagnostic]]:
    diags: list[Diagnostic] = []
    comments: list[ast.Comment] = []
    toks = _lex(source, diags, comments)
    lex_errors = [d.span.start for d in diags]
    builder = _Builder(source, toks)
    rules: list[ast.Rule] = []
    shape, ks, ke = _fold_atoms(toks)
    cuts = _chunk_bounds(shape, ks, toks)
    cache = _CACHE
    identity = builder.ks
    for a, b in zip(cuts, cuts[1:]):
        key = shape[a:b]
        skel = cache.get(key)
        if skel is None:
            skel = _parse_shape(shape, a, b, ks, ke, toks)
            if skel is None:
                chunk = toks.lark(ks[a], ke[b - 1] + 1)
                tree, err, at = _parse_chunk(source, chunk)
                if err is not None:
                    split = _split_juxtaposed(source, toks, builder, chunk)
                    if split is not None:
                        rules.extend(split)
                    else:
                        _recover(source, toks, builder, chunk, err, at, lex_errors, rules, diags)
                else:  # pragma: no cover - the driver and lark agree (tested)
                    _build_tree(source, toks, builder, tree, rules, diags)
                continue
            skel = (skel, tuple(_logical_plan(r, key) for r in skel))
            if len(cache) < _CACHE_LIMIT:
                cache[key] = skel
        builder.base, builder.ks, builder.ke = a, ks, ke
        chunk_rules, chunk_diags = [], []
        for node, plan in zip(*skel):
            try:
                chunk_rules.append(builder.planned(plan) if plan is not None else builder.rule(node))
            except _Failure as f:
                chunk_diags.append(f.diagnostic(source))
        builder.base, builder.ks, builder.ke = 0, identity, identity
        split = _split_juxtaposed(source, toks, builder, toks.lark(ks[a], ke[b - 1] + 1)) if chunk_diags else None
        if split is not None:
            rules.extend(split)
        else:
            rules.extend(chunk_rules)
            diags.extend(chunk_diags)
    if not rules and not diags:
        stripped = source.text.strip()
        what = "is empty" if not stripped else "holds only comments"
        diags.append(Diagnostic("PSL009", f"file {what}: no rules", source=source,
                                span=Span(0, min(len(source.text), 1)),
                                help="a rule file needs at least one rule, such as "
                                     "`1.0: A(X) >> B(X) ^2`"))
    comments.sort(key=lambda c: c.span.start)
    return ast.Program(tuple(rules), tuple(comments), source), diags


def _parse_shape(shape: str, a: int, b: int, ks, ke, toks: _Tokens):
    """Parse the tokens of shape positions ``a:b`` with the driver; the skeleton uses
    shape positions relative to ``a``."""
    return _driver().run_shape(shape[a:b], _PREFIXES)


def _build_tree(source, toks: _Tokens, builder: _Builder, tree, rules: list, diags: list) -> None:
    """Build the rules of a lark tree in token space (no caching)."""
    S, E = toks.starts, toks.ends
    lo = _index_of_start(toks, tree.meta.start_pos) if not tree.meta.empty else 0
    hi = _index_of_start(toks, tree.meta.end_pos, ends=True) if not tree.meta.empty else -1
    at_start = {S[i]: i for i in range(lo, hi + 1)}
    at_end = {E[i]: i for i in range(lo, hi + 1)}
    for r in tree.children:
        try:
            node = _skeleton(r, at_start, at_end)
        except _Inconsistent:  # pragma: no cover - lark positions always match the tokens
            raise RuntimeError("internal error: parse tree does not match its tokens") from None
        try:
            rules.append(builder.rule(node))
        except _Failure as f:
            diags.append(f.diagnostic(source))


def _index_of_start(toks: _Tokens, pos: int, ends: bool = False) -> int:
    import bisect

    if ends:
        return bisect.bisect_left(toks.ends, pos)
    return bisect.bisect_left(toks.starts, pos)


def _split_juxtaposed(source, toks: _Tokens, builder: _Builder, chunk: list) -> list | None:
    """Two rules that LALR(1) reads as one: a weighted rule ending in a number or ``)``
    followed, on the next line, by a rule without a weight (``1: A(X) = 2`` ⏎ ``B(X) >> C(X) .``).
    The whole reads as a juxtaposed coefficient (``2 B(X)``), which then does not parse or
    is not a valid rule; the reference (ANTLR's ALL(*)) reads the two rules. Returns their
    rules when cutting at such a line break gives two valid rules, else ``None``."""
    if len(chunk) < 4 or chunk[0].type != "NUMBER" or chunk[1].type != "COLON":
        return None
    text = source.text
    for k in range(3, len(chunk)):
        if chunk[k - 1].type not in ("NUMBER", "RPAR") or chunk[k].type not in _RULE_STARTS:
            continue
        if "\n" not in text[chunk[k - 1].end_pos:chunk[k].start_pos]:
            continue
        out, failures = [], []
        for part in (chunk[:k], chunk[k:]):
            tree, err, _ = _parse_chunk(source, part)
            if err is not None:
                break
            _build_tree(source, toks, builder, tree, out, failures)
        else:
            if not failures:
                return out
    return None


def _recover(source, toks, builder, chunk, err, at, lex_errors, rules, diags) -> None:
    """Report a chunk that does not parse, and parse what is around the error."""
    text = source.text
    first = True
    pending = [chunk]
    while pending:
        chunk = pending.pop()
        if first:
            tree, first = None, False
        else:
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
        _build_tree(source, toks, builder, tree, rules, diags)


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
