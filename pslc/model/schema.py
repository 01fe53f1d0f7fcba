"""Predicate declarations: a schema file beside the rules, a PSL 2.4 runtime
config (JSON/YAML) or a PSL 2.3 ``.data`` file.

Schema file (``<rules>.schema.toml`` or ``schema.toml`` in the same folder)::

    [predicates.ISTYPE]
    args = ["object", "class", "image"]
    open = true
    domains = { class = ["ped", "tr_sign", "tr_signal"] }

    [predicates.DISTANCE]
    args = ["object1", "object2", "image"]   # open = false: observed (closed)

A top-level ``partition_by = "image"`` (before the tables) names the argument that
partitions the rules, for ``pslc infer --stream`` (docs/scale.md); it must be an
argument name of a declared predicate.
"""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from pslc.diagnostics import Diagnostic
from pslc.errors import ConfigError


class PredicateDecl(BaseModel):
    """One predicate's declaration."""

    model_config = ConfigDict(extra="forbid")

    name: str = Field(pattern=r"^[A-Za-z0-9_]+$")  # ASCII, as the reference's lexer
    arity: int | None = Field(default=None, ge=1, le=1000)
    args: list[str] | None = None
    open: bool | None = None
    domains: dict[str, list[str]] = Field(default_factory=dict)

    @model_validator(mode="after")
    def _check(self) -> "PredicateDecl":
        if self.arity is None and self.args is None:
            raise ValueError("give `arity` or `args`")
        if self.arity is None:
            self.arity = len(self.args)
        if self.args is None:
            self.args = [f"arg{i}" for i in range(self.arity)]
        if len(self.args) != self.arity:
            raise ValueError(f"`args` has {len(self.args)} names but `arity` is {self.arity}")
        for key in self.domains:
            if key not in self.args and not (key.isascii() and key.isdigit() and int(key) < self.arity):
                raise ValueError(f"domain for unknown argument `{key}` (arguments: {self.args})")
        return self

    def domain_list(self) -> tuple[frozenset[str] | None, ...]:
        out = []
        for i, a in enumerate(self.args):
            d = self.domains.get(a, self.domains.get(str(i)))
            out.append(frozenset(d) if d is not None else None)
        return tuple(out)


class Schema(BaseModel):
    """All declarations, keyed by upper-cased predicate name."""

    predicates: dict[str, PredicateDecl] = Field(default_factory=dict)
    origin: str | None = None
    partition_by: str | None = None  # the argument name that partitions the rules (docs/scale.md)

    def get(self, name: str) -> PredicateDecl | None:
        return self.predicates.get(name.upper())


def _error(path: Path | str, message: str, help: str | None = None, line: int | None = None) -> ConfigError:
    return ConfigError(Diagnostic("PSL401", message, path=str(path), line=line, help=help))


def _key_line(text: str | None, key: str) -> int | None:
    """The line of a top-level ``key = ...`` / ``"key": ...`` in the file's text."""
    pat = re.compile(rf"""^\s*["']?{re.escape(key)}["']?\s*[=:]""")
    for i, line in enumerate((text or "").splitlines(), 1):
        if pat.match(line):
            return i
    return None


def _partition_by(raw: dict, preds: dict[str, PredicateDecl], origin: str, text: str | None) -> str | None:
    value = raw.get("partition_by")
    if value is None:
        return None
    line = _key_line(text, "partition_by")
    if not isinstance(value, str) or not value.strip():
        raise _error(origin, "`partition_by` must be the name of a predicate argument", line=line,
                     help='for example `partition_by = "image"`, before the `[predicates.…]` tables')
    if not any(value in d.args for d in preds.values()):
        names = sorted({a for d in preds.values() for a in d.args})
        raise _error(origin, f"`partition_by = \"{value}\"`: no declared predicate has an argument of that name",
                     line=line, help=f"the declared argument names are {', '.join(names) or 'none'}")
    return value


DECL_HELP = "a declaration is `[predicates.NAME]` with `args = [...]`, `open = true|false`"


def predicate_decl(key: str, body: dict | None) -> PredicateDecl | str:
    """The declaration of the table ``[predicates.KEY]``, or the message saying what is wrong
    with it (the schema file reader raises it; the language server shows it in place)."""
    body = dict(body or {})
    body.setdefault("name", key)
    try:
        return PredicateDecl(**body)
    except ValidationError as e:
        first = e.errors()[0]
        loc = ".".join(str(x) for x in first["loc"])
        return f"predicate `{key}`: {first['msg']}" + (f" (at `{loc}`)" if loc else "")


def _decl_line(text: str | None, key: str) -> int | None:
    """The line of ``[predicates.KEY]`` (TOML) or of a ``KEY:`` / ``"KEY":`` key (JSON, YAML)."""
    k = re.escape(key)
    pat = re.compile(rf"""^\s*(\[\s*predicates\s*\.\s*["']?{k}["']?\s*\]|["']?{k}["']?\s*[=:])""")
    for i, line in enumerate((text or "").splitlines(), 1):
        if pat.match(line):
            return i
    return None


def _declarations(raw: dict, origin: str, text: str | None) -> dict:
    """The ``predicates`` table: a mapping of names to tables (or nothing)."""
    table = raw.get("predicates")
    if table is None:
        return {}
    if not isinstance(table, dict):
        raise _error(origin, "`predicates` must be a table of declarations, one per predicate",
                     help=DECL_HELP, line=_key_line(text, "predicates"))
    for key, body in table.items():
        if body is not None and not isinstance(body, dict):
            raise _error(origin, f"predicate `{str(key)[:60]}`: its declaration must be a table, "
                                 f"not {type(body).__name__}", help=DECL_HELP, line=_decl_line(text, str(key)))
    return table


def _from_mapping(raw: dict, origin: str, text: str | None = None) -> Schema:
    preds = {}
    for key, body in _declarations(raw, origin, text).items():
        decl = predicate_decl(str(key), body)
        if isinstance(decl, str):
            raise _error(origin, decl, help=DECL_HELP, line=_decl_line(text, str(key)))
        preds[decl.name.upper()] = decl
    return Schema(predicates=preds, origin=origin, partition_by=_partition_by(raw, preds, origin, text))


def load_schema_file(path: Path) -> Schema:
    """Load a ``.toml``/``.json``/``.yaml`` schema file, a PSL 2.4 runtime config or a ``.data`` file."""
    path = Path(path)
    from pslc.textio import not_a_regular_file

    kind = not_a_regular_file(path)
    if kind not in (None, "missing"):  # a FIFO would block, /dev/zero never end
        raise _error(path, f"cannot read schema: `{path}` is {kind}, not a file", help="name a schema file")
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise _error(path, f"cannot read schema: {e}")
    suffix = path.suffix.lower()
    if suffix == ".toml":
        try:
            raw = tomllib.loads(text)
        except tomllib.TOMLDecodeError as e:
            m = re.search(r"line (\d+)", str(e))
            raise _error(path, f"invalid TOML: {e}", line=int(m.group(1)) if m else None)
        return _from_mapping(raw, str(path), text)
    raw = _load_json_or_yaml(path, text)
    if suffix == ".data":
        return schema_from_data_file(raw, path)
    if isinstance(raw, dict) and isinstance(raw.get("predicates"), dict) and any(
            "/" in str(k) for k in raw["predicates"]):
        return schema_from_runtime_config(raw, path)
    if not isinstance(raw, dict):
        raise _error(path, "schema must be a mapping with a `predicates` table")
    return _from_mapping(raw, str(path), text)


def _load_json_or_yaml(path: Path, text: str):
    import yaml

    from pslc.textio import LenientJSONError, StructuredError, load_yaml, loads_lenient_json

    try:
        if path.suffix.lower() == ".json":  # the reference's lenient JSON: comments, trailing commas
            return loads_lenient_json(text)  # duplicate keys, deep nesting, huge numbers: errors
        return load_yaml(text)
    except LenientJSONError as e:
        raise _error(path, f"invalid JSON: {e.msg}", line=e.line)
    except StructuredError as e:  # YAML: duplicate keys, deep nesting, unreadable numbers
        raise _error(path, f"invalid YAML: {e.msg}", line=e.line)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        raise _error(path, f"invalid YAML: {getattr(e, 'problem', e)}",
                     line=mark.line + 1 if mark is not None else None)


_NAME_ARITY = re.compile(r"^(\w+)/(\d+)$", re.ASCII)  # ASCII digits only, as the reference


def _check_arity(path, key, arity) -> None:
    if isinstance(arity, bool) or not isinstance(arity, int) or not 1 <= arity <= 1000:
        shown = str(key)[:60]
        raise _error(path, f"predicate `{shown}`: arity must be an integer from 1 to 1000",
                     help="write it as `Name/2`")


def _checked_decl(path, key, name: str, arity: int, is_open: bool) -> PredicateDecl:
    try:
        return PredicateDecl(name=name, arity=arity, open=is_open)
    except ValidationError:
        raise _error(path, f"predicate `{str(key)[:60]}`: a predicate name is ASCII letters, digits and `_`",
                     help="write it as `Name/2`") from None


def schema_from_runtime_config(raw: dict, path: Path | str) -> Schema:
    """PSL 2.4 runtime config: ``{"predicates": {"Name/2": {"targets": [...], ...}}}``.

    A predicate is open when it has targets or ``force-open``, as in the reference.
    """
    preds = {}
    for key, body in _declarations(raw, str(path), None).items():
        body = body or {}
        key = str(key)
        m = _NAME_ARITY.match(key.strip())
        name = m.group(1) if m else key.strip()
        arity = int(m.group(2)) if m else body.get("arity")
        if arity is None and isinstance(body.get("types"), list) and body["types"]:
            arity = len(body["types"])
        if arity is None:
            raise _error(path, f"predicate `{key}` has no arity", help="write it as `Name/2` or give `arity`")
        _check_arity(path, key, arity)
        targets = body.get("targets")
        is_open = bool(targets) or bool(body.get("force-open", False))
        preds[name.upper()] = _checked_decl(path, key, name, int(arity), is_open)
    return Schema(predicates=preds, origin=str(path))


def schema_from_data_file(raw: dict, path: Path | str) -> Schema:
    """PSL 2.3 ``.data`` file: ``predicates: {Name/2: open|closed}``."""
    if not isinstance(raw, dict) or "predicates" not in raw:
        raise _error(path, "a .data file needs a `predicates` section")
    preds = {}
    table = raw.get("predicates") or {}
    if not isinstance(table, dict):
        raise _error(path, "the `predicates` section must map `Name/arity` to `open` or `closed`",
                     help="write it as `Name/2: open`")
    for key, body in table.items():
        m = _NAME_ARITY.match(str(key).strip())
        props = body if isinstance(body, list) else [body]
        props = [str(p).lower() for p in props if not isinstance(p, dict)]
        types = next((p["types"] for p in (body if isinstance(body, list) else []) if isinstance(p, dict)
                      and "types" in p), None)
        if m:
            name, arity = m.group(1), int(m.group(2))
        elif isinstance(types, list) and types:
            name, arity = str(key), len(types)
        else:
            raise _error(path, f"predicate `{key}` has no arity", help="write it as `Name/2: open`")
        _check_arity(path, key, arity)
        if "open" not in props and "closed" not in props:
            raise _error(path, f"predicate `{key}` must be declared `open` or `closed`")
        preds[name.upper()] = _checked_decl(path, key, name, arity, "open" in props)
    return Schema(predicates=preds, origin=str(path))


def find_schema(rules_path: Path) -> Path | None:
    """The schema beside a rule file: ``<stem>.schema.toml``, then ``schema.toml``, then
    the only ``*.schema.toml`` in the folder (so variants of one rule set can share it)."""
    for cand in (rules_path.with_name(rules_path.stem + ".schema.toml"),
                 rules_path.with_name("schema.toml")):
        if cand.is_file():
            return cand
    try:
        others = sorted(p for p in rules_path.parent.glob("*.schema.toml") if p.is_file())
    except OSError:
        return None
    return others[0] if len(others) == 1 else None
