"""Data sources without a config file: a folder of ``<pred>_obs.tsv`` /
``_targets.tsv`` / ``_truth.tsv`` files (:func:`scan_directory`), and Python objects
(:func:`from_python`), each read into a :class:`~pslc.data.spec.DataSpec`."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from pslc.data.spec import (
    DATA_EXTS,
    DIR_SUFFIXES,
    NAME,
    PARTS,
    PYTHON_PREDICATE_KEYS,
    SPLITS,
    DataSpec,
    Item,
    PredicateSpec,
    SpecError,
    did_you_mean,
    parse_name_key,
)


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
        if part is None or not NAME.match(pred):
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
        parsed = parse_name_key(spec, key, None)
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
                           help=did_you_mean(k, PYTHON_PREDICATE_KEYS) + "allowed: " + ", ".join(PYTHON_PREDICATE_KEYS))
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
