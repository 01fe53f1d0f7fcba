"""Diagnostics as values, and their renderers (full, concise, json, sarif).

Stages return or raise diagnostics; only the CLI prints them.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, fields
from typing import Sequence

from pslc.codes import Severity, lookup
from pslc.source import SourceFile, Span


@dataclass(frozen=True, slots=True)
class Label:
    """A secondary span with a short message (rendered with ``-`` under it)."""

    span: Span
    message: str = ""
    source: SourceFile | None = None


@dataclass(frozen=True)
class Diagnostic:
    """One finding: a stable code, a message, a location and a hint.

    The location is a ``(source, span)`` pair for rule text, or an explicit
    ``path``/``line``/``column`` for data files, where keeping the whole text
    would be wasteful.
    """

    code: str
    message: str
    severity: Severity | None = None
    source: SourceFile | None = None
    span: Span | None = None
    label: str = ""
    labels: tuple[Label, ...] = ()
    help: str | None = None
    notes: tuple[str, ...] = ()
    path: str | None = None
    line: int | None = None
    column: int | None = None

    def __post_init__(self) -> None:
        if self.severity is None:
            object.__setattr__(self, "severity", _severity_of(self.code))

    # -- location ---------------------------------------------------------
    @property
    def file(self) -> str | None:
        return self.source.name if self.source is not None else self.path

    @property
    def name(self) -> str:
        code = lookup(self.code)
        return code.name if code else ""

    def location(self) -> tuple[int | None, int | None, int | None, int | None]:
        """(line, column, end_line, end_column), 1-based; ``None`` where unknown."""
        if self.source is not None and self.span is not None:
            line, col = self.source.line_col(self.span.start)
            end_line, end_col = self.source.line_col(self.span.end)
            return line, col, end_line, end_col
        return self.line, self.column, self.line, self.column

    def one_line(self) -> str:
        return render_concise(self)


def sort_key(d: Diagnostic) -> tuple:
    """``(file, line, column, code)``: the order diagnostics are reported in."""
    source = d.source
    if source is not None:
        span = d.span
        if span is not None:  # as ``d.location()``, without the end position
            line, col = source.line_col(span.start)
            return (source.name or "", line, col, d.code)
        return (source.name or "", d.line or 0, d.column or 0, d.code)
    return (d.path or "", d.line or 0, d.column or 0, d.code)


_FIELDS = ("code", "message", "severity", "source", "span", "label", "labels", "help", "notes",
           "path", "line", "column")


_SEVERITY: dict[str, Severity] = {}


def _severity_of(code: str) -> Severity:
    """The severity ``Diagnostic.__post_init__`` gives ``code`` (memoised)."""
    sev = _SEVERITY.get(code)
    if sev is None:
        found = lookup(code)
        sev = found.severity if found else Severity.ERROR
        if len(_SEVERITY) < 4096:
            _SEVERITY[code] = sev
    return sev


def make_diagnostic(code: str, message: str, source: SourceFile | None, span: Span | None,
                    label: str = "", labels: tuple[Label, ...] = (), help: str | None = None,
                    notes: tuple[str, ...] = ()) -> Diagnostic:
    """``Diagnostic(code, message, source=source, span=span, label=..., labels=..., help=...,
    notes=...)``: the same object, built without the frozen dataclass's per-field
    ``__setattr__`` calls (the linter makes tens of thousands)."""
    if not _PLAIN_FIELDS:  # pragma: no cover - only if the fields change
        return Diagnostic(code, message, source=source, span=span, label=label, labels=labels,
                          help=help, notes=notes)
    d = _new_object(Diagnostic)
    d.__dict__.update({"code": code, "message": message, "severity": _severity_of(code),
                       "source": source, "span": span, "label": label, "labels": labels,
                       "help": help, "notes": notes, "path": None, "line": None, "column": None})
    return d


def with_source(d: Diagnostic, source: SourceFile) -> Diagnostic:
    """``d`` with ``source`` in place of its source (and of its labels' that share it): the
    same offsets in another text (the language server's virtual texts)."""
    old = d.source
    if old is source:
        return d
    labels = d.labels
    if labels:
        labels = tuple(Label(lab.span, lab.message, source) if lab.source is old and old is not None
                       else lab for lab in labels)
    if not _PLAIN_FIELDS:  # pragma: no cover - only if the fields change
        from dataclasses import replace

        return replace(d, source=source, labels=labels)
    moved = _new_object(Diagnostic)
    fields = dict(d.__dict__)
    fields["source"], fields["labels"] = source, labels
    moved.__dict__.update(fields)
    return moved


_new_object = object.__new__
# make_diagnostic writes the instance dict: the fields must be these, and not slots
_PLAIN_FIELDS = (tuple(f.name for f in fields(Diagnostic)) == _FIELDS
                 and "__slots__" not in Diagnostic.__dict__)


# -- renderers ------------------------------------------------------------------
def render_concise(d: Diagnostic) -> str:
    line, col, _, _ = d.location()
    where = d.file or "<input>"
    if line is not None:
        where += f":{line}"
        if col is not None:
            where += f":{col}"
    sev = "" if d.severity is Severity.ERROR else f"[{d.severity.value}] "
    return f"{where}: {d.code} {sev}{d.message}"


_LONG_LINE = 200   # a source line longer than this is shown as a window around the span
_CONTEXT = 60      # characters shown either side of the span in such a window


def _excerpt(source: SourceFile, span: Span, marker: str, label: str) -> list[tuple[int, str, str]]:
    """Lines of ``span`` with their caret rows: (line number, text, carets). A long line
    is cut to a window around the span (so that many diagnostics on one line of a large
    file cost no more than on many short lines)."""
    l0, c0 = source.line_col(span.start)
    l1, c1 = source.line_col(span.end)
    rows = []
    for ln in range(l0, l1 + 1):
        lo, hi = source.line_bounds(ln)
        start = c0 if ln == l0 else 1
        end = c1 if ln == l1 else hi - lo + 1
        cut = 0
        prefix = suffix = ""
        if hi - lo > _LONG_LINE:
            cut = max(0, start - 1 - _CONTEXT)
            stop = min(hi - lo, max(end - 1, start) + _CONTEXT)
            prefix = "…" if cut > 0 else ""
            suffix = "…" if stop < hi - lo else ""
            hi = lo + stop
        text = prefix + source.text[lo + cut:hi].rstrip("\r\n").expandtabs(1) + suffix
        width = max(1, end - start)
        carets = " " * (start - 1 - cut + len(prefix)) + marker * width
        if ln == l1 and label:
            carets += " " + label
        rows.append((ln, text, carets))
        if ln - l0 >= 4:  # long spans: show the first lines only
            break
    return rows


def render_full(d: Diagnostic) -> str:
    """rustc/ruff-style text with a source excerpt and carets."""
    out = [f"{d.severity.value}[{d.code}]: {d.message}"]
    line, col, _, _ = d.location()
    where = d.file or "<input>"
    if line is not None:
        where += f":{line}:{col or 1}"
    rows: list[tuple[int, str, str]] = []
    if d.source is not None and d.span is not None:
        rows = _excerpt(d.source, d.span, "^", d.label)
        for lab in d.labels:
            src = lab.source or d.source
            if src is d.source:
                rows += _excerpt(src, lab.span, "-", lab.message)
    gutter = len(str(max((r[0] for r in rows), default=line or 1)))
    out.append(f"{' ' * gutter}--> {where}")
    if rows:
        out.append(f"{' ' * gutter} |")
        seen: dict[tuple[int, str], int] = {}
        merged: list[tuple[int, str, list[str]]] = []
        for ln, text, carets in sorted(rows, key=lambda r: r[0]):
            if (ln, text) in seen:  # one line (or one window of a long line) shown once
                merged[seen[ln, text]][2].append(carets)
            else:
                seen[ln, text] = len(merged)
                merged.append((ln, text, [carets]))
        prev = None
        for ln, text, carets_list in merged:
            if prev is not None and ln > prev + 1:
                out.append(f"{' ' * gutter} ...")
            out.append(f"{str(ln).rjust(gutter)} | {text}")
            for carets in carets_list:
                out.append(f"{' ' * gutter} | {carets}")
            prev = ln
        out.append(f"{' ' * gutter} |")
    for lab in d.labels:
        if lab.source is not None and lab.source is not d.source:
            l, c = lab.source.line_col(lab.span.start)
            out.append(f"{' ' * gutter} = note: {lab.message} at {lab.source.name}:{l}:{c}")
    for note in d.notes:
        out.append(f"{' ' * gutter} = note: {note}")
    if d.help:
        out.append(f"help: {d.help}")
    return "\n".join(out)


def to_dict(d: Diagnostic) -> dict:
    line, col, end_line, end_col = d.location()
    labels = []
    for lab in d.labels:
        src = lab.source or d.source
        if src is not None:
            l0, c0 = src.line_col(lab.span.start)
            l1, c1 = src.line_col(lab.span.end)
            labels.append({"message": lab.message, "file": src.name,
                           "start": {"line": l0, "column": c0}, "end": {"line": l1, "column": c1}})
    return {
        "code": d.code,
        "name": d.name,
        "severity": d.severity.value,
        "message": d.message,
        "file": d.file,
        "line": line,
        "column": col,
        "start": {"line": line, "column": col},
        "end": {"line": end_line, "column": end_col},
        "labels": labels,
        "help": d.help,
        "notes": list(d.notes),
    }


def render_json(diags: Sequence[Diagnostic]) -> str:
    return json.dumps([to_dict(d) for d in diags], indent=2)


def render_sarif(diags: Sequence[Diagnostic], tool_version: str = "0") -> str:
    """SARIF 2.1.0 log with one run, rules taken from the code registry."""
    level = {"error": "error", "warning": "warning", "info": "note"}
    rule_ids = sorted({d.code for d in diags})
    rules = []
    for rid in rule_ids:
        code = lookup(rid)
        rules.append({
            "id": rid,
            "name": code.name if code else rid,
            "shortDescription": {"text": code.summary if code else rid},
            "helpUri": f"https://pslc.invalid/codes#{rid.lower()}",
        })
    results = []
    for d in diags:
        line, col, end_line, end_col = d.location()
        loc: dict = {"physicalLocation": {"artifactLocation": {"uri": d.file or "<input>"}}}
        if line is not None:
            region = {"startLine": line, "startColumn": col or 1}
            if end_line is not None:
                region.update({"endLine": end_line, "endColumn": end_col or 1})
            loc["physicalLocation"]["region"] = region
        msg = d.message + (f"\nhelp: {d.help}" if d.help else "")
        results.append({"ruleId": d.code, "ruleIndex": rule_ids.index(d.code),
                        "level": level[d.severity.value], "message": {"text": msg},
                        "locations": [loc]})
    log = {
        "$schema": "https://json.schemastore.org/sarif-2.1.0.json",
        "version": "2.1.0",
        "runs": [{"tool": {"driver": {"name": "pslc", "version": tool_version,
                                      "informationUri": "https://pslc.invalid", "rules": rules}},
                  "results": results}],
    }
    return json.dumps(log, indent=2)


def render(diags: Sequence[Diagnostic], fmt: str = "full") -> str:
    diags = sorted(diags, key=sort_key)
    if fmt == "json":
        return render_json(diags)
    if fmt == "sarif":
        from pslc import __version__

        return render_sarif(diags, __version__)
    if fmt == "concise":
        return "\n".join(render_concise(d) for d in diags)
    return "\n\n".join(render_full(d) for d in diags)
