"""Declarations in PSL 2.4 runtime configs (JSON/YAML), for navigation and rename.

A runtime config names its rule file (``rules: ../model.psl``, also inside its
``learn``/``infer``/``validation`` splits) and declares the predicates it loads
(``predicates: {Knows/2: {...}}``). For go to definition, references and rename,
such a key declares the predicate for the rule files the config names: the
``Knows`` of ``Knows/2`` is where it lives and what a rename edits.

The configs looked at are those in the rule file's folder and the folders right
below it (as ``configs/`` in ``tests/fixtures/data/knows``), at most
:data:`MAX_FILES` of them. Diagnostics do not use them (as ``pslc lint``, which
reads only the schema); ``pslc infer`` merges them with the schema's.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass, field
from pathlib import Path

from pslc.source import Span

SUFFIXES = (".json", ".yaml", ".yml")
MAX_FILES = 64
#: a key `Name/2:` (YAML, plain or quoted) or `"Name/2":` (JSON); group 2 is the name
_KEY = re.compile(r"""(?:^[ \t]*|[{,][ \t\n]*)(["']?)([A-Za-z0-9_]+)[ \t]*/[ \t]*[0-9]+\1[ \t]*:""", re.MULTILINE)


@dataclass
class ConfigDecls:
    """One runtime config: the rule files it names and where it declares each predicate."""

    path: str
    rules: set[str] = field(default_factory=set)        # normalised absolute paths
    sites: dict[str, list[Span]] = field(default_factory=dict)  # UPPER name -> name spans


def _load(path: str, text: str):
    import yaml

    from pslc.textio import LenientJSONError, StructuredError, load_yaml, loads_lenient_json

    try:
        if path.lower().endswith(".json"):
            return loads_lenient_json(text)
        return load_yaml(text)
    except (LenientJSONError, StructuredError, yaml.YAMLError, ValueError, RecursionError):
        return None  # a file that does not load declares nothing here (its checks report it)


def read_config(path: str, text: str) -> ConfigDecls | None:
    """The declarations of a runtime config's text, or ``None`` when it is not one."""
    raw = _load(path, text)
    if not isinstance(raw, dict) or not isinstance(raw.get("predicates"), dict):
        return None
    out = ConfigDecls(path)
    base = Path(path).parent
    blocks = [raw] + [raw[k] for k in ("learn", "infer", "validation") if isinstance(raw.get(k), dict)]
    for block in blocks:
        rules = block.get("rules")
        if isinstance(rules, str):
            out.rules.add(os.path.normpath(os.path.abspath(base / rules)))
    declared = set()
    for key in raw["predicates"]:
        m = re.match(r"\s*([A-Za-z0-9_]+)\s*/\s*[0-9]+\s*$", str(key))
        if m:
            declared.add(m.group(1).upper())
    for m in _KEY.finditer(text):
        upper = m.group(2).upper()
        if upper in declared:
            out.sites.setdefault(upper, []).append(Span(m.start(2), m.end(2)))
    return out


def candidates(rules_path: str) -> list[str]:
    """Config files that may name ``rules_path``: its folder's and the folders' below."""
    folder = Path(rules_path).parent
    found: list[str] = []
    try:
        for p in sorted(folder.iterdir()):
            if p.is_file() and p.suffix.lower() in SUFFIXES:
                found.append(str(p))
            elif p.is_dir() and not p.name.startswith("."):
                found += sorted(str(q) for q in p.iterdir() if q.is_file() and q.suffix.lower() in SUFFIXES)
            if len(found) >= MAX_FILES:
                break
    except OSError:
        return found
    return found[:MAX_FILES]
