"""Loads ``grammar/psl.lark`` once and builds the LALR parser."""

from __future__ import annotations

import functools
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


@functools.cache
def parser():
    """The shared ``lark.Lark`` instance (LALR, basic lexer, positions kept)."""
    import lark

    return lark.Lark(
        grammar_text(),
        parser="lalr",
        lexer="basic",
        propagate_positions=True,
        maybe_placeholders=False,
        source_path=GRAMMAR_NAME,
        cache=False,
    )
