"""Pausing the cyclic garbage collector around large acyclic builds."""

from __future__ import annotations

import contextlib
import gc


@contextlib.contextmanager
def gc_paused():
    """Pause the cyclic collector while a stage builds a large acyclic structure.

    The AST, the model and the lint indexes are trees of small objects that
    reference counting frees; a collection in between only rescans them (it
    cost a fifth of a 10,000-rule lint run). Nested uses are harmless.
    """
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()
