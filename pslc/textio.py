"""Readers for JSON and YAML documents (configs, schemas, experiment settings), below
every layer that reads one (``pslc.model``'s schemas, ``pslc.data``'s configs, the scenes
and experiment settings); it imports nothing of pslc.

Strict JSON and YAML reject what the standard readers accept silently or crash on:

* a key given twice in one mapping (``json`` and ``yaml.safe_load`` keep the last one,
  dropping the first's data): an error naming both lines;
* nesting deeper than :data:`MAX_DEPTH` (a ``RecursionError`` otherwise): an error at
  the bracket or node where the limit is passed;
* a number Python refuses to convert (an integer of more than 4,300 digits): an error
  at that number.

Every failure is a :class:`StructuredError` with a message, a line and a column
(1-based); callers turn it into a diagnostic with their own code.

The reference's lenient JSON (comments, trailing commas, single quotes, leading zeros
and ``+``) is rewritten as strict JSON first (:func:`loads_lenient_json`, failures a
:class:`LenientJSONError`).
"""

from __future__ import annotations

import errno
import json
import json.decoder
import json.scanner
import os
import re
import stat
from typing import Any

MAX_DEPTH = 64  # configs nest 4-5 levels


class StructuredError(ValueError):
    def __init__(self, msg: str, line: int | None, column: int | None):
        super().__init__(f"{msg} (line {line}, column {column})")
        self.msg, self.line, self.column = msg, line, column


def line_col(text: str, pos: int) -> tuple[int, int]:
    return text.count("\n", 0, pos) + 1, pos - (text.rfind("\n", 0, pos) + 1) + 1


_BIG_INT = re.compile(r"(?<![\w.])-?\d{4000,}")


def _big_number(text: str, e: Exception) -> StructuredError:
    m = _BIG_INT.search(text)
    line, col = line_col(text, m.start()) if m else (None, None)
    return StructuredError(f"a number too long to read ({e})", line, col)


# -- JSON ---------------------------------------------------------------------------------
_JSON_NESTING = re.compile(r'"(?:[^"\\]|\\.)*"|[\[\]{}]')


def _check_json_depth(text: str) -> None:
    depth = 0
    for m in _JSON_NESTING.finditer(text):
        c = m.group(0)
        if c in "[{":
            depth += 1
            if depth > MAX_DEPTH:
                raise StructuredError(f"nested more than {MAX_DEPTH} levels deep", *line_col(text, m.start()))
        elif c in "]}":
            depth -= 1


class _DuplicateKey(ValueError):
    def __init__(self, key: str, first: int, second: int):
        super().__init__(key)
        self.key, self.first, self.second = key, first, second


class _PairsDecoder(json.JSONDecoder):
    """Rejects duplicate keys and knows where each one is: objects go through
    :meth:`_object` (the pure-Python scanner; configs are small)."""

    def __init__(self):
        super().__init__()
        self.parse_object = self._object
        self.scan_once = json.scanner.py_make_scanner(self)
        self.spans: list[tuple[int, int]] = []  # objects parsed so far, inner ones first

    def _object(self, s_and_end, strict, scan_once, object_hook, object_pairs_hook, memo=None):
        s, start = s_and_end
        pairs, end = json.decoder.JSONObject(s_and_end, strict, scan_once, None, list, memo)
        keys = [k for k, _ in pairs]
        if len(set(keys)) != len(keys):
            seen: set = set()
            dup = next(k for k in keys if k in seen or seen.add(k))
            inner = [sp for sp in self.spans if start <= sp[0] and sp[1] <= end]
            pat = re.compile(re.escape(json.dumps(dup)) + r"\s*:")
            at = [m.start() for m in pat.finditer(s, start, end)
                  if not any(a <= m.start() < b for a, b in inner)]
            raise _DuplicateKey(dup, at[0] if at else start, at[1] if len(at) > 1 else start)
        self.spans.append((start - 1, end))
        return dict(pairs), end


def loads_json(text: str) -> Any:
    """Parse strict JSON; raises :class:`StructuredError`."""
    _check_json_depth(text)
    try:
        return _PairsDecoder().decode(text)
    except json.JSONDecodeError as e:
        raise StructuredError(e.msg, e.lineno, e.colno) from None
    except _DuplicateKey as e:
        first, _ = line_col(text, e.first)
        raise StructuredError(f"duplicate key `{e.key}` (also on line {first}); only one may be given",
                              *line_col(text, e.second)) from None
    except RecursionError:  # pragma: no cover - the depth check comes first
        raise StructuredError(f"nested more than {MAX_DEPTH} levels deep", None, None) from None
    except ValueError as e:  # an integer of more than 4,300 digits
        raise _big_number(text, e) from None


# -- YAML ---------------------------------------------------------------------------------
def _loader():
    import yaml

    class StrictLoader(yaml.SafeLoader):
        """``yaml.SafeLoader`` that rejects duplicate keys and deep nesting."""

        _depth = 0

        def compose_node(self, parent, index):
            self._depth += 1
            try:
                if self._depth > MAX_DEPTH:
                    mark = self.peek_event().start_mark
                    raise StructuredError(f"nested more than {MAX_DEPTH} levels deep",
                                          mark.line + 1, mark.column + 1)
                return super().compose_node(parent, index)
            finally:
                self._depth -= 1

        def construct_mapping(self, node, deep=False):
            if isinstance(node, yaml.MappingNode):
                self.flatten_mapping(node)
                seen: dict = {}
                for key_node, _ in node.value:
                    key = self.construct_object(key_node, deep=True)
                    try:
                        hash(key)
                    except TypeError:
                        continue  # the base class reports unhashable keys
                    if key in seen:
                        m = key_node.start_mark
                        raise StructuredError(f"duplicate key `{key}` (also on line {seen[key]}); "
                                              f"only one may be given", m.line + 1, m.column + 1)
                    seen[key] = key_node.start_mark.line + 1
            return super().construct_mapping(node, deep)

    return StrictLoader


_LOADER = None


def load_yaml(text: str) -> Any:
    """``yaml.safe_load`` with duplicate keys, deep nesting and unreadable numbers
    rejected. YAML syntax errors stay ``yaml.YAMLError``."""
    import yaml

    global _LOADER
    if _LOADER is None:
        _LOADER = _loader()
    try:
        return yaml.load(text, Loader=_LOADER)
    except RecursionError:
        raise StructuredError(f"nested more than {MAX_DEPTH} levels deep", None, None) from None
    except yaml.YAMLError:
        raise
    except StructuredError:
        raise
    except ValueError as e:
        raise _big_number(text, e) from None


# -- lenient JSON ---------------------------------------------------------------------------
class LenientJSONError(ValueError):
    def __init__(self, msg: str, line: int, column: int):
        super().__init__(f"{msg} (line {line}, column {column})")
        self.msg, self.line, self.column = msg, line, column


_LENIENT_TOKEN = re.compile(
    r'"(?:[^"\\\n]|\\.)*"'  # a JSON string
    r"|'(?:[^'\\\n]|\\.)*'"  # a single-quoted string
    r"|//[^\n]*|\#[^\n]*"  # line comments (Java, YAML)
    r"|/\*.*?(?:\*/|\Z)"  # block comment
    r"|[^\"'/#]+"  # anything else
    r"|.", re.DOTALL)
_STRICT_STRING = r'"(?:[^"\\]|\\.)*"'
_TRAILING_COMMA = re.compile(_STRICT_STRING + r"|,(\s*[}\]])")
_NUMBER_FIX = re.compile(_STRICT_STRING + r"|(?<![\w.])\+(?=[\d.])|(?<![\w.])(-?)0+(?=\d)")


def _single_to_double(tok: str) -> str:
    body = tok[1:-1]
    out = []
    i = 0
    while i < len(body):
        c = body[i]
        if c == "\\" and i + 1 < len(body):
            nxt = body[i + 1]
            out.append("'" if nxt == "'" else c + nxt)
            i += 2
            continue
        out.append('\\"' if c == '"' else c)
        i += 1
    return '"' + "".join(out) + '"'


def to_strict_json(text: str) -> str:
    """Rewrite the reference's lenient JSON (Jackson with comments, single quotes,
    trailing commas, leading zeros and ``+`` allowed) as strict JSON, keeping every
    line where it was so that error lines still match the file."""
    out = []
    for m in _LENIENT_TOKEN.finditer(text):
        tok = m.group(0)
        c = tok[0]
        if c == '"' and len(tok) > 1 and tok.endswith('"'):
            out.append(tok)
        elif c == "'" and len(tok) > 1 and tok.endswith("'"):
            out.append(_single_to_double(tok))
        elif tok.startswith(("//", "#", "/*")):
            out.append("\n" * tok.count("\n") if tok.startswith("/*") else "")
        else:
            out.append(tok)
    s = "".join(out)
    s = _TRAILING_COMMA.sub(lambda m: m.group(0) if m.group(1) is None else " " + m.group(1), s)

    def fix(m: re.Match) -> str:
        g = m.group(0)
        if g.startswith('"'):
            return g
        if g == "+":
            return ""
        return m.group(1) or ""

    return _NUMBER_FIX.sub(fix, s)


def loads_lenient_json(text: str) -> Any:
    """Lenient JSON -> Python; duplicate keys, nesting deeper than 64 and unreadable
    numbers are errors too (as in :func:`loads_json`)."""
    try:
        return loads_json(to_strict_json(text))
    except StructuredError as e:
        raise LenientJSONError(e.msg, e.line, e.column) from None


# -- paths ------------------------------------------------------------------------------
def not_a_regular_file(path: str | os.PathLike) -> str | None:
    """``None`` for a regular file (through symlinks); else what it is: "missing",
    "a folder", "a FIFO", "a device", "a socket", "a dangling symlink", "a symlink loop"."""
    try:
        st = os.stat(path)
    except FileNotFoundError:
        return "a dangling symlink" if os.path.islink(path) else "missing"
    except OSError as e:
        if e.errno == errno.ELOOP:
            return "a symlink loop"
        return f"unreadable ({e.strerror or e})"
    except ValueError:  # a NUL byte in the name (from a config file: a command line has none)
        return "unreadable (its name holds a NUL byte)"
    m = st.st_mode
    if stat.S_ISREG(m):
        return None
    if stat.S_ISDIR(m):
        return "a folder"
    if stat.S_ISFIFO(m):
        return "a FIFO"
    if stat.S_ISCHR(m) or stat.S_ISBLK(m):
        return "a device"
    return "a socket" if stat.S_ISSOCK(m) else "not a regular file"
