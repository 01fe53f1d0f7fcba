"""pslc diagnostics and spans as protocol values."""

from __future__ import annotations

import os
from pathlib import Path

from lsprotocol import types as lsp

from pslc.diagnostics import Diagnostic, Severity
from pslc.lsp.text import LineIndex
from pslc.source import Span

_SEVERITY = {Severity.ERROR: lsp.DiagnosticSeverity.Error,
             Severity.WARNING: lsp.DiagnosticSeverity.Warning,
             Severity.INFO: lsp.DiagnosticSeverity.Information}
# faded in the editor: the text has no effect
_UNNECESSARY = {"PSL202", "PSL207"}


def codes_url(base: str | None = None) -> str:
    """Where ``docs/codes.md`` is: ``base`` (``initializationOptions.codesUrl``), else the
    checkout's own file beside the package, else the project's published page."""
    if base:
        return base
    here = Path(__file__).resolve().parents[2] / "docs" / "codes.md"
    if here.is_file():
        return here.as_uri()
    return "https://pslc.invalid/docs/codes.md"


def code_href(code: str, base: str) -> str:
    return f"{base}#{code.lower()}"


def to_range(index: LineIndex, span: Span) -> lsp.Range:
    l0, c0 = index.position(span.start)
    l1, c1 = index.position(span.end)
    return lsp.Range(lsp.Position(l0, c0), lsp.Position(l1, c1))


def line_range(index: LineIndex | None, line: int | None, column: int | None) -> lsp.Range:
    """The range of a 1-based line/column: to the end of its word, or the whole line."""
    if line is None:
        return lsp.Range(lsp.Position(0, 0), lsp.Position(0, 0))
    l0 = max(0, line - 1)
    if index is None:
        c0 = max(0, (column or 1) - 1)
        return lsp.Range(lsp.Position(l0, c0), lsp.Position(l0, c0 + 1))
    l0 = min(l0, index.n_lines - 1)
    text = index.line_text(l0)
    start = max(0, (column or 1) - 1) if column else len(text) - len(text.lstrip())
    start = min(start, len(text))
    end = start
    while end < len(text) and not text[end].isspace():
        end += 1
    if column is None or end == start:
        end = len(text)
    s = index.position(index.starts[l0] + start)
    e = index.position(index.starts[l0] + end)
    return lsp.Range(lsp.Position(*s), lsp.Position(*e))


def diagnostic_file(d: Diagnostic) -> str | None:
    return d.source.name if d.source is not None else d.path


def to_lsp(d: Diagnostic, index: LineIndex, href_base: str, uri_of=None,
           index_of=None) -> lsp.Diagnostic:
    """One diagnostic; ``index`` is the line index of the file it belongs to.

    ``uri_of(name)`` gives the URI of a file name (for labels in other files) and
    ``index_of(name)`` its line index.
    """
    if d.source is not None and d.span is not None:
        rng = to_range(index, d.span)
    else:
        rng = line_range(index, d.line, d.column)
    message = d.message
    if d.help:
        message += f"\nhelp: {d.help}"
    for note in d.notes:
        message += f"\nnote: {note}"
    related = []
    if uri_of is not None:
        for lab in d.labels:
            src = lab.source or d.source
            if src is None:
                continue
            lab_index = index if src is d.source else (index_of(src.name) if index_of else None)
            if lab_index is None:
                continue
            related.append(lsp.DiagnosticRelatedInformation(
                lsp.Location(uri_of(src.name), to_range(lab_index, lab.span)), lab.message or d.label))
    tags = [lsp.DiagnosticTag.Unnecessary] if d.code in _UNNECESSARY else None
    return lsp.Diagnostic(
        range=rng, message=message, severity=_SEVERITY[d.severity], code=d.code, source="pslc",
        code_description=lsp.CodeDescription(href=code_href(d.code, href_base)),
        related_information=related or None, tags=tags,
        data={"code": d.code, "name": d.name, "label": d.label})


def same_file(a: str | None, b: str | None) -> bool:
    if a is None or b is None:
        return False
    if a == b:
        return True
    try:
        return os.path.normpath(os.path.abspath(a)) == os.path.normpath(os.path.abspath(b))
    except (TypeError, ValueError):  # pragma: no cover
        return False
