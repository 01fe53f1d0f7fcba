"""Lazy module attributes: a facade names ``"module:attribute"`` targets and imports them on first use."""

from __future__ import annotations

import importlib
import math


def lazy_getattr(module: str, exports: dict[str, str], namespace: dict):
    """A module ``__getattr__`` that resolves ``exports`` on first access and caches the value."""

    def __getattr__(name: str):
        target = exports.get(name)
        if target is None:
            raise AttributeError(f"module {module!r} has no attribute {name!r}")
        mod, attr = target.split(":")
        value = getattr(importlib.import_module(mod), attr)
        namespace[name] = value
        return value

    return __getattr__


def json_clean(o):
    """Replace NaN and infinities by ``None`` (JSON has neither), recursively."""
    if isinstance(o, float) and (math.isnan(o) or math.isinf(o)):
        return None
    if isinstance(o, dict):
        return {k: json_clean(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [json_clean(v) for v in o]
    return o
