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

_HEADER = re.compile(r'^[ \t]*\[[ \t]*predicates[ \t]*\.[ \t]*(["\']?)([^\]"\'\s]+)\1[ \t]*\]', re.MULTILINE)


@dataclass
class SchemaText:
    """One schema text: the declarations (``None`` when it does not load) and where they are."""

    path: str
    text: str
    schema: object | None = None  # pslc.model.schema.Schema
    diagnostics: list[Diagnostic] = field(default_factory=list)
    # upper-cased name -> (name as written, span of the name in its header)
    sections: dict[str, tuple[str, Span]] = field(default_factory=dict)

    def section_span(self, name: str) -> Span | None:
        found = self.sections.get(name.upper())
        return found[1] if found else None

    def section_body(self, name: str) -> Span | None:
        """From the header of ``name``'s table to the next table (or the end)."""
        span = self.section_span(name)
        if span is None:
            return None
        start = self.text.rfind("\n", 0, span.start) + 1
        nxt = re.compile(r"^[ \t]*\[", re.MULTILINE).search(self.text, span.end)
        return Span(start, nxt.start() if nxt else len(self.text))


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
    from pydantic import ValidationError

    from pslc.model.schema import PredicateDecl, Schema

    out = SchemaText(path, text)
    for m in _HEADER.finditer(text):
        out.sections.setdefault(m.group(2).upper(), (m.group(2), Span(m.start(2), m.end(2))))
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
        body = dict(body)
        body.setdefault("name", key)
        try:
            decl = PredicateDecl(**body)
        except ValidationError as e:
            first = e.errors()[0]
            loc = ".".join(str(x) for x in first["loc"])
            out.diagnostics.append(Diagnostic(
                "PSL401", f"predicate `{key}`: {first['msg']}" + (f" (at `{loc}`)" if loc else ""),
                path=path, line=line, column=col,
                help="a declaration is `[predicates.NAME]` with `args = [...]`, `open = true|false`"))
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
