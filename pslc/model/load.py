"""Text -> resolved model in one call, raising on errors (for library users)."""

from __future__ import annotations

from pslc.errors import ParseError
from pslc.model import ir
from pslc.model.resolve import resolve
from pslc.model.schema import Schema
from pslc.source import SourceFile
from pslc.syntax.parse import parse_source


def model_from_text(text: str, path: str | None = None, schema: Schema | None = None) -> ir.Model:
    """Parse and resolve rule text.

    Raises:
        ParseError: with every syntax and resolution error of the text.
    """
    program, diags = parse_source(SourceFile(path or "<string>", text))
    model, more = resolve(program, schema)
    errors = [d for d in diags + more if d.severity.value == "error"]
    if errors:
        raise ParseError(errors)
    return model
