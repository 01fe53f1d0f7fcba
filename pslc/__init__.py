"""pslc: a compiler and exact runtime for Probabilistic Soft Logic.

The public facade. Everything is imported lazily, so ``import pslc`` is cheap
and needs neither the solver nor the vision extras.

Example:
    >>> import pslc
    >>> program = pslc.parse("1.0: Knows(A, B) & Knows(B, C) >> Knows(A, C) ^2")
    >>> len(program.rules)
    1
"""

from __future__ import annotations

from pslc._lazy import lazy_getattr

__version__ = "0.1.0"

_EXPORTS = {
    "parse": "pslc.syntax.parse:parse",
    "load": "pslc.api:load",
    "lint": "pslc.api:lint",
    "lint_text": "pslc.api:lint_text",
    "format_text": "pslc.syntax.unparse:format_text",
    "resolve": "pslc.model.resolve:resolve",
    "load_model_text": "pslc.front:model_from_text",
    "load_database": "pslc.data.load:load_database",
    "compile": "pslc.pipeline:compile",
    "infer": "pslc.pipeline:infer",
    "Diagnostic": "pslc.diagnostics:Diagnostic",
    "Severity": "pslc.diagnostics:Severity",
    "PslcError": "pslc.errors:PslcError",
}

__all__ = sorted(_EXPORTS) + ["__version__"]


__getattr__ = lazy_getattr('pslc', _EXPORTS, globals())
