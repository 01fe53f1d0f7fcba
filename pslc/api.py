"""The front end as library calls: load a rule file, lint files or text.

Nothing here prints or exits: problems come back as diagnostics (``lint*``) or
as a :class:`~pslc.errors.PslcError` carrying them (``load``). This module is the
stable facade; the work is done in :mod:`pslc.front` (reading, declarations,
parse and resolve) and :mod:`pslc.lint.files` (the checks).

Example:
    >>> diags = lint_text("1: Lived(P, L) & Lived(Q, L2) >> Knows(P, Q)")
    >>> [(d.code, d.severity.value) for d in diags][:2]
    [('PSL120', 'info'), ('PSL201', 'warning')]
"""

from __future__ import annotations

from pslc.front import (
    FrontEnd,
    SchemaArg,
    front_end,
    load,
    model_from_text,
    read_rule_file,
    resolve_schema,
)
from pslc.lint.files import lint, lint_file, lint_source, lint_text

__all__ = ["FrontEnd", "SchemaArg", "front_end", "lint", "lint_file", "lint_source", "lint_text", "load",
           "model_from_text", "read_rule_file", "resolve_schema"]
