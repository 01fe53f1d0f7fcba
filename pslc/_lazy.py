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


class _DeferredModules:
    """A standard import hook that loads some modules lazily (their code runs on first attribute use).

    scipy's array-API layer touches every name in ``numpy.__all__``, which makes
    numpy import submodules that pslc never uses on this path (the Fortran wrapper
    generator ``numpy.f2py``, ``numpy.testing`` with ``unittest``, masked arrays,
    polynomials: about 100 ms) whenever ``scipy.sparse`` is imported. The standard
    library's ``LazyLoader`` defers them; code that uses one gets the real module
    on first access.
    """

    def __init__(self, names: frozenset[str]):
        self.names = set(names)

    def find_spec(self, name, path=None, target=None):
        if name not in self.names:
            return None
        import sys
        import importlib.util

        self.names.discard(name)
        if not self.names:
            sys.meta_path.remove(self)
        spec = importlib.util.find_spec(name)
        if spec is None or spec.loader is None or not hasattr(spec.loader, "exec_module"):
            return spec
        spec.loader = importlib.util.LazyLoader(spec.loader)
        return spec


DEFERRED = frozenset({"numpy.f2py", "numpy.testing", "numpy.ma", "numpy.polynomial", "numpy.random",
                      "numpy.ctypeslib", "numpy.rec", "numpy.char", "numpy.strings"})


def defer_unused_imports() -> None:
    import sys

    if any(isinstance(f, _DeferredModules) for f in sys.meta_path):
        return
    names = frozenset(n for n in DEFERRED if n not in sys.modules)
    if names:
        sys.meta_path.insert(0, _DeferredModules(names))
