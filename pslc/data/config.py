"""Data specifications: what to load, from where.

Four sources give one :class:`DataSpec` (predicates, and for each of its
``observations``/``targets``/``truth`` sections the items of each split):

* a PSL 2.4 runtime config, JSON (the reference's lenient JSON: comments, trailing
  commas, single quotes, leading zeros and ``+``) or YAML;
* a PSL 2.3 ``.data`` file (YAML);
* a folder of ``<pred>_obs.tsv`` / ``<pred>_targets.tsv`` / ``<pred>_truth.tsv``;
* Python objects: ``{pred: {"observations": rows | ndarray | DataFrame | path, ...}}``.

The structure is checked the way the reference's ``RuntimeConfig`` (Jackson, unknown
properties rejected) and 2.x ``DataLoader`` check it, with the config line in each
message. Reading the data itself is :mod:`pslc.data.tsv`'s job.
"""

from __future__ import annotations

import difflib
import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pslc.diagnostics import Diagnostic, Severity

PARTS = ("observations", "targets", "truth")
SPLITS = ("all", "learn", "validation", "infer")

CONFIG_TOP_KEYS = ("rules", "predicates", "options", "learn", "infer", "validation")
CONFIG_SPLIT_KEYS = ("rules", "options")
CONFIG_PREDICATE_KEYS = ("name", "arity", "types", "force-open", "observations", "targets", "truth",
                         "function", "model", "evaluations", "options")
DATA_TOP_KEYS = ("predicates", "observations", "targets", "truth")
DATA_PREDICATE_PROPERTIES = ("open", "closed", "block", "types", "implementation")
PYTHON_PREDICATE_KEYS = ("observations", "targets", "truth", "force-open", "arity", "types")

DATA_EXTS = (".tsv", ".txt", ".csv")
DIR_SUFFIXES = {"obs": "observations", "observations": "observations", "observed": "observations",
                "targets": "targets", "target": "targets", "truth": "truth"}

_NAME = re.compile(r"^\w+$")
MAX_ARITY = 1000  # a predicate's arguments; more is a typo (and would not fit a ground row)


@dataclass
class Item:
    """One element of a data section: a file, inline rows, or a Python object."""

    path: Path | None = None
    rows: list[list[str]] | None = None
    obj: Any = None
    origin: str | None = None  # the config (or label) that names it, for messages
    line: int | None = None  # the config line that names it

    @property
    def label(self) -> str:
        if self.path is not None:
            return str(self.path)
        return self.origin or "<python>"


@dataclass
class PredicateSpec:
    key: str  # as written (``Knows/2``)
    name: str  # upper-cased
    arity: int | None = None
    force_open: bool = False
    declared_open: bool | None = None  # .data files (and models) declare open/closed
    sections: dict[str, dict[str, list[Item]]] = field(default_factory=dict)
    line: int | None = None
    types: list[str] | None = None

    def items(self, part: str, splits: tuple[str, ...] = SPLITS) -> list[Item]:
        sec = self.sections.get(part, {})
        return [it for s in splits for it in sec.get(s, [])]

    def add(self, part: str, split: str, item: Item) -> None:
        self.sections.setdefault(part, {}).setdefault(split, []).append(item)

    def has_split(self, split: str) -> bool:
        return any(self.sections.get(p, {}).get(split) for p in PARTS)


@dataclass
class DataSpec:
    kind: str  # "config" | "data" | "directory" | "python"
    origin: Path | None
    predicates: dict[str, PredicateSpec] = field(default_factory=dict)
    rules: str | Path | list[str] | None = None
    split_rules: dict[str, Path | list[str]] = field(default_factory=dict)
    options: dict[str, str] = field(default_factory=dict)
    split_options: dict[str, dict[str, str]] = field(default_factory=dict)
    diagnostics: list[Diagnostic] = field(default_factory=list)

    @property
    def has_errors(self) -> bool:
        return any(d.severity is Severity.ERROR for d in self.diagnostics)

    def error(self, code: str, message: str, *, line: int | None = None, column: int | None = None,
              help: str | None = None, path: str | None = None, notes: tuple[str, ...] = ()) -> None:
        self.diagnostics.append(Diagnostic(code, message, path=path or (str(self.origin) if self.origin else None),
                                           line=line, column=column, help=help, notes=notes))

    def note(self, code: str, message: str, **kw) -> None:
        self.error(code, message, **kw)


class SpecError(Exception):
    """A source that cannot be read at all (its diagnostics say why)."""

    def __init__(self, diagnostics: list[Diagnostic]):
        super().__init__(diagnostics[0].message if diagnostics else "invalid data source")
        self.diagnostics = diagnostics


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
    numbers are errors too (:mod:`pslc.data.structured`)."""
    from pslc.data.structured import StructuredError, loads_json

    try:
        return loads_json(to_strict_json(text))
    except StructuredError as e:
        raise LenientJSONError(e.msg, e.line, e.column) from None


# -- locating keys in the text -----------------------------------------------------------------
class Locator:
    """Finds the line of a key path in JSON or YAML text (by searching, in order)."""

    def __init__(self, text: str):
        self.text = text

    def line_of(self, *keys: str) -> int | None:
        pos, found = 0, None
        for k in keys:
            if k is None:
                continue
            pat = re.compile(r"""(?:"%s"|'%s'|(?<![\w/."'-])%s)\s*:""" % ((re.escape(str(k)),) * 3))
            m = pat.search(self.text, pos)
            if m is None:
                break
            pos, found = m.start(), m.start()
        if found is None:
            return None
        return self.text.count("\n", 0, found) + 1


def _did_you_mean(key: str, allowed) -> str:
    close = difflib.get_close_matches(str(key), list(allowed), n=1, cutoff=0.6)
    return f"did you mean `{close[0]}`? " if close else ""


def scalar_str(v: Any) -> str:
    """A config scalar as the reference's ``JsonNode.asText()`` gives it."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if v is None:
        return "null"
    return str(v)


# -- reading a config-like file -----------------------------------------------------------------
def read_structured(path: Path) -> tuple[Any, str, Locator]:
    """Parse a JSON/YAML file (lenient JSON for ``.json``); raises SpecError."""
    from pslc.data.tsv import read_text_bytes

    data, err = read_text_bytes(path, "config")
    if err is not None:
        raise SpecError([err])
    text = data.decode("utf-8")
    p = str(path)
    if not text.strip():
        raise SpecError([Diagnostic("PSL401", f"config `{p}` is empty", path=p,
                                    help="a runtime config needs at least `predicates`")])
    if path.suffix.lower() == ".json":
        try:
            raw = loads_lenient_json(text)
        except LenientJSONError as e:
            raise SpecError([Diagnostic("PSL401", f"invalid JSON: {e.msg}", path=p, line=e.line,
                                        column=e.column,
                                        help="give each key once" if e.msg.startswith("duplicate") else
                                        "keep the nesting to what the config format needs"
                                        if e.msg.startswith("nested") else
                                        "comments, trailing commas and single quotes are fine; "
                                        "check for a missing comma or bracket just before this point")])
    else:
        import yaml

        from pslc.data.structured import StructuredError, load_yaml

        try:
            raw = load_yaml(text)
        except StructuredError as e:
            raise SpecError([Diagnostic("PSL401", f"invalid YAML: {e.msg}", path=p, line=e.line,
                                        column=e.column, help="give each key once, and keep the "
                                        "nesting to what the config format needs")])
        except yaml.YAMLError as e:
            mark = getattr(e, "problem_mark", None)
            problem = getattr(e, "problem", None) or str(e)
            raise SpecError([Diagnostic("PSL401", f"invalid YAML: {problem}", path=p,
                                        line=mark.line + 1 if mark is not None else None,
                                        column=mark.column + 1 if mark is not None else None,
                                        help="YAML indentation must use spaces, and a `key: value` "
                                             "needs a space after the colon")])
    return raw, text, Locator(text)


def looks_like_data_file(raw: Any) -> bool:
    """Is this parsed YAML a PSL 2.3 ``.data`` file rather than a runtime config?"""
    if not isinstance(raw, dict):
        return False
    if any(k in raw for k in ("observations", "targets", "truth")):
        return True
    preds = raw.get("predicates")
    if isinstance(preds, dict) and preds and not any(k in raw for k in ("rules", "options", "learn", "infer")):
        return all(not isinstance(v, dict) for v in preds.values())
    return False


def _check_path(spec: DataSpec, p: Path, line: int | None, what: str, pred: str) -> bool:
    from pslc.data.tsv import not_a_regular_file

    kind = not_a_regular_file(p)
    if kind is None:
        return True
    if kind != "missing":
        spec.error("PSL404", f"{what} of {pred}: `{p}` is {kind}, not a readable file", line=line,
                   help="name the data file itself")
        return False
    spec.error("PSL403", f"{what} of {pred}: `{p}` does not exist", line=line,
               help=f"paths are relative to the folder of {spec.origin.name if spec.origin else 'the config'} "
                    f"({spec.origin.parent if spec.origin else '.'})")
    return False


def _parse_name_key(spec: DataSpec, key: Any, line: int | None) -> tuple[str, int | None] | None:
    k = str(key).strip()
    parts = k.split("/")
    if len(parts) > 2:
        spec.error("PSL401", f"predicate `{k}`: a name may not contain a slash", line=line,
                   help="write the predicate as `Name/arity`, e.g. `Knows/2`")
        return None
    name = parts[0].strip()
    if not _NAME.match(name):
        spec.error("PSL401", f"invalid predicate name `{name}`", line=line,
                   help="predicate names use letters, digits and `_` only")
        return None
    arity = None
    if len(parts) == 2:
        try:
            arity = int(parts[1].strip())
        except ValueError:
            spec.error("PSL401", f"predicate `{k}`: `{parts[1]}` is not an arity", line=line,
                       help="write the predicate as `Name/arity`, e.g. `Knows/2`")
            return None
        if arity <= 0 or arity > MAX_ARITY:
            shown = arity if len(parts[1].strip()) <= 20 else parts[1].strip()[:20] + "…"
            spec.error("PSL415", f"predicate `{k[:60]}`: arity must be an integer from 1 to {MAX_ARITY}, "
                       f"found {shown}", line=line, help="write the predicate as `Name/arity`, e.g. `Knows/2`")
            return None
    return name, arity


def _options(spec: DataSpec, raw: Any, line: int | None, where: str) -> dict[str, str]:
    if raw is None:
        return {}
    if not isinstance(raw, dict):
        spec.error("PSL401", f"`{where}` must be a mapping of option names to values", line=line,
                   help='write options as {"inference.normalize": "false"}')
        return {}
    return {str(k): scalar_str(v) for k, v in raw.items()}


def _rules(spec: DataSpec, raw: Any, base: Path, line: int | None, where: str):
    if raw is None:
        return None
    if isinstance(raw, str):
        p = base / raw
        if not p.is_file():
            spec.error("PSL403", f"rule file `{p}` (from `{where}`) does not exist", line=line,
                       help="`rules` is a path to a .psl file, relative to the config, or a list of rules")
        return p
    if isinstance(raw, list) and all(isinstance(r, str) for r in raw):
        return list(raw)
    spec.error("PSL401", f"`{where}` must be a path to a .psl file or a list of rule strings", line=line,
               help='"rules": "model.psl"  or  "rules": ["1.0: A(X) >> B(X) ^2"]')
    return None


def read_runtime_config(path: Path, raw: Any = None, loc: Locator | None = None) -> DataSpec:
    """A PSL 2.4 runtime config (``psl-reference.md`` §5.2)."""
    if raw is None:
        raw, _, loc = read_structured(path)
    spec = DataSpec("config", path)
    base = path.parent
    if not isinstance(raw, dict):
        spec.error("PSL401", "a runtime config must be a mapping with `predicates` (and `rules`, `options`)",
                   line=1, help='{"rules": "model.psl", "predicates": {"Knows/2": {"observations": [...]}}}')
        raise SpecError(spec.diagnostics)
    for k in raw:
        if k not in CONFIG_TOP_KEYS:
            spec.error("PSL402", f"unknown top-level key `{k}` in the runtime config", line=loc.line_of(k),
                       help=_did_you_mean(k, CONFIG_TOP_KEYS) + "allowed: " + ", ".join(CONFIG_TOP_KEYS))
    spec.rules = _rules(spec, raw.get("rules"), base, loc.line_of("rules"), "rules")
    spec.options = _options(spec, raw.get("options"), loc.line_of("options"), "options")
    for split in ("learn", "infer", "validation"):
        block = raw.get(split)
        if block is None:
            continue
        line = loc.line_of(split)
        if not isinstance(block, dict):
            spec.error("PSL401", f"`{split}` must be a mapping with `rules` and/or `options`", line=line,
                       help=f'"{split}": {{"rules": "model.psl", "options": {{...}}}}')
            continue
        for k in block:
            if k not in CONFIG_SPLIT_KEYS:
                spec.error("PSL402", f"unknown key `{k}` in `{split}`", line=loc.line_of(split, k),
                           help=_did_you_mean(k, CONFIG_SPLIT_KEYS) + "allowed: rules, options")
        r = _rules(spec, block.get("rules"), base, loc.line_of(split, "rules"), f"{split}.rules")
        if r:
            spec.split_rules[split] = r
        spec.split_options[split] = _options(spec, block.get("options"), loc.line_of(split, "options"),
                                             f"{split}.options")
    preds = raw.get("predicates")
    if preds is None:
        preds = {}
    if not isinstance(preds, dict):
        spec.error("PSL401", "`predicates` must be a mapping of `Name/arity` to predicate settings",
                   line=loc.line_of("predicates"),
                   help='"predicates": {"Knows/2": {"observations": ["knows_obs.tsv"]}}')
        raise SpecError(spec.diagnostics)
    for key, body in preds.items():
        line = loc.line_of("predicates", key)
        parsed = _parse_name_key(spec, key, line)
        if parsed is None:
            continue
        name, arity = parsed
        upper = name.upper()
        if upper in spec.predicates:
            spec.error("PSL401", f"predicate {upper} is declared twice (`{spec.predicates[upper].key}` and `{key}`)",
                       line=line, help="PSL names are case-insensitive; merge the two entries")
            continue
        ps = PredicateSpec(str(key), upper, arity, line=line)
        spec.predicates[upper] = ps
        if body is None:
            body = {}
        if not isinstance(body, dict):
            spec.error("PSL401", f"predicate `{key}`: its settings must be a mapping", line=line,
                       help='"Knows/2": {"observations": ["knows_obs.tsv"]}')
            continue
        for k in body:
            if k not in CONFIG_PREDICATE_KEYS:
                spec.error("PSL402", f"predicate `{key}`: unknown key `{k}`", line=loc.line_of("predicates", key, k) or line,
                           help=_did_you_mean(k, CONFIG_PREDICATE_KEYS) + "allowed: " + ", ".join(CONFIG_PREDICATE_KEYS))
        if body.get("name") is not None and str(body["name"]) != name:
            spec.error("PSL401", f"predicate `{key}`: `name` is `{body['name']}`", line=line,
                       help="leave `name` out; the key gives the name")
        a = body.get("arity")
        if a is not None:
            if isinstance(a, bool) or not isinstance(a, int) or a <= 0 or a > MAX_ARITY:
                spec.error("PSL415", f"predicate `{key}`: `arity` must be a positive integer, found {a!r}",
                           line=loc.line_of("predicates", key, "arity") or line,
                           help=f'"arity": 2, or write the key as `{name}/2`')
            elif ps.arity is not None and ps.arity != a:
                spec.error("PSL415", f"predicate `{key}`: arity {a} disagrees with `/{ps.arity}` in its name",
                           line=loc.line_of("predicates", key, "arity") or line, help="give the arity once")
            else:
                ps.arity = a
        types = body.get("types")
        if types is not None:
            if not isinstance(types, list) or not all(isinstance(t, str) for t in types):
                spec.error("PSL401", f"predicate `{key}`: `types` must be a list of type names",
                           line=loc.line_of("predicates", key, "types") or line,
                           help='"types": ["UniqueStringID", "UniqueStringID"]')
            elif types:
                if ps.arity is not None and len(types) != ps.arity:
                    spec.error("PSL415", f"predicate `{key}`: {len(types)} types for arity {ps.arity}",
                               line=loc.line_of("predicates", key, "types") or line,
                               help="give one type per argument")
                else:
                    ps.arity = len(types)
                    ps.types = list(types)
        fo = body.get("force-open")
        if fo is not None:
            if isinstance(fo, str) and fo.lower() in ("true", "false"):
                fo = fo.lower() == "true"
            if not isinstance(fo, bool):
                spec.error("PSL401", f"predicate `{key}`: `force-open` must be true or false",
                           line=loc.line_of("predicates", key, "force-open") or line,
                           help='"force-open": true makes the predicate open without targets')
            else:
                ps.force_open = fo
        for k in ("function", "model"):
            if body.get(k) is not None:
                spec.error("PSL421", f"predicate `{key}`: `{k}` predicates (Java classes) are not supported",
                           line=loc.line_of("predicates", key, k) or line,
                           help="precompute the values and give them as observations")
        for part in PARTS:
            sec = body.get(part)
            if sec is None:
                continue
            sline = loc.line_of("predicates", key, part) or line
            if isinstance(sec, list):
                groups = {"all": sec}
            elif isinstance(sec, dict):
                groups = {}
                for s, v in sec.items():
                    if s not in SPLITS:
                        spec.error("PSL402", f"predicate `{key}`: unknown split `{s}` in `{part}`",
                                   line=loc.line_of("predicates", key, part, s) or sline,
                                   help=_did_you_mean(s, SPLITS) + "splits are all, learn, validation, infer")
                        continue
                    if not isinstance(v, list):
                        spec.error("PSL401", f"predicate `{key}`: `{part}.{s}` must be a list of paths or rows",
                                   line=loc.line_of("predicates", key, part, s) or sline,
                                   help=f'"{s}": ["{name.lower()}_{part}.tsv"]')
                        continue
                    groups[s] = v
            else:
                spec.error("PSL401", f"predicate `{key}`: `{part}` must be a list (of paths or rows) "
                           f"or an object split by all/learn/infer", line=sline,
                           help=f'"{part}": ["{scalar_str(sec)}"]' if isinstance(sec, str) else None)
                continue
            for split, elems in groups.items():
                for i, el in enumerate(elems):
                    if isinstance(el, str):
                        p = base / el
                        if _check_path(spec, p, sline, part, key):
                            ps.add(part, split, Item(path=p, origin=str(path), line=sline))
                    elif isinstance(el, list):
                        if any(isinstance(x, (list, dict)) for x in el):
                            spec.error("PSL401", f"predicate `{key}`: inline row {i + 1} of `{part}` holds a "
                                       f"list or mapping", line=sline,
                                       help='an inline row is a list of constants and an optional value: ["a", "b", 0.7]')
                            continue
                        ps.add(part, split, Item(rows=[[scalar_str(x) for x in el]], origin=str(path), line=sline))
                    else:
                        spec.error("PSL401", f"predicate `{key}`: element {i + 1} of `{part}` must be a path "
                                   f"or an inline row, found {scalar_str(el)!r}", line=sline,
                                   help='"observations": ["knows_obs.tsv", ["alice", "bob", 0.7]]')
        _merge_inline(ps)
    return spec


def _merge_inline(ps: PredicateSpec) -> None:
    """Consecutive inline rows of one section become one item (one table)."""
    for groups in ps.sections.values():
        for split, items in groups.items():
            merged: list[Item] = []
            for it in items:
                if it.rows is not None and merged and merged[-1].rows is not None:
                    merged[-1].rows.extend(it.rows)
                else:
                    merged.append(it)
            groups[split] = merged


def read_data_file(path: Path, raw: Any = None, loc: Locator | None = None) -> DataSpec:
    """A PSL 2.3 ``.data`` file (``psl-reference.md`` §5.1)."""
    if raw is None:
        raw, _, loc = read_structured(path)
    spec = DataSpec("data", path)
    base = path.parent
    if not isinstance(raw, dict):
        spec.error("PSL401", "a .data file must be a mapping with `predicates`, `observations`, "
                   "`targets`, `truth`", line=1, help="predicates:\n  Knows/2: open")
        raise SpecError(spec.diagnostics)
    for k in raw:
        if k not in DATA_TOP_KEYS:
            spec.error("PSL402", f"unknown top-level key `{k}` in the .data file", line=loc.line_of(k),
                       help=_did_you_mean(k, DATA_TOP_KEYS) + "allowed: " + ", ".join(DATA_TOP_KEYS))
    if "predicates" not in raw:
        spec.error("PSL401", "a .data file needs a `predicates` section", line=1,
                   help="predicates:\n  Knows/2: open\n  Lived/2: closed")
        raise SpecError(spec.diagnostics)
    preds = raw.get("predicates") or {}
    if not isinstance(preds, dict):
        spec.error("PSL401", "`predicates` must map `Name/arity` to `open` or `closed`",
                   line=loc.line_of("predicates"), help="predicates:\n  Knows/2: open")
        raise SpecError(spec.diagnostics)
    for key, body in preds.items():
        line = loc.line_of("predicates", key)
        parsed = _parse_name_key(spec, key, line)
        if parsed is None:
            continue
        name, arity = parsed
        props = body if isinstance(body, list) else [body]
        flags: set[str] = set()
        types = None
        ok = True
        for prop in props:
            if isinstance(prop, dict):
                for pk, pv in prop.items():
                    pk_s = str(pk).lower()
                    if pk_s == "types":
                        types = pv if isinstance(pv, list) else None
                        if types is None:
                            spec.error("PSL401", f"predicate `{key}`: `types` must be a list", line=line,
                                       help=f"{key}: [open, {{types: [UniqueStringID, ...]}}]")
                            ok = False
                    elif pk_s == "implementation":
                        spec.error("PSL421", f"predicate `{key}`: external functions (`implementation`) "
                                   "are not supported", line=line,
                                   help="precompute the values and give them as observations")
                        ok = False
                    else:
                        spec.error("PSL402", f"predicate `{key}`: unknown property `{pk}`", line=line,
                                   help="properties: " + ", ".join(DATA_PREDICATE_PROPERTIES))
                        ok = False
            else:
                word = scalar_str(prop).strip().lower()
                if word in ("open", "closed", "block"):
                    flags.add(word)
                else:
                    spec.error("PSL402", f"predicate `{key}`: unknown property `{scalar_str(prop)}`",
                               line=line, help=_did_you_mean(word, ("open", "closed", "block"))
                               + "declare each predicate `open` or `closed`")
                    ok = False
        if types is not None:
            if arity is not None and len(types) != arity:
                spec.error("PSL415", f"predicate `{key}`: {len(types)} types for arity {arity}", line=line,
                       help="give one type per argument")
                ok = False
            arity = arity or len(types)
        if arity is None:
            spec.error("PSL415", f"predicate `{key}` has no arity", line=line,
                       help=f"write it as `{name}/2: open` (the number of arguments)")
            ok = False
        if ok and "open" in flags and "closed" in flags:
            spec.error("PSL401", f"predicate `{key}` is declared both open and closed", line=line,
                       help="keep one: `open` (it has targets) or `closed` (observed only)")
            ok = False
        elif ok and not flags & {"open", "closed"}:
            spec.error("PSL401", f"predicate `{key}` must be declared `open` or `closed`", line=line,
                       help=f"`{key}: open` for a predicate with targets, `closed` for observed data")
            ok = False
        upper = name.upper()
        if upper in spec.predicates:
            spec.error("PSL401", f"predicate {upper} is declared twice", line=line,
                       help="PSL names are case-insensitive; keep one declaration")
            continue
        spec.predicates[upper] = PredicateSpec(str(key), upper, arity, declared_open="open" in flags,
                                               line=line, types=types)
    if not spec.has_errors:
        # the declarations, as the schema loader reads them (one reader for both)
        from pslc.errors import ConfigError
        from pslc.model.schema import schema_from_data_file

        try:
            schema = schema_from_data_file(raw, path)
        except ConfigError as e:
            spec.diagnostics.extend(e.diagnostics)
        else:
            for upper, decl in schema.predicates.items():
                ps = spec.predicates.get(upper)
                if ps is not None:
                    ps.arity, ps.declared_open = decl.arity, bool(decl.open)
    for part in PARTS:
        sec = raw.get(part)
        if sec is None:
            continue
        pline = loc.line_of(part)
        if not isinstance(sec, dict):
            spec.error("PSL401", f"`{part}` must map predicate names to files", line=pline,
                       help=f"{part}:\n  Knows: knows_{part}.txt")
            continue
        for pname, paths in sec.items():
            line = loc.line_of(part, pname) or pline
            pn = str(pname).split("/")[0].strip()
            if isinstance(paths, str):
                paths = [paths]
            if not isinstance(paths, list) or not all(isinstance(p, str) for p in paths):
                spec.error("PSL401", f"`{part}` of {pname}: give a file or a list of files", line=line,
                           help=f"{part}:\n  {pname}: [a.txt, b.txt]")
                continue
            ps = spec.predicates.get(pn.upper())
            if ps is None:
                files = ", ".join(f"`{base / p}`" for p in paths)
                known = sorted(p.key for p in spec.predicates.values())
                close = difflib.get_close_matches(pn.upper(), list(spec.predicates), n=1)
                spec.error("PSL414", f"{part} file {files} is for predicate `{pname}`, which `predicates` "
                           "does not declare", line=line,
                           help=(f"did you mean `{spec.predicates[close[0]].key}`? " if close else "")
                           + f"declare it under `predicates` (declared: {', '.join(known) or 'none'})")
                continue
            for p in paths:
                fp = base / p
                if _check_path(spec, fp, line, part, ps.key):
                    ps.add(part, "all", Item(path=fp, origin=str(path), line=line))
    return spec


def scan_directory(path: Path) -> DataSpec:
    """A folder of ``<pred>_obs|_observations|_targets|_truth`` ``.tsv``/``.txt``/``.csv``
    files, names case-insensitive (the layout ``refpsl.py`` and ``gen_paper_data.py`` use)."""
    from pslc.data.tsv import not_a_regular_file

    spec = DataSpec("directory", path)
    try:
        names = sorted(os.listdir(path))
    except OSError as e:
        spec.error("PSL404", f"cannot list data folder `{path}`: {e.strerror or e}", path=str(path),
                   help="check the folder's permissions")
        raise SpecError(spec.diagnostics)
    for fname in names:
        fp = path / fname
        base, ext = os.path.splitext(fname)
        if ext.lower() not in DATA_EXTS:
            continue
        if "_" not in base:
            spec.note("PSL420", f"`{fname}` is not loaded: its name does not end in _obs, _targets or _truth",
                      path=str(fp), help="name data files `<predicate>_obs.tsv`, `_targets.tsv` or `_truth.tsv`")
            continue
        pred, suffix = base.rsplit("_", 1)
        part = DIR_SUFFIXES.get(suffix.lower())
        if part is None or not _NAME.match(pred):
            why = (f"`_{suffix}` is not _obs, _observations, _targets or _truth" if part is None
                   else f"`{pred}` is not a predicate name")
            spec.note("PSL420", f"`{fname}` is not loaded: {why}", path=str(fp),
                      help="name data files `<predicate>_obs.tsv`, `_targets.tsv` or `_truth.tsv`")
            continue
        kind = not_a_regular_file(fp)
        if kind is not None:  # named like a data file: never skipped without a word
            spec.error("PSL404", f"data file `{fname}` is {kind}, not a readable file", path=str(fp),
                       help="replace it with the data file, or rename or remove it")
            continue
        upper = pred.upper()
        ps = spec.predicates.setdefault(upper, PredicateSpec(pred, upper))
        ps.add(part, "all", Item(path=fp, origin=str(path)))
    if not spec.predicates:
        spec.error("PSL403", f"no data files in `{path}`", path=str(path),
                   help="expected files named `<predicate>_obs.tsv`, `<predicate>_targets.tsv`, "
                        "`<predicate>_truth.tsv` (.txt also works)")
        raise SpecError(spec.diagnostics)
    return spec


def _is_split_dict(v: Any) -> bool:
    return isinstance(v, dict) and bool(v) and all(isinstance(k, str) and k in SPLITS for k in v)


def from_python(obj: dict) -> DataSpec:
    """``{pred: {"observations": data, "targets": data, "truth": data, "force-open": bool}}``
    where ``data`` is rows (a list of sequences), a numpy array, a pandas DataFrame, a
    path, a list mixing paths and rows, or a split dict ``{"learn": data, "infer": data}``.
    Keys may be ``Name`` or ``Name/arity``."""
    spec = DataSpec("python", None)
    for key, body in obj.items():
        label = f"<python: {key}>"
        parsed = _parse_name_key(spec, key, None)
        if parsed is None:
            continue
        name, arity = parsed
        upper = name.upper()
        ps = PredicateSpec(str(key), upper, arity)
        if upper in spec.predicates:
            spec.error("PSL401", f"predicate {upper} is given twice", path=label,
                       help="PSL names are case-insensitive; merge the two entries")
            continue
        spec.predicates[upper] = ps
        if not isinstance(body, dict):
            spec.error("PSL401", f"predicate `{key}`: give a mapping with `observations`, `targets`, `truth`",
                       path=label, help='{"Knows/2": {"observations": [("alice", "bob", 0.9)]}}')
            continue
        for k in body:
            if k not in PYTHON_PREDICATE_KEYS:
                spec.error("PSL402", f"predicate `{key}`: unknown key `{k}`", path=label,
                           help=_did_you_mean(k, PYTHON_PREDICATE_KEYS) + "allowed: " + ", ".join(PYTHON_PREDICATE_KEYS))
        a = body.get("arity")
        if a is not None:
            if ps.arity is not None and a != ps.arity:
                spec.error("PSL415", f"predicate `{key}`: arity {a} disagrees with `/{ps.arity}`", path=label,
                           help="give the arity once")
            else:
                ps.arity = int(a)
        if body.get("types") is not None and ps.arity is None:
            ps.arity = len(body["types"])
        ps.force_open = bool(body.get("force-open", False))
        for part in PARTS:
            v = body.get(part)
            if v is None:
                continue
            groups = v if _is_split_dict(v) else {"all": v}
            for split, data in groups.items():
                for i, el in enumerate(_python_items(data)):
                    plabel = f"<python: {upper} {part}" + (f" {split}" if split != "all" else "") + ">"
                    if isinstance(el, (str, os.PathLike)):
                        p = Path(el)
                        if not p.is_file():
                            spec.error("PSL403" if not p.exists() else "PSL404",
                                       f"{part} of {key}: `{p}` " + ("does not exist" if not p.exists() else "is not a file"),
                                       path=str(p), help="relative paths are relative to the working folder "
                                                         f"({Path.cwd()})")
                            continue
                        ps.add(part, split, Item(path=p, origin=plabel))
                    else:
                        ps.add(part, split, Item(obj=el, origin=plabel))
    return spec


def _python_items(data: Any) -> list:
    """Split a Python data value into items: paths, and row containers."""
    if isinstance(data, (str, os.PathLike)):
        return [data]
    if isinstance(data, (list, tuple)) and data and all(isinstance(x, (str, os.PathLike)) for x in data):
        return list(data)  # a list of files, as in a config
    if isinstance(data, list) and any(isinstance(x, (str, os.PathLike)) for x in data):
        out, rows = [], []
        for x in data:
            if isinstance(x, (str, os.PathLike)):
                if rows:
                    out.append(rows)
                    rows = []
                out.append(x)
            else:
                rows.append(x)
        if rows:
            out.append(rows)
        return out
    return [data]


def load_spec(source: Any) -> DataSpec:
    """The data specification of any supported source (raises SpecError when the
    source cannot be read at all)."""
    if isinstance(source, dict):
        return from_python(source)
    if not isinstance(source, (str, os.PathLike)):
        raise SpecError([Diagnostic("PSL401", f"cannot load data from a {type(source).__name__}",
                                    help="pass a config (.json/.yaml), a .data file, a data folder, "
                                         "or a dict of predicates")])
    path = Path(source)
    if path.is_dir():
        return scan_directory(path)
    if not path.exists():
        raise SpecError([Diagnostic("PSL403", f"data source `{path}` does not exist", path=str(path),
                                    help="pass a runtime config (.json/.yaml), a .data file or a data folder")])
    suffix = path.suffix.lower()
    if suffix not in (".json", ".yaml", ".yml", ".data"):
        raise SpecError([Diagnostic("PSL401", f"`{path}` is not a config, .data file or folder", path=str(path),
                                    help="a runtime config ends in .json or .yaml, a PSL 2.3 data file in "
                                         ".data; to load a single TSV file, use a config that names it")])
    raw, _, loc = read_structured(path)
    if suffix == ".data" or (suffix in (".yaml", ".yml") and looks_like_data_file(raw)):
        return read_data_file(path, raw, loc)
    return read_runtime_config(path, raw, loc)
