"""PSL 2.3 ``.data`` files (YAML: ``predicates`` declared open or closed, then the files
of their ``observations``/``targets``/``truth``), read into a
:class:`~pslc.data.spec.DataSpec` (``psl-reference.md`` §5.1)."""

from __future__ import annotations

import difflib
from pathlib import Path
from typing import Any

from pslc.data.spec import (
    DATA_PREDICATE_PROPERTIES,
    DATA_TOP_KEYS,
    PARTS,
    DataSpec,
    Item,
    Locator,
    PredicateSpec,
    SpecError,
    check_path,
    did_you_mean,
    parse_name_key,
    read_structured,
    scalar_str,
)


def read_data_file(path: Path, raw: Any = None, loc: Locator | None = None) -> DataSpec:
    """A PSL 2.3 ``.data`` file (``psl-reference.md`` §5.1)."""
    if raw is None:
        raw, _, loc = read_structured(path)
    spec = DataSpec("data", path)
    if not isinstance(raw, dict):
        spec.error("PSL401", "a .data file must be a mapping with `predicates`, `observations`, "
                   "`targets`, `truth`", line=1, help="predicates:\n  Knows/2: open")
        raise SpecError(spec.diagnostics)
    for k in raw:
        if k not in DATA_TOP_KEYS:
            spec.error("PSL402", f"unknown top-level key `{k}` in the .data file", line=loc.line_of(k),
                       help=did_you_mean(k, DATA_TOP_KEYS) + "allowed: " + ", ".join(DATA_TOP_KEYS))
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
        _declaration(spec, key, body, loc.line_of("predicates", key))
    if not spec.has_errors:
        _schema_declarations(spec, raw, path)
    for part in PARTS:
        sec = raw.get(part)
        if sec is not None:
            _data_section(spec, part, sec, loc, path)
    return spec


def _declaration(spec: DataSpec, key: Any, body: Any, line: int | None) -> None:
    """One entry of ``predicates``: ``Name/2: open``, or a list of properties."""
    parsed = parse_name_key(spec, key, line)
    if parsed is None:
        return
    name, arity = parsed
    props = body if isinstance(body, list) else [body]
    flags, types, ok = _properties(spec, key, props, line)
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
    elif ok and not flags & {"open", "closed"}:
        spec.error("PSL401", f"predicate `{key}` must be declared `open` or `closed`", line=line,
                   help=f"`{key}: open` for a predicate with targets, `closed` for observed data")
    upper = name.upper()
    if upper in spec.predicates:
        spec.error("PSL401", f"predicate {upper} is declared twice", line=line,
                   help="PSL names are case-insensitive; keep one declaration")
        return
    spec.predicates[upper] = PredicateSpec(str(key), upper, arity, declared_open="open" in flags,
                                           line=line, types=types)


def _properties(spec: DataSpec, key: Any, props: list, line: int | None) -> tuple[set[str], list | None, bool]:
    """The flags (open, closed, block) and types of a declaration, and whether all were valid."""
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
                           line=line, help=did_you_mean(word, ("open", "closed", "block"))
                           + "declare each predicate `open` or `closed`")
                ok = False
    return flags, types, ok


def _schema_declarations(spec: DataSpec, raw: dict, path: Path) -> None:
    """The declarations, as the schema loader reads them (one reader for both)."""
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


def _data_section(spec: DataSpec, part: str, sec: Any, loc: Locator, path: Path) -> None:
    """``observations``/``targets``/``truth``: predicate names to a file or a list of files."""
    base = path.parent
    pline = loc.line_of(part)
    if not isinstance(sec, dict):
        spec.error("PSL401", f"`{part}` must map predicate names to files", line=pline,
                   help=f"{part}:\n  Knows: knows_{part}.txt")
        return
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
            if check_path(spec, fp, line, part, ps.key):
                ps.add(part, "all", Item(path=fp, origin=str(path), line=line))
