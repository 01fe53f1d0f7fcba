"""Schema files as editor text: declarations, their positions and their problems.

The front end reads a schema from disk (``pslc.model.schema.load_schema_file``);
the editor has unsaved text, so this module reads the same TOML from a string,
builds the same :class:`~pslc.model.schema.Schema`, and keeps where each
``[predicates.NAME]`` table is, for go to definition, rename and diagnostics.
"""

from __future__ import annotations

import re
import tomllib
from dataclasses import dataclass, field

from pslc.diagnostics import Diagnostic
from pslc.source import Span

#: one part of a TOML key: bare, "basic" or 'literal' (the name's span is inside the quotes)
_PART = re.compile(r'[ \t]*(?:"((?:[^"\\\n]|\\.)*)"|\'([^\'\n]*)\'|([A-Za-z0-9_-]+))[ \t]*')
_LINE = re.compile(r"[^\n]*\n?")


@dataclass
class SchemaText:
    """One schema text: the declarations (``None`` when it does not load) and where they are."""

    path: str
    text: str
    schema: object | None = None  # pslc.model.schema.Schema
    diagnostics: list[Diagnostic] = field(default_factory=list)
    # upper-cased name -> (name as written, span of the name where it is first declared)
    sections: dict[str, tuple[str, Span]] = field(default_factory=dict)
    # upper-cased name -> every span of the name as a declaration key (a table header
    # `[predicates.NAME]`, a key `NAME = {...}` of `[predicates]`, dotted keys
    # `predicates.NAME.args = ...`, a key of an inline table `predicates = { NAME = {...} }`)
    sites: dict[str, list[Span]] = field(default_factory=dict)
    # upper-cased name -> the text that declares it, when it is one piece (a table or one
    # key with an inline table); absent for dotted keys
    bodies: dict[str, Span] = field(default_factory=dict)

    def section_span(self, name: str) -> Span | None:
        found = self.sections.get(name.upper())
        return found[1] if found else None

    def section_body(self, name: str) -> Span | None:
        """The text that declares ``name``: its table (from the header to the next table),
        or its key with an inline table; ``None`` when the declaration is in pieces."""
        return self.bodies.get(name.upper())

    def name_spans(self, name: str) -> list[Span]:
        """Every span of ``name`` as a declaration key (what a rename edits)."""
        return list(self.sites.get(name.upper(), ()))

    def _add(self, name: str, span: Span, body: Span | None) -> None:
        upper = name.upper()
        self.sections.setdefault(upper, (name, span))
        self.sites.setdefault(upper, []).append(span)
        if body is not None:
            self.bodies.setdefault(upper, body)


def _key_parts(text: str, pos: int, end: int) -> tuple[list[tuple[str, Span]], int]:
    """The dotted key at ``pos`` (up to ``end``): its parts with their spans, and where it ends."""
    parts = []
    while True:
        m = _PART.match(text, pos, end)
        if m is None or m.end() == m.start():
            return parts, pos
        g = 1 if m.group(1) is not None else 2 if m.group(2) is not None else 3
        parts.append((m.group(g), Span(m.start(g), m.end(g))))
        pos = m.end()
        if pos < end and text[pos] == ".":
            pos += 1
            continue
        return parts, pos


def _value_end(text: str, pos: int) -> int:
    """The end of the value starting at ``pos`` (brackets and strings balanced), with its line break."""
    depth, i, n = 0, pos, len(text)
    while i < n:
        ch = text[i]
        if ch in "\"'":
            close = text.find(ch, i + 1)
            while close > 0 and ch == '"' and text[close - 1] == "\\":
                close = text.find(ch, close + 1)
            i = (close if close > 0 else n - 1) + 1
            continue
        if ch == "#" and depth == 0:
            break
        if ch in "[{":
            depth += 1
        elif ch in "]}":
            depth -= 1
        elif ch == "\n" and depth <= 0:
            return i + 1
        i += 1
    nl = text.find("\n", i)
    return n if nl < 0 else nl + 1


def _inline_keys(out: SchemaText, text: str, start: int, end: int) -> None:
    """The keys at the first level of the inline table ``{ ... }`` at ``start``."""
    depth, i = 0, start
    expect_key = False
    while i < end:
        ch = text[i]
        if ch in "\"'" and not expect_key:
            close = text.find(ch, i + 1)
            i = (close if close > 0 else end) + 1
            continue
        if ch in "[{":
            depth += 1
            expect_key = depth == 1 and ch == "{"
        elif ch in "]}":
            depth -= 1
        elif ch == "," and depth == 1:
            expect_key = True
        elif expect_key and not ch.isspace():
            parts, after = _key_parts(text, i, end)
            expect_key = False
            if parts:  # (no body: removing it would also need its comma)
                out._add(parts[0][0], parts[0][1], None)
                i = after
                continue
        i += 1


def _scan(out: SchemaText, text: str) -> None:
    """Every declaration key of ``predicates`` in the text, with where it is."""
    table: list[str] = []
    pos, n = 0, len(text)
    headers = [m.start() for m in re.finditer(r"^[ \t]*\[", text, re.MULTILINE)]
    while pos < n:
        m = _LINE.match(text, pos)
        line_end = m.end() if m.end() > pos else n
        stripped = text[pos:line_end].lstrip(" \t")
        at = line_end - len(text[pos:line_end].lstrip(" \t")) if stripped else pos
        if stripped.startswith("[") and not stripped.startswith("[["):
            parts, _ = _key_parts(text, at + 1, line_end)
            table = [p for p, _ in parts]
            if len(parts) >= 2 and parts[0][0] == "predicates":
                nxt = next((h for h in headers if h > pos), n)
                out._add(parts[1][0], parts[1][1], Span(pos, nxt) if len(parts) == 2 else None)
        elif stripped.startswith("[["):
            table = ["[["]
        elif stripped and not stripped.startswith("#"):
            parts, after = _key_parts(text, at, line_end)
            eq = after < n and text[after] == "="
            path = table + [p for p, _ in parts]
            if eq and parts and len(path) >= 2 and path[0] == "predicates" and len(table) < 2:
                k = 1 - len(table)  # the part that is the predicate's name
                if 0 <= k < len(parts):
                    end = _value_end(text, after + 1)
                    out._add(parts[k][0], parts[k][1], Span(pos, end) if k == len(parts) - 1 else None)
                    line_end = max(line_end, end)
            elif eq and path == ["predicates"]:
                brace = text.find("{", after, line_end)
                if brace >= 0:
                    end = _value_end(text, after + 1)
                    _inline_keys(out, text, brace, end)
                    line_end = max(line_end, end)
            elif eq:
                line_end = max(line_end, _value_end(text, after + 1))
        pos = line_end


def _line_col(text: str, offset: int) -> tuple[int, int]:
    line = text.count("\n", 0, offset) + 1
    return line, offset - (text.rfind("\n", 0, offset) + 1) + 1


def _toml_error(path: str, text: str, err: tomllib.TOMLDecodeError) -> Diagnostic:
    msg = str(err)
    m = re.search(r"\(at line (\d+), column (\d+)\)", msg)
    line = int(m.group(1)) if m else getattr(err, "lineno", None)
    col = int(m.group(2)) if m else getattr(err, "colno", None)
    short = re.sub(r"\s*\(at (?:line \d+, column \d+|end of document)\)", "", msg)
    if line is None and "end of document" in msg:
        line, col = _line_col(text, len(text))
    return Diagnostic("PSL401", f"invalid TOML: {short}", path=path, line=line, column=col,
                      help="a declaration is `[predicates.NAME]` with `args = [...]`, `open = true|false`")


def read_schema_text(path: str, text: str) -> SchemaText:
    """Parse schema text as ``load_schema_file`` would, keeping positions.

    Every problem is a ``PSL401`` diagnostic at the line of the table it is in.
    """
    from pslc.model.schema import DECL_HELP, Schema, predicate_decl

    out = SchemaText(path, text)
    _scan(out, text)
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        out.diagnostics.append(_toml_error(path, text, e))
        return out
    preds = raw.get("predicates") or {}
    if not isinstance(preds, dict):
        out.diagnostics.append(Diagnostic("PSL401", "`predicates` must be a table", path=path, line=1,
                                          column=1, help="write `[predicates.NAME]` tables"))
        return out
    decls, ok = {}, True
    for key, body in preds.items():
        span = out.section_span(str(key))
        line, col = _line_col(text, span.start) if span else (1, 1)
        if not isinstance(body, dict):
            out.diagnostics.append(Diagnostic("PSL401", f"predicate `{key}` must be a table", path=path,
                                              line=line, column=col,
                                              help="write `[predicates.NAME]` with `args = [...]`"))
            ok = False
            continue
        decl = predicate_decl(key, body)
        if isinstance(decl, str):
            out.diagnostics.append(Diagnostic("PSL401", decl, path=path, line=line, column=col,
                                              help=DECL_HELP))
            ok = False
            continue
        decls[decl.name.upper()] = decl
    if ok:
        out.schema = Schema(predicates=decls, origin=path)
    return out


def declaration_text(name: str, arity: int, is_open: bool) -> str:
    """A new ``[predicates.NAME]`` table for a quick fix."""
    args = ", ".join(f'"arg{i}"' for i in range(arity))
    return f"\n[predicates.{name}]\nargs = [{args}]\nopen = {'true' if is_open else 'false'}\n"
