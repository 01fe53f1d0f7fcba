"""Data specifications: the values every data source is read into, and the checks the
readers share.

A :class:`DataSpec` holds the predicates of a source and, for each of their
``observations``/``targets``/``truth`` sections, the items of each split; the readers
that fill one are :mod:`pslc.data.config` (PSL 2.4 runtime configs, and
:func:`~pslc.data.config.load_spec`, which picks the reader), :mod:`pslc.data.datafile`
(PSL 2.3 ``.data`` files) and :mod:`pslc.data.sources` (data folders, Python objects).
"""

from __future__ import annotations

import difflib
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pslc.diagnostics import Diagnostic, Severity
from pslc.textio import LenientJSONError, loads_lenient_json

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

NAME = re.compile(r"^\w+$", re.ASCII)  # ASCII letters, digits and `_`, as the reference's lexer
ARITY_DIGITS = re.compile(r"[+-]?[0-9]+\Z")  # ASCII digits only, as the lexer reads numbers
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


def did_you_mean(key: str, allowed) -> str:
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

        from pslc.textio import StructuredError, load_yaml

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


def check_path(spec: DataSpec, p: Path, line: int | None, what: str, pred: str) -> bool:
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


def parse_name_key(spec: DataSpec, key: Any, line: int | None) -> tuple[str, int | None] | None:
    k = str(key).strip()
    parts = k.split("/")
    if len(parts) > 2:
        spec.error("PSL401", f"predicate `{k}`: a name may not contain a slash", line=line,
                   help="write the predicate as `Name/arity`, e.g. `Knows/2`")
        return None
    name = parts[0].strip()
    if not NAME.match(name):
        spec.error("PSL401", f"invalid predicate name `{name}`", line=line,
                   help="predicate names use ASCII letters, digits and `_` only")
        return None
    arity = None
    if len(parts) == 2:
        digits = parts[1].strip()
        try:
            if not ARITY_DIGITS.match(digits):  # int() also reads "٢", "２" and "1_0"
                raise ValueError(digits)
            arity = int(digits)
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


