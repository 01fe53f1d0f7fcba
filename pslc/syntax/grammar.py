"""Loads ``grammar/psl.lark`` once and builds the LALR parser."""

from __future__ import annotations

import functools
import hashlib
import os
from importlib import resources
from pathlib import Path

GRAMMAR_NAME = "grammar/psl.lark"


def grammar_path() -> Path:
    """The grammar file: the wheel's copy, or the checkout's ``grammar/psl.lark``."""
    try:
        packaged = resources.files("pslc") / "_grammar" / "psl.lark"
        if packaged.is_file():
            return Path(str(packaged))
    except (ModuleNotFoundError, FileNotFoundError):  # pragma: no cover
        pass
    return Path(__file__).resolve().parents[2] / "grammar" / "psl.lark"


@functools.cache
def grammar_text() -> str:
    return grammar_path().read_text(encoding="utf-8")


OPTIONS = dict(parser="lalr", lexer="basic", propagate_positions=True, maybe_placeholders=False)


def cache_file() -> str | None:
    """Where the analysed grammar is cached (lark checks the grammar's hash on load):
    ``$PSLC_CACHE_DIR``, else ``$XDG_CACHE_HOME/pslc`` or ``~/.cache/pslc``; ``None``
    when ``PSLC_NO_CACHE`` is set or the folder cannot be written."""
    if os.environ.get("PSLC_NO_CACHE"):
        return None
    base = os.environ.get("PSLC_CACHE_DIR") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache"), "pslc")
    try:
        import lark

        os.makedirs(base, exist_ok=True)
        if not os.access(base, os.W_OK):
            return None
    except OSError:
        return None
    key = hashlib.sha256((grammar_text() + repr(sorted(OPTIONS.items())) + lark.__version__)
                         .encode("utf-8")).hexdigest()[:24]
    return os.path.join(base, f"grammar-{key}.lark")


@functools.cache
def parser():
    """The shared ``lark.Lark`` instance (LALR, basic lexer, positions kept).

    Building it analyses the grammar (about 0.1 s); the analysis is cached on disk
    (:func:`cache_file`), so later processes load it in a few milliseconds.
    """
    import lark

    return lark.Lark(grammar_text(), source_path=GRAMMAR_NAME, cache=cache_file() or False, **OPTIONS)
