"""Data specifications: what to load, from where.

Four sources give one :class:`~pslc.data.spec.DataSpec` (predicates, and for each of its
``observations``/``targets``/``truth`` sections the items of each split):

* a PSL 2.4 runtime config, JSON (the reference's lenient JSON: comments, trailing
  commas, single quotes, leading zeros and ``+``) or YAML: this module;
* a PSL 2.3 ``.data`` file (YAML): :mod:`pslc.data.datafile`;
* a folder of ``<pred>_obs.tsv`` / ``<pred>_targets.tsv`` / ``<pred>_truth.tsv``, and
  Python objects ``{pred: {"observations": rows | ndarray | DataFrame | path, ...}}``:
  :mod:`pslc.data.sources`.

:func:`load_spec` picks the reader. The structure is checked the way the reference's
``RuntimeConfig`` (Jackson, unknown properties rejected) and 2.x ``DataLoader`` check it,
with the config line in each message. Reading the data itself is :mod:`pslc.data.tsv`'s
job. The spec types are re-exported here (``from pslc.data.config import DataSpec``).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from pslc.data.datafile import read_data_file
from pslc.data.sources import from_python, scan_directory
from pslc.data.spec import (
    CONFIG_PREDICATE_KEYS,
    CONFIG_SPLIT_KEYS,
    CONFIG_TOP_KEYS,
    MAX_ARITY,
    PARTS,
    SPLITS,
    DataSpec,
    Item,
    Locator,
    PredicateSpec,
    SpecError,
    check_path,
    did_you_mean,
    looks_like_data_file,
    parse_name_key,
    read_structured,
    scalar_str,
)
from pslc.diagnostics import Diagnostic

__all__ = ["PARTS", "SPLITS", "DataSpec", "Item", "Locator", "PredicateSpec", "SpecError", "load_spec",
           "looks_like_data_file", "read_data_file", "read_runtime_config", "read_structured", "scalar_str"]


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
    if not isinstance(raw, dict):
        spec.error("PSL401", "a runtime config must be a mapping with `predicates` (and `rules`, `options`)",
                   line=1, help='{"rules": "model.psl", "predicates": {"Knows/2": {"observations": [...]}}}')
        raise SpecError(spec.diagnostics)
    _top_level(spec, raw, loc, path.parent)
    preds = raw.get("predicates")
    if preds is None:
        preds = {}
    if not isinstance(preds, dict):
        spec.error("PSL401", "`predicates` must be a mapping of `Name/arity` to predicate settings",
                   line=loc.line_of("predicates"),
                   help='"predicates": {"Knows/2": {"observations": ["knows_obs.tsv"]}}')
        raise SpecError(spec.diagnostics)
    for key, body in preds.items():
        _config_predicate(spec, key, body, loc, path)
    return spec


def _top_level(spec: DataSpec, raw: dict, loc: Locator, base: Path) -> None:
    """The keys beside ``predicates``: ``rules``, ``options`` and the per-split blocks."""
    for k in raw:
        if k not in CONFIG_TOP_KEYS:
            spec.error("PSL402", f"unknown top-level key `{k}` in the runtime config", line=loc.line_of(k),
                       help=did_you_mean(k, CONFIG_TOP_KEYS) + "allowed: " + ", ".join(CONFIG_TOP_KEYS))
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
                           help=did_you_mean(k, CONFIG_SPLIT_KEYS) + "allowed: rules, options")
        r = _rules(spec, block.get("rules"), base, loc.line_of(split, "rules"), f"{split}.rules")
        if r:
            spec.split_rules[split] = r
        spec.split_options[split] = _options(spec, block.get("options"), loc.line_of(split, "options"),
                                             f"{split}.options")


def _config_predicate(spec: DataSpec, key: Any, body: Any, loc: Locator, path: Path) -> None:
    """One entry of ``predicates``: its name and arity, settings and data sections."""
    line = loc.line_of("predicates", key)
    parsed = parse_name_key(spec, key, line)
    if parsed is None:
        return
    name, arity = parsed
    upper = name.upper()
    if upper in spec.predicates:
        spec.error("PSL401", f"predicate {upper} is declared twice (`{spec.predicates[upper].key}` and `{key}`)",
                   line=line, help="PSL names are case-insensitive; merge the two entries")
        return
    ps = PredicateSpec(str(key), upper, arity, line=line)
    spec.predicates[upper] = ps
    if body is None:
        body = {}
    if not isinstance(body, dict):
        spec.error("PSL401", f"predicate `{key}`: its settings must be a mapping", line=line,
                   help='"Knows/2": {"observations": ["knows_obs.tsv"]}')
        return
    _predicate_settings(spec, ps, key, name, body, loc)
    for part in PARTS:
        sec = body.get(part)
        if sec is not None:
            _config_section(spec, ps, key, name, part, sec, loc, path)
    _merge_inline(ps)


def _predicate_settings(spec: DataSpec, ps: PredicateSpec, key: Any, name: str, body: dict, loc: Locator) -> None:
    """The keys of a predicate's settings other than its data: name, arity, types, force-open."""
    line = ps.line
    for k in body:
        if k not in CONFIG_PREDICATE_KEYS:
            spec.error("PSL402", f"predicate `{key}`: unknown key `{k}`", line=loc.line_of("predicates", key, k) or line,
                       help=did_you_mean(k, CONFIG_PREDICATE_KEYS) + "allowed: " + ", ".join(CONFIG_PREDICATE_KEYS))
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


def _config_section(spec: DataSpec, ps: PredicateSpec, key: Any, name: str, part: str, sec: Any,
                    loc: Locator, path: Path) -> None:
    """A predicate's ``observations``/``targets``/``truth``: a list, or lists by split."""
    sline = loc.line_of("predicates", key, part) or ps.line
    if isinstance(sec, list):
        groups = {"all": sec}
    elif isinstance(sec, dict):
        groups = {}
        for s, v in sec.items():
            if s not in SPLITS:
                spec.error("PSL402", f"predicate `{key}`: unknown split `{s}` in `{part}`",
                           line=loc.line_of("predicates", key, part, s) or sline,
                           help=did_you_mean(s, SPLITS) + "splits are all, learn, validation, infer")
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
        return
    base = path.parent
    for split, elems in groups.items():
        for i, el in enumerate(elems):
            if isinstance(el, str):
                p = base / el
                if check_path(spec, p, sline, part, key):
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
