"""Content-addressed cache of the experiment's stages.

Each stage's result is stored under ``CACHE/<stage>-<key>/`` where ``key`` is a
hash of everything the result depends on: the relevant part of the
configuration, the keys of the stages it consumes, and the content of its input
files (rule files, checkpoints, data-set files by size and mtime). A rerun with
the same inputs finds the folder and loads it instead of recomputing; anything
that changes an input changes the key.

Integrity (docs/reliability.md):

* an entry is computed into a temporary folder and renamed into place in one step,
  under an exclusive lock on the key (``.lock-<stage>-<key>``), so two runs sharing a
  cache never interleave their writes; the second waits and then reuses the entry;
* ``done.json`` (written last) records the sha256 of every file of the entry; a read
  verifies them, and an entry whose files were truncated, replaced or edited (a number
  in ``map.json``, a NaN in ``objects.json``), or whose loader fails (a garbage
  ``erfnet.pt``, a wrong-shaped ``weights.json``), is recomputed with a note — never
  trusted, never an internal error.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from pslc.outputs import exclusive_lock, replace_folder, write_atomic

CACHE_VERSION = 4
"""Bumped when a stage's stored format or meaning changes (invalidates every key)."""


def _canonical(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {str(k): _canonical(v) for k, v in sorted(obj.items(), key=lambda kv: str(kv[0]))}
    if isinstance(obj, (list, tuple)):
        return [_canonical(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return {"__array__": hashlib.sha256(np.ascontiguousarray(obj).tobytes()).hexdigest(),
                "dtype": str(obj.dtype), "shape": list(obj.shape)}
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (np.floating,)):
        return float(obj)
    if isinstance(obj, Path):
        return str(obj)
    if hasattr(obj, "model_dump"):
        return _canonical(obj.model_dump(mode="json"))
    return obj


def content_hash(*parts: Any, length: int = 16) -> str:
    """A short hex sha256 of the canonical JSON of ``parts``."""
    text = json.dumps([CACHE_VERSION, *(_canonical(p) for p in parts)], sort_keys=True,
                      separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:length]


def file_hash(path: str | Path) -> str:
    """sha256 of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def tree_signature(root: str | Path, patterns: tuple[str, ...] = ("*",)) -> list:
    """Names, sizes and mtimes of the files under ``root`` (cheap identity of a data set)."""
    r = Path(root)
    out = []
    for pat in patterns:
        for p in sorted(r.rglob(pat)):
            if p.is_file():
                st = p.stat()
                out.append([str(p.relative_to(r)), st.st_size, int(st.st_mtime)])
    return out


_CODE_HASHES: dict[tuple[str, ...], str] = {}


def code_hash(*modules: str) -> str:
    """sha256 of the source files of the given packages or modules (``pslc.scenes``,
    ``pslc.pipeline``): part of a stage's key, so that a changed implementation is not
    mistaken for a cached result."""
    key = tuple(sorted(modules))
    if key in _CODE_HASHES:
        return _CODE_HASHES[key]
    import importlib.util

    h = hashlib.sha256()
    for name in key:
        spec = importlib.util.find_spec(name)
        if spec is None or spec.origin is None:
            h.update(f"missing:{name}".encode())
            continue
        origin = Path(spec.origin)
        if origin.name == "__init__.py":         # a package: its modules and data tables
            files = sorted(p for p in origin.parent.rglob("*")
                           if p.suffix in (".py", ".json") and "__pycache__" not in p.parts)
        else:
            files = [origin]
        for f in files:
            h.update(str(f.relative_to(origin.parent)).encode())
            h.update(f.read_bytes())
    _CODE_HASHES[key] = h.hexdigest()[:16]
    return _CODE_HASHES[key]


@dataclass
class StageRecord:
    """What one stage did in this run."""

    stage: str
    key: str
    cached: bool
    seconds: float
    note: str | None = None  # why a stored entry was not used


def folder_checksums(folder: Path) -> dict[str, str]:
    """sha256 of every file under ``folder`` but ``done.json``, by relative path."""
    return {str(p.relative_to(folder)): file_hash(p) for p in sorted(folder.rglob("*"))
            if p.is_file() and p.name != "done.json"}


@dataclass
class Cache:
    """The stage folders of one cache directory, and a record of hits and misses.

    Args:
        root: The cache directory (created on first write).
        reuse: Load complete stage folders whose key matches (``--resume``); when
            False every stage is recomputed (its old folder is replaced in one step).
        log: Where notes go (an entry that failed its check and is recomputed).
    """

    root: Path
    reuse: bool = True
    records: list[StageRecord] = field(default_factory=list)
    log: Callable[[str], None] | None = None

    def folder(self, stage: str, key: str) -> Path:
        return self.root / f"{stage}-{key}"

    def has(self, stage: str, key: str) -> bool:
        """A complete entry whose files match their checksums."""
        return self.check(stage, key) is None

    def check(self, stage: str, key: str) -> str | None:
        """``None`` for a complete, intact entry; else why it cannot be used."""
        folder = self.folder(stage, key)
        done = folder / "done.json"
        if not done.is_file():
            return "missing"
        try:
            meta = json.loads(done.read_text(encoding="utf-8"))
            stored = meta["files"]
        except (OSError, ValueError, KeyError, TypeError):
            return "its done.json is unreadable"
        if meta.get("key") != key or meta.get("version") != CACHE_VERSION:
            return "its done.json names another key or version"
        try:
            actual = folder_checksums(folder)
        except OSError as e:
            return f"a file cannot be read ({e.strerror or e})"
        if actual != stored:
            bad = sorted(k for k in set(stored) | set(actual) if stored.get(k) != actual.get(k))
            return f"{', '.join(bad[:3])}{' …' if len(bad) > 3 else ''} changed since it was written"
        return None

    def _note(self, text: str) -> None:
        if self.log is not None:
            self.log(text)

    def run(self, stage: str, key: str, compute: Callable[[Path], Any],
            load: Callable[[Path], Any]) -> Any:
        """Load the stage from its folder if complete and intact (and reuse is on), else
        compute it.

        ``compute(folder)`` writes its result into ``folder`` and returns it;
        ``load(folder)`` reads it back. A damaged entry, or one ``load`` fails on, is
        recomputed (the record says why)."""
        t0 = time.perf_counter()
        folder = self.folder(stage, key)
        note = None
        with exclusive_lock(self.root / f".lock-{stage}-{key}"):
            if self.reuse:
                why = self.check(stage, key)
                if why is None:
                    try:
                        result = load(folder)
                    except Exception as e:  # noqa: BLE001 - any failure: recompute
                        why = f"it cannot be loaded ({type(e).__name__}: {str(e)[:160]})"
                    else:
                        self.records.append(StageRecord(stage, key, True, time.perf_counter() - t0))
                        return result
                if why != "missing":
                    note = f"cache entry {folder.name} not used: {why}; recomputing"
                    self._note(note)
            result = self._compute(stage, key, compute, t0)
        self.records.append(StageRecord(stage, key, False, time.perf_counter() - t0, note))
        return result

    def _compute(self, stage: str, key: str, compute: Callable[[Path], Any], t0: float) -> Any:
        folder = self.folder(stage, key)
        tmp = self.root / f".{stage}-{key}.tmp{os.getpid()}"
        if tmp.exists():
            shutil.rmtree(tmp)
        tmp.mkdir(parents=True)
        try:
            result = compute(tmp)
            write_atomic(tmp / "done.json", json.dumps(
                {"stage": stage, "key": key, "version": CACHE_VERSION,
                 "seconds": round(time.perf_counter() - t0, 3), "files": folder_checksums(tmp)}) + "\n",
                what="cache entry")
            replace_folder(tmp, folder)  # in one step: the old entry moved aside, the new one renamed in
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise
        return result

    def hits(self) -> int:
        return sum(r.cached for r in self.records)

    def misses(self) -> int:
        return sum(not r.cached for r in self.records)

    def summary(self) -> list[dict]:
        out = []
        for r in self.records:
            d = {"stage": r.stage, "key": r.key, "cached": r.cached, "seconds": round(r.seconds, 3)}
            if r.note:
                d["note"] = r.note
            out.append(d)
        return out
