"""PSL207: a predicate of the schema that no rule uses."""

from __future__ import annotations

import re
from pathlib import Path

from pslc.diagnostics import Diagnostic
from pslc.lint.context import LintContext
from pslc.lint.registry import check


def _line_of(path: str | None, name: str) -> int | None:
    if not path:
        return None
    try:
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError):
        return None
    m = re.search(rf"\b{re.escape(name)}\b", text, re.IGNORECASE)
    return text.count("\n", 0, m.start()) + 1 if m else None


@check("PSL207", needs_schema=True, whole_model=True)
def unused_predicate(ctx: LintContext):
    """Declarations that no rule of the file refers to."""
    used = {p.name for p in ctx.model.predicates}
    origin = ctx.schema.origin
    for upper, decl in ctx.schema.predicates.items():
        if upper in used:
            continue
        line = _line_of(origin, decl.name)
        yield Diagnostic(
            "PSL207", f"predicate `{decl.name}` is declared but no rule in "
                      f"`{ctx.source.name}` uses it", path=origin or ctx.source.name,
            line=line, column=1 if line else None,
            help="remove the declaration, or check the rules for a misspelt predicate name")
