"""The server's settings: the client's ``initializationOptions``."""

from __future__ import annotations

import math

from pslc.lsp.convert import codes_url


class Options:
    """``initializationOptions``: ``debounceMs``, ``lineWidth``, ``maxDiagnostics``, ``codesUrl``,
    ``incrementalMinChars``."""

    def __init__(self, raw: object = None):
        raw = raw if isinstance(raw, dict) else {}
        self.debounce = _number(raw.get("debounceMs"), 10, 0, 5000) / 1000.0
        self.width = int(_number(raw.get("lineWidth"), 100, 40, 1000))
        self.max_diagnostics = int(_number(raw.get("maxDiagnostics"), 1000, 1, 1_000_000))
        url = raw.get("codesUrl")
        self.codes_url = codes_url(url if isinstance(url, str) and url else None)
        #: documents at least this long are parsed incrementally for diagnostics
        self.incremental_min = int(_number(raw.get("incrementalMinChars"), 50_000, 0, 10**12))


def _number(value, default, lo, hi):
    if isinstance(value, bool) or not isinstance(value, (int, float)) or math.isnan(value):
        return default
    return max(lo, min(hi, value))
