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
   lark's LALR table (:class:`~pslc.syntax.shapes.Driver`, resuming from the longest shape prefix
   parsed before); the result is a *skeleton* (nested tuples whose leaves are
   positions in the shape) that every later chunk of that shape reuses with
   its own tokens. Only successful parses are cached: a chunk that does not
   parse always goes through lark, so diagnostics are exactly lark's;
4. turn each skeleton into AST rules (:class:`~pslc.syntax.arith.Builder`), checking the shape
   the reference grammar imposes.

The steps live in :mod:`~pslc.syntax.lexer`, :mod:`~pslc.syntax.shapes`,
:mod:`~pslc.syntax.diagnose` and :mod:`~pslc.syntax.builder` / :mod:`~pslc.syntax.arith`;
this module chains them. Only :mod:`pslc.syntax.grammar` reads lark internals.
"""


from __future__ import annotations

from pslc._gc import gc_paused
from pslc.diagnostics import Diagnostic
from pslc.errors import ParseError
from pslc.source import SourceFile, Span
from pslc.syntax import ast
from pslc.syntax.arith import Builder
from pslc.syntax.builder import Failure
from pslc.syntax.diagnose import RULE_STARTS, parse_chunk, split_around
from pslc.syntax.lexer import Tokens, lex
from pslc.syntax.plans import logical_plan
from pslc.syntax.shapes import Inconsistent, ShapeCache, chunk_bounds, driver, fold_atoms, skeleton


# -------------------------------------------------------------------- entry ----
class Parser:
    """A parser with its own cache of chunk shapes; :func:`parse_source` and :func:`parse`
    share one (the cache only makes parsing faster, never different)."""

    def __init__(self) -> None:
        self.shapes = ShapeCache()

    def parse_source(self, source: SourceFile) -> tuple[ast.Program, list[Diagnostic]]:
        """Parse a source file; returns the program (good rules only) and all diagnostics."""
        with gc_paused():  # the AST is a large acyclic structure
            return _parse_source(source, self.shapes)

    def clear_cache(self) -> None:
        self.shapes.clear()


_SHARED = Parser()


def parse_source(source: SourceFile) -> tuple[ast.Program, list[Diagnostic]]:
    """Parse a source file; returns the program (good rules only) and all diagnostics."""
    return _SHARED.parse_source(source)


def clear_cache() -> None:
    """Forget the shared parser's chunk shapes (for benchmarks and tests)."""
    _SHARED.clear_cache()


def _parse_source(source: SourceFile, shapes: ShapeCache) -> tuple[ast.Program, list[Diagnostic]]:
    diags: list[Diagnostic] = []
    comments: list[ast.Comment] = []
    spaced: list[Span] = []
    toks = lex(source, diags, comments, spaced)
    lex_errors = [d.span.start for d in diags]
    builder = Builder(source, toks)
    rules: list[ast.Rule] = []
    shape, ks, ke = fold_atoms(toks)
    cuts = chunk_bounds(shape, ks, toks)
    cache = shapes.skeletons
    identity = builder.ks
    for a, b in zip(cuts, cuts[1:]):
        key = shape[a:b]
        skel = cache.get(key)
        if skel is None:
            skel = parse_shape(key, shapes)
            if skel is None:
                chunk = toks.lark(ks[a], ke[b - 1] + 1)
                tree, err, at = parse_chunk(source, chunk)
                if err is not None:
                    split = _split_juxtaposed(source, toks, builder, chunk)
                    if split is not None:
                        rules.extend(split)
                    else:
                        _recover(source, toks, builder, chunk, err, at, lex_errors, rules, diags)
                else:  # pragma: no cover - the driver and lark agree (tested)
                    _build_tree(source, toks, builder, tree, rules, diags)
                continue
            skel = (skel, tuple(logical_plan(r, key) for r in skel))
            if len(cache) < ShapeCache.limit:
                cache[key] = skel
        builder.base, builder.ks, builder.ke = a, ks, ke
        chunk_rules, chunk_diags = [], []
        for node, plan in zip(*skel):
            try:
                chunk_rules.append(builder.planned(plan) if plan is not None else builder.rule(node))
            except Failure as f:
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
    return ast.Program(tuple(rules), tuple(comments), source, tuple(spaced)), diags


def parse_shape(key: str, shapes: ShapeCache):
    """The skeleton of a chunk of shape ``key`` (positions relative to the chunk), or
    ``None`` when the driver does not parse it (or is not there)."""
    d = driver()
    return d.run_shape(key, shapes.prefixes) if d is not None else None


def _build_tree(source, toks: Tokens, builder: Builder, tree, rules: list, diags: list) -> None:
    """Build the rules of a lark tree in token space (no caching)."""
    S, E = toks.starts, toks.ends
    lo = _index_of_start(toks, tree.meta.start_pos) if not tree.meta.empty else 0
    hi = _index_of_start(toks, tree.meta.end_pos, ends=True) if not tree.meta.empty else -1
    at_start = {S[i]: i for i in range(lo, hi + 1)}
    at_end = {E[i]: i for i in range(lo, hi + 1)}
    for r in tree.children:
        try:
            node = skeleton(r, at_start, at_end)
        except Inconsistent:  # pragma: no cover - lark positions always match the tokens
            raise RuntimeError("internal error: parse tree does not match its tokens") from None
        try:
            rules.append(builder.rule(node))
        except Failure as f:
            diags.append(f.diagnostic(source))


def _index_of_start(toks: Tokens, pos: int, ends: bool = False) -> int:
    import bisect

    if ends:
        return bisect.bisect_left(toks.ends, pos)
    return bisect.bisect_left(toks.starts, pos)


def _split_juxtaposed(source, toks: Tokens, builder: Builder, chunk: list) -> list | None:
    """Two rules that LALR(1) reads as one: a weighted rule ending in a number or ``)``
    followed, on the next line, by a rule without a weight (``1: A(X) = 2`` ⏎ ``B(X) >> C(X) .``).
    The whole reads as a juxtaposed coefficient (``2 B(X)``), which then does not parse or
    is not a valid rule; the reference (ANTLR's ALL(*)) reads the two rules. Returns their
    rules when cutting at such a line break gives two valid rules, else ``None``."""
    if len(chunk) < 4 or chunk[0].type != "NUMBER" or chunk[1].type != "COLON":
        return None
    text = source.text
    for k in range(3, len(chunk)):
        if chunk[k - 1].type not in ("NUMBER", "RPAR") or chunk[k].type not in RULE_STARTS:
            continue
        if "\n" not in text[chunk[k - 1].end_pos:chunk[k].start_pos]:
            continue
        out, failures = [], []
        for part in (chunk[:k], chunk[k:]):
            tree, err, _ = parse_chunk(source, part)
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
            tree, err, at = parse_chunk(source, chunk)
        if err is not None:
            lo = chunk[0].start_pos
            nl = text.find("\n", chunk[-1].end_pos)
            hi = len(text) if nl == -1 else nl
            if not any(lo <= p <= hi for p in lex_errors):
                diags.append(err)
            # recover: the complete lines before the error, and the lines after it
            before, after = split_around(text, chunk, at)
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
