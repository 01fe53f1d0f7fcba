"""Incremental parsing of large rule documents, for the diagnostics worker.

A change to a 10,000-rule file touches one rule; parsing the whole file again
costs most of an analysis. Here the document is cut into *segments* at lines
that start with a weight (``0.5: ...``, where the parser always starts a new
chunk), each segment's parse is kept, and a change parses again only the
segments it touches.

Offsets: the syntax tree holds absolute character offsets, and a change shifts
every later rule. To keep the kept segments valid without rebuilding them, the
parser sees a *virtual text*: the segments at fixed offsets, each followed by a
run of spaces (its slack, :data:`SLACK` characters at first). A segment that
changes is parsed again in its slot (the text before it replaced by as many
spaces and line breaks, so offsets and line numbers are the virtual text's); a
change that does not fit in its slot lays the whole text out again. The virtual
text has the document's lines (the slack holds no line break), so line numbers
in messages are right, and :class:`VirtualIndex` turns virtual offsets into the
document's positions.

What makes a cut safe (the parse of the pieces is the parse of the whole):

* the line starts with a weight ``-?NUMBER :``, so the parser cuts there too
  (unless the token before is ``-``, which would make it ``-NUMBER :``);
* no token or comment crosses it: a string or a block comment may span lines,
  and a block comment never closed runs to the end of the text (the pieces after
  it, parsed as comment text, would keep that parse once it is closed). A segment
  parsed alone that ends in an unterminated string or comment is not trusted: the
  whole text is laid out again.

A patched region becomes one segment; one that would join more than
:data:`MAX_PIECES` segments of the last layout lays the text out again instead, so
segments that grew together are cut again and a change keeps costing the rules
near it. So does a change in a block comment never closed (it runs to the end:
closing it gives the rules after it back).

Anything else unusual (a file with no rules) also falls back to a full parse.
``tests/test_lsp_incremental.py`` checks, over random edit sequences, that the
diagnostics equal those of a from-scratch analysis.
"""

from __future__ import annotations

import bisect
import itertools
import re
from dataclasses import dataclass, replace

from pslc.diagnostics import Diagnostic
from pslc.source import SourceFile, Span
from pslc.syntax import ast

#: a line where the parser always starts a new rule: a weight, `-?NUMBER :`
_BOUNDARY = re.compile(r"^[ \t]*-?[0-9]+(?:\.[0-9]+)?(?:[eE]-?[0-9]+)?[ \t]*:", re.MULTILINE)
#: spaces kept after each segment for it to grow into
SLACK = 64


@dataclass(slots=True)
class _Seg:
    text: str            # the document's text of the segment
    pad: int             # spaces after it in the virtual text
    rules: tuple
    comments: tuple
    diags: list          # parse diagnostics (virtual offsets)
    spaced: tuple = ()   # operators written as two tokens (``Program.spaced``)
    pieces: int = 1      # the segments of a layout that patches joined into this one
    open: bool = False   # holds a block comment never closed (to the end of the text)


def _unterminated(d: Diagnostic) -> bool:
    return d.code == "PSL006" or (d.code == "PSL005" and d.message == "unterminated string")


def _after_minus(text: str, pos: int) -> bool:
    """Whether the token before the line at ``pos`` may be ``-`` (then ``-NUMBER :``
    starts the rule there, not this line). Blank lines and whole-line comments are
    skipped; a line with a comment and a ``-``, or a block comment's end, counts as
    one (conservative: a cut not made only makes a segment longer)."""
    end = pos - 1
    for _ in range(64):
        start = text.rfind("\n", 0, end) + 1
        line = text[start:end].strip()
        if "\r" in line:  # a lone CR ends a line comment: what follows it is not comment
            return True
        if line and not line.startswith(("//", "#")):
            if "*/" in line:
                return True
            if "//" in line or "#" in line:
                return "-" in line
            return line.endswith("-")
        if start == 0:
            return False
        end = start - 1
    return True


def _is_boundary(text: str, pos: int) -> bool:
    """A candidate cut at ``pos`` (a line start with a weight; no ``-`` before it)."""
    if pos <= 0 or pos >= len(text) or text[pos - 1] != "\n":
        return False
    return _BOUNDARY.match(text, pos) is not None and not _after_minus(text, pos)


class VirtualIndex:
    """The document's positions of virtual offsets and back: a
    :class:`~pslc.lsp.text.LineIndex` (``position``, ``offset``, ``line_text``) for the
    spans of an analysis of the virtual text (the requests' conversions)."""

    __slots__ = ("doc_index", "dstarts", "lengths", "vstarts")

    def __init__(self, doc_index, vstarts, dstarts, lengths):
        self.doc_index, self.vstarts, self.dstarts, self.lengths = doc_index, vstarts, dstarts, lengths

    def doc_offset(self, voffset: int) -> int:
        """The document offset of a virtual offset (the slack maps to its segment's end)."""
        k = max(0, bisect.bisect_right(self.vstarts, voffset) - 1)
        return self.dstarts[k] + min(max(0, voffset - self.vstarts[k]), self.lengths[k])

    def virtual_offset(self, offset: int) -> int:
        """The virtual offset of a document offset."""
        k = max(0, bisect.bisect_right(self.dstarts, offset) - 1)
        return self.vstarts[k] + offset - self.dstarts[k]

    def position(self, voffset: int) -> tuple[int, int]:
        return self.doc_index.position(self.doc_offset(voffset))

    def offset(self, line: int, character: int) -> int:
        """The virtual offset of a 0-based position of the document."""
        return self.virtual_offset(self.doc_index.offset(line, character))

    def line_text(self, line: int) -> str:
        return self.doc_index.line_text(line)

    @property
    def n_lines(self) -> int:
        return self.doc_index.n_lines


class IncrementalParser:
    """The segments of one document and their parses; :meth:`update` takes a new text."""

    def __init__(self, name: str):
        self.name = name
        self.text: str | None = None
        self.segs: list[_Seg] = []
        self.dstarts: list[int] = []
        self.vstarts: list[int] = []
        self.source: SourceFile | None = None
        self.program: ast.Program | None = None
        self.diagnostics: list[Diagnostic] = []
        self.full_parses = 0        # layouts from scratch (for tests and the benchmark)
        self.parsed_chars = 0       # characters parsed by the last update
        from pslc.lint.incremental import LintCache
        from pslc.model.resolve import ResolveCache

        #: the resolved rules and the per-rule checks' diagnostics of the unchanged rule
        #: nodes, for the next analysis
        self.resolve_cache = ResolveCache()
        self.lint_cache = LintCache()

    # -- the public step ---------------------------------------------------------
    def update(self, text: str) -> tuple[SourceFile, ast.Program, list[Diagnostic]]:
        """Parse ``text`` (the whole new document), reusing what did not change."""
        if self.text is None or not self.segs or text != self.text and not self._patch(text):
            self._layout(text)
        return self.source, self.program, self.diagnostics

    def parse(self, source: SourceFile) -> tuple[ast.Program, list[Diagnostic]]:
        """The hook :func:`pslc.front.front_end` calls (``source`` is :attr:`source`)."""
        return self.program, list(self.diagnostics)

    def index(self, doc_index) -> VirtualIndex:
        return VirtualIndex(doc_index, *self.layout())

    def layout(self) -> tuple[list[int], list[int], list[int]]:
        """Where the segments are now: virtual starts, document starts, lengths (the lists
        are replaced, not changed, by the next update: an analysis keeps its own)."""
        return self.vstarts, self.dstarts, [len(s.text) for s in self.segs]

    # -- from scratch ------------------------------------------------------------
    def _layout(self, text: str) -> None:
        from pslc.syntax.lexer import lex
        from pslc.syntax.parse import parse_source

        self.full_parses += 1
        self.parsed_chars = len(text)
        cuts = [m.start() for m in _BOUNDARY.finditer(text) if _is_boundary(text, m.start())]
        if cuts:  # drop the cuts a token or a comment crosses
            lex_diags: list[Diagnostic] = []
            comments: list[ast.Comment] = []
            toks = lex(SourceFile(self.name, text), lex_diags, comments)
            spans = sorted([(s, e) for s, e in zip(toks.starts, toks.ends)] +
                           [(c.span.start, c.span.end) for c in comments])
            starts = [s for s, _ in spans]
            # the furthest end of the spans so far: a comment never closed runs to the end
            # of the text, and the lexer still reports a `//` comment inside it after it
            reach = list(itertools.accumulate((e for _, e in spans), max))
            kept = []
            for c in cuts:
                i = bisect.bisect_left(starts, c) - 1
                if i < 0 or reach[i] <= c:
                    kept.append(c)
            cuts = kept
        bounds = [0] + cuts + [len(text)]
        segs = [_Seg(text[a:b], SLACK, (), (), []) for a, b in itertools.pairwise(bounds)]
        vtext = self._virtual(segs)
        program, diags = parse_source(SourceFile(self.name, vtext))
        vstarts = _starts(segs)
        for r in program.rules:
            segs[_at(vstarts, r.span.start)].rules += (r,)
        for c in program.comments:
            k = _at(vstarts, c.span.start)
            end = vstarts[k] + len(segs[k].text)
            if c.span.end > end:  # a comment never closed: not into the slack after the text
                c = ast.Comment(c.text[:end - c.span.start], Span(c.span.start, end))
            segs[k].comments += (c,)
        for sp in program.spaced:
            segs[_at(vstarts, sp.start)].spaced += (sp,)
        for d in diags:
            if d.code != "PSL009":
                seg = segs[_at(vstarts, d.span.start if d.span is not None else 0)]
                seg.diags.append(d)
                seg.open |= d.code == "PSL006"
        self.segs = segs
        self._assemble(text)

    # -- one change --------------------------------------------------------------
    def _patch(self, text: str) -> bool:
        """Parse again the segments a change touches; ``False``: lay out from scratch."""
        from pslc.syntax.parse import parse_source

        old, segs, dstarts = self.text, self.segs, self.dstarts
        p = _common_prefix(old, text)
        s = _common_suffix(old, text, p)
        old_end, delta = len(old) - s, len(text) - len(old)
        j = bisect.bisect_right(dstarts, p) - 1
        first_nl = segs[j].text.find("\n")
        if j > 0 and (first_nl < 0 or p <= dstarts[j] + first_nl):
            j -= 1  # the change touches the line that starts segment j: its cut may go
        k = max(j, bisect.bisect_right(dstarts, max(p, old_end - 1)) - 1)
        while k + 1 < len(segs) and not _is_boundary(text, dstarts[k + 1] + delta):
            k += 1  # the next segment no longer starts a rule after this change
        a = dstarts[j]
        b = (dstarts[k + 1] if k + 1 < len(segs) else len(old)) + delta
        region = text[a:b]
        slot = sum(len(g.text) + g.pad for g in segs[j:k + 1])
        pieces = sum(g.pieces for g in segs[j:k + 1])
        if len(region) > slot or pieces > MAX_PIECES or any(g.open for g in segs[j:k + 1]):
            return False
        vstart = self.vstarts[j]
        last = k + 1 == len(segs)
        lines = text.count("\n", 0, a)
        padded = " " * (vstart - lines) + "\n" * lines + region + _tail(region, last)
        program, diags = parse_source(SourceFile(self.name, padded))
        if any(_unterminated(d) for d in diags):
            return False
        self.parsed_chars = len(region)
        new = _Seg(region, slot - len(region), program.rules, program.comments,
                   [d for d in diags if d.code != "PSL009"], program.spaced, pieces)
        self.segs = segs[:j] + [new] + segs[k + 1:]
        self._assemble(text)
        return True

    # -- the virtual text and the program ------------------------------------------
    @staticmethod
    def _virtual(segs: list[_Seg]) -> str:
        parts = []
        for g in segs:
            parts.append(g.text)
            parts.append(" " * g.pad)
        if segs:
            parts[-1] = _tail(segs[-1].text, True) + " " * segs[-1].pad
        return "".join(parts)

    def _assemble(self, text: str) -> None:
        from pslc.syntax.parse import parse_source

        segs = self.segs
        self.text = text
        self.vstarts = _starts(segs)
        self.dstarts = _dstarts(segs)
        source = SourceFile(self.name, self._virtual(segs))
        rules = tuple(r for g in segs for r in g.rules)
        comments = tuple(c for g in segs for c in g.comments)
        spaced = tuple(sp for g in segs for sp in g.spaced)
        diags = [_rebind(d, source) for g in segs for d in g.diags]
        if not rules and not diags:  # no rules: the parser's own note (PSL009)
            diags = [_rebind(d, source) for d in parse_source(SourceFile(self.name, text))[1]]
        self.source = source
        self.program = ast.Program(rules, comments, source, spaced)
        self.diagnostics = diags


#: a patch that would join more of a layout's segments than this lays the text out
#: again instead: a patched region stays one segment, and segments that grew together (a
#: change on a segment's first line joins it to the one before) would make every later
#: change there parse them all again
MAX_PIECES = 16


def _tail(text: str, last: bool) -> str:
    """What follows the last segment before its slack: a line break if it has none
    (so that a line comment at the end does not take the slack in)."""
    return "\n" if last and not text.endswith("\n") else ""


def _starts(segs: list[_Seg]) -> list[int]:
    out, pos = [], 0
    for g in segs:
        out.append(pos)
        pos += len(g.text) + g.pad
    return out


def _dstarts(segs: list[_Seg]) -> list[int]:
    out, pos = [], 0
    for g in segs:
        out.append(pos)
        pos += len(g.text)
    return out


def _at(starts: list[int], offset: int) -> int:
    return max(0, bisect.bisect_right(starts, offset) - 1)


def _rebind(d: Diagnostic, source: SourceFile) -> Diagnostic:
    """``d`` on the current virtual text (its line numbers are computed from it)."""
    if d.source is None or d.source is source:
        return d
    old = d.source
    labels = tuple(replace(lab, source=source) if lab.source is old else lab for lab in d.labels)
    return replace(d, source=source, labels=labels)


def _common_prefix(a: str, b: str) -> int:
    """The length of the common prefix of ``a`` and ``b`` (by halving: C-speed compares)."""
    lo, hi = 0, min(len(a), len(b))
    while lo < hi:
        mid = (lo + hi + 1) // 2
        if a[lo:mid] == b[lo:mid]:
            lo = mid
        else:
            hi = mid - 1
    return lo


def _common_suffix(a: str, b: str, prefix: int) -> int:
    """The length of the common suffix, not overlapping the first ``prefix`` characters."""
    lo, hi = 0, min(len(a), len(b)) - prefix
    la, lb = len(a), len(b)
    while lo < hi:
        mid = (lo + hi + 1) // 2
        if a[la - mid:la - lo] == b[lb - mid:lb - lo]:
            lo = mid
        else:
            hi = mid - 1
    return lo


__all__ = ["SLACK", "IncrementalParser", "Span", "VirtualIndex"]
