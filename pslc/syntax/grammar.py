"""Loads ``grammar/psl.lark`` once and builds the LALR parser."""

from __future__ import annotations

import functools
import hashlib
import os
from importlib import resources
from pathlib import Path

GRAMMAR_NAME = "grammar/psl.lark"

#: the lark versions whose internals :func:`basic_lexer` and :func:`lalr_table` are tested
#: with (pyproject.toml pins the same range; tests/test_parse_robust.py fails loudly outside it)
LARK_TESTED = ((1, 1, 9), (1, 4))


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
    """Where the analysed grammar is cached: ``$PSLC_CACHE_DIR``, else
    ``$XDG_CACHE_HOME/pslc`` or ``~/.cache/pslc``; ``None`` when ``PSLC_NO_CACHE`` is set or
    the folder cannot be written. The name holds a hash of the grammar, the options and
    lark's version, so a changed grammar or lark never reads an old file."""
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
    return os.path.join(base, f"grammar-{key}.json")


# The cache is JSON, never a pickle: a file a user (or anyone who can write the cache folder)
# could swap is read as data only. lark's serialised form (``memo_serialize``, what its own
# pickle cache holds) has dicts with int keys and tuples, which JSON lacks: each dict is
# written as {"s": {...}} (str keys) or {"m": [[key, value], ...]}, each tuple as {"t": [...]}.
_CACHE_FORMAT = 1


def _to_json(x):
    if x is None or isinstance(x, (bool, int, float, str)):
        return x
    if isinstance(x, list):
        return [_to_json(v) for v in x]
    if isinstance(x, tuple):
        return {"t": [_to_json(v) for v in x]}
    if isinstance(x, dict):
        if all(type(k) is str for k in x):
            return {"s": {k: _to_json(v) for k, v in x.items()}}
        return {"m": [[_to_json(k), _to_json(v)] for k, v in x.items()]}
    raise TypeError(f"cannot cache a {type(x).__name__}")


def _from_json(x):
    if isinstance(x, list):
        return [_from_json(v) for v in x]
    if isinstance(x, dict):
        ((tag, v),) = x.items()
        if tag == "t":
            return tuple(_from_json(e) for e in v)
        if tag == "s":
            return {k: _from_json(e) for k, e in v.items()}
        if tag == "m":
            return {_from_json(k): _from_json(e) for k, e in v}
        raise ValueError(f"unknown tag {tag!r}")
    return x


def _load_cached(path: str):
    """The parser from the cache file, or ``None`` when it is missing, unreadable, or not
    what :func:`_save_cached` wrote (a header line with the payload's sha256, then the
    payload)."""
    import json

    import lark

    try:
        with open(path, "rb") as f:
            head, _, payload = f.read().partition(b"\n")
        header = json.loads(head)
        if header.get("format") != _CACHE_FORMAT or header.get("sha256") != hashlib.sha256(payload).hexdigest():
            return None
        return lark.Lark.load(_from_json(json.loads(payload)))
    except Exception:  # noqa: BLE001 - any problem with the file: build the parser instead
        return None


def _save_cached(path: str, p) -> None:
    """Write the analysed grammar as JSON, atomically (a reader never sees half a file)."""
    import json
    import tempfile

    from lark.grammar import Rule
    from lark.lexer import TerminalDef

    try:
        data, memo = p.memo_serialize([TerminalDef, Rule])
        payload = json.dumps(_to_json({"data": data, "memo": memo}), separators=(",", ":")).encode()
        header = json.dumps({"format": _CACHE_FORMAT, "sha256": hashlib.sha256(payload).hexdigest()}).encode()
        fd, tmp = tempfile.mkstemp(prefix=".grammar-", suffix=".tmp", dir=os.path.dirname(path))
        try:
            with os.fdopen(fd, "wb") as f:
                f.write(header + b"\n" + payload)
            os.replace(tmp, path)
        except BaseException:
            os.unlink(tmp)
            raise
    except Exception:  # noqa: BLE001 - a cache that cannot be written is only slower
        return


@functools.cache
def parser():
    """The shared ``lark.Lark`` instance (LALR, basic lexer, positions kept).

    Building it analyses the grammar (about 0.3 s of CPU); the analysis is cached on disk
    as JSON (:func:`cache_file`), so later processes load it in a few milliseconds.
    """
    import lark

    path = cache_file()
    if path is not None:
        cached = _load_cached(path)
        if cached is not None:
            return cached
    p = lark.Lark(grammar_text(), source_path=GRAMMAR_NAME, **OPTIONS)
    if path is not None:
        _save_cached(path, p)
    return p


lark_parser = parser


class LarkInternalsChanged(RuntimeError):
    """lark no longer has the internals the fast lexer and the LALR driver read."""


def _internals_error(what: str, e: Exception) -> LarkInternalsChanged:
    import lark

    lo, hi = LARK_TESTED
    return LarkInternalsChanged(
        f"lark {lark.__version__} has no {what} ({type(e).__name__}: {e}); pslc is tested with lark "
        f">={'.'.join(map(str, lo))},<{'.'.join(map(str, hi))}: install a version in that range")


def basic_lexer():
    """lark's basic lexer for the grammar and its regex flags.

    This and :func:`lalr_table` are the only places that read lark internals (there is
    no public API for the terminals in the order the basic lexer tries them, nor for the
    LALR table). Both have been stable across lark 1.x; the tested range is pinned.
    """
    p = parser()
    try:
        lexer = p.parser.lexer
        lexer.scanner  # noqa: B018 - builds lark's callbacks (keyword-in-regex terminals)
        lexer.terminals, lexer.ignore_types, lexer.callback  # noqa: B018 - what the lexer reads
        return lexer, p.lexer_conf.g_regex_flags
    except AttributeError as e:
        raise _internals_error("basic lexer where pslc reads it", e) from None


def lalr_table():
    """``(parse_table, Shift, rules)``: lark's LALR table for the grammar, the class of its
    shift actions and the grammar's rules (see :func:`basic_lexer`)."""
    p = parser()
    try:
        from lark.parsers.lalr_analysis import Shift

        table = p.parser.parser.parser.parse_table
        table.states, table.start_states, table.end_states  # noqa: B018 - what the driver reads
        return table, Shift, p.rules
    except (ImportError, AttributeError) as e:
        raise _internals_error("LALR parse table where pslc reads it", e) from None
