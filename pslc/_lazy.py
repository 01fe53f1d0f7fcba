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


class _DeferredModule:
    """A one-shot import hook: ``name`` is loaded lazily (its code runs on first attribute use).

    scipy's array-API layer touches every name in ``numpy.__all__``, which makes
    numpy import ``numpy.f2py`` (the Fortran wrapper generator, about 50 ms and
    never used by pslc) whenever ``scipy.sparse`` is imported. Deferring it with
    the standard library's ``LazyLoader`` keeps that cost out of every command;
    code that does use ``numpy.f2py`` gets the real module on first access.
    """

    def __init__(self, name: str):
        self.name = name

    def find_spec(self, name, path=None, target=None):
        if name != self.name:
            return None
        import sys
        import importlib.util

        sys.meta_path.remove(self)
        spec = importlib.util.find_spec(name)
        if spec is None or spec.loader is None or not hasattr(spec.loader, "exec_module"):
            return spec
        spec.loader = importlib.util.LazyLoader(spec.loader)
        return spec


def defer_unused_imports() -> None:
    import sys

    if "numpy.f2py" not in sys.modules and not any(isinstance(f, _DeferredModule) for f in sys.meta_path):
        sys.meta_path.insert(0, _DeferredModule("numpy.f2py"))
