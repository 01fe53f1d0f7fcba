"""Streaming inference: ground, solve and write one batch of partitions at a time.

1. **Spill** (:mod:`pslc.stream.spill`): every data file is read once, in chunks,
   checked, and its rows written to buckets by the partition constant (the argument
   :mod:`pslc.stream.partition` found), four buckets per batch. Any error in the files
   stops the run here, before anything is solved, with every error found.
2. **Batches**: consecutive buckets are packed into batches of about the batch size
   (none much above it), each of whole partitions. A batch is loaded through the
   ordinary loader (the same checks, messages with the files' own paths and lines),
   grounded, solved and written to ``OUT/.pslc-stream/batches/`` (each file
   atomically; the batch's summary last, as its completion mark). Batches run in the
   executor's workers (:mod:`pslc.executor`): local forked processes or Ray tasks.
3. **Merge**: the batches' files are concatenated into ``OUT/<PRED>.tsv`` (atomic
   replace), ``OUT/summary.json`` adds the batches up, and the state folder is removed.

Exact: no ground rule crosses partitions, so the program is the disjoint union of the
batches' programs; the objective is their sum. Memory is bounded by one batch per
worker, not by the data set.

Resumable: ``OUT/.pslc-stream/manifest.json`` holds a fingerprint of the rules, the
settings and the data files (path, size, modification time). A run that finds the
same fingerprint keeps the spill and the finished batches and does the rest; any
change starts over.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import shutil
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pslc.backend.solution import prediction_texts
from pslc.data.config import DataSpec, SpecError, load_spec
from pslc.data.tsv import MAX_ERRORS, Table
from pslc.diagnostics import Diagnostic
from pslc.errors import DataError, PslcError, SolverError
from pslc.executor import Executor, run_map
from pslc.stream.partition import Partitioning
from pslc.stream.records import RecordError
from pslc.stream.spill import (
    CHUNK_BYTES,
    SourceRef,
    data_bytes,
    load_buckets,
    pack,
    sources_of,
    spill,
)

STATE = ".pslc-stream"
VERSION = 2  # 2: spill records instead of .npz
BATCH_BYTES = 1 << 20  # input bytes per batch (about); see docs/scale.md
# a batch's independent blocks are merged into solves of about this many variables: fewer,
# larger interior-point solves cost less per ground rule up to here (docs/scale.md)
STREAM_BLOCK_SIZE = 24_000
FINE = 4  # buckets per batch: batches are packed from consecutive buckets, so none is much above the size


@dataclass(frozen=True)
class StreamConfig:
    batch_bytes: int = BATCH_BYTES
    chunk_bytes: int = CHUNK_BYTES
    range_bytes: int | None = None  # bytes of a file per spill task (default: a few tasks per worker); no effect on results
    executor: Executor = field(default_factory=lambda: Executor(workers=min(2, os.cpu_count() or 1),
                                                                tasks_per_worker=4))
    max_errors: int = MAX_ERRORS


@dataclass
class _Job:
    """What every batch needs (inherited by forked workers, or one object in Ray's store)."""

    model: object
    spec: DataSpec
    refs: list[SourceRef]
    arities: dict[str, int]
    positions: dict[str, int]
    store: Path
    batches: Path
    ground_config: object
    solver: object
    max_errors: int


class _BucketReader:
    """Serves the loader the rows of one batch's buckets instead of whole files."""

    def __init__(self, job: _Job, buckets: list[int]):
        self.job, self.buckets = job, buckets
        self.by_item = {id(r.item): r for r in job.refs}

    def table(self, item, arity, part, pred) -> Table:
        ref = self.by_item.get(id(item))
        arity = arity if arity is not None else self.job.arities.get(pred, 0)
        if ref is None or ref.position is None:
            return Table.empty(str(item.label), arity)
        return load_buckets(self.job.store, self.buckets, ref, arity)


class _EmptyReader:
    def __init__(self, arities: dict[str, int]):
        self.arities = arities

    def table(self, item, arity, part, pred) -> Table:
        return Table.empty(str(item.label), arity if arity is not None else self.arities.get(pred, 0))


def _write_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.tmp")
    with open(tmp, "w", encoding="utf-8", newline="\n") as f:
        f.write(text)
    os.replace(tmp, path)


def _partitions(db, positions: dict[str, int]) -> int:
    cols = [getattr(pd, part).args[:, positions[name]] for name, pd in db.predicates.items()
            if name in positions for part in ("observed", "targets")]
    cols = [c for c in cols if len(c)]
    return len(np.unique(np.concatenate(cols))) if cols else 0


def run_batch(job: _Job, batch: tuple[int, list[int]]) -> dict:
    """Load, ground, solve and write one batch (its number and buckets); its summary (or
    its error diagnostics)."""
    from pslc.data.load import load_from_spec
    from pslc.pipeline import compile as compile_program
    from pslc.pipeline import release_memory

    t0, c0 = time.perf_counter(), time.process_time()
    try:
        ds = load_from_spec(job.spec, model=job.model, partition="infer", max_errors=job.max_errors,
                            reader=_BucketReader(job, batch[1]))
        t1 = time.perf_counter()
        compiled = compile_program(job.model, ds.infer, ground_config=job.ground_config, solver=job.solver)
        sol = compiled.solve()
    except PslcError as e:
        return {"batch": batch[0], "error": list(e.diagnostics), "kind": type(e).__name__}
    except RecordError:  # the spill of an interrupted run was damaged after it was written
        return {"batch": batch[0], "damaged": True}
    prog = compiled.program
    number = batch[0]
    out = job.batches / f"b{number:05d}"
    out.mkdir(parents=True, exist_ok=True)
    files = []
    for name, text in prediction_texts(sol).items():
        _write_atomic(out / f"{name}.tsv", text)
        files.append(name)
    doc = {
        "batch": number, "buckets": batch[1], "status": sol.status.value, "raw_status": sol.stats.get("raw_status"),
        "objective": float(sol.objective), "ground_rules_per_rule": prog.ground_counts().tolist(),
        "counts": prog.count_report(),
        "max_constraint_violation": float(sol.max_constraint_violation), "atoms": int(prog.n_atoms),
        "potentials": int(prog.n_potentials), "constraints": int(prog.n_constraints),
        "blocks": int(sol.blocks), "iterations": int(sol.iterations),
        "rounds": int(sol.stats.get("rounds") or 0), "hinges_solved": int(sol.stats.get("hinges_solved") or 0),
        "hinge_candidates": int(sol.stats.get("hinge_candidates") or 0),
        "partitions": _partitions(ds.infer, job.positions), "files": files,
        "timings": {"load_s": t1 - t0, "ground_s": compiled.timings["ground_s"],
                    "compile_s": compiled.timings["compile_s"], "solve_s": compiled.timings["solve_s"],
                    "total_s": time.perf_counter() - t0, "cpu_s": time.process_time() - c0},
    }
    _write_atomic(job.batches / f"b{number:05d}.json", json.dumps(doc))
    del compiled, sol, prog, ds
    release_memory()
    return doc


def fingerprint(model, spec: DataSpec, settings: dict) -> str:
    h = hashlib.sha256()
    h.update(json.dumps({"version": VERSION, "settings": settings}, sort_keys=True, default=str).encode())
    h.update(model.source.text.encode())
    for ref in sources_of(spec, {}):
        it = ref.item
        if it.path is not None:
            try:
                st = os.stat(it.path)
                key = [str(Path(it.path).resolve()), st.st_size, st.st_mtime_ns]
            except OSError:
                key = [str(it.path), None]
        else:
            key = [it.origin, json.dumps(it.rows, default=str)]
        h.update(json.dumps([ref.predicate, ref.part, key]).encode())
    return h.hexdigest()


def _fail(errors: list[Diagnostic], kinds: set[str]):
    seen, out = set(), []
    for d in errors:
        k = (d.code, d.message, d.path, d.line)
        if k not in seen:
            seen.add(k)
            out.append(d)
    return (SolverError if kinds == {"SolverError"} else DataError)(out)


_SPILLED_KEYS = ("rows", "bytes", "arities", "batches")
_BATCH_KEYS = ("batch", "buckets", "status", "objective", "ground_rules_per_rule", "counts",
               "max_constraint_violation", "atoms", "potentials", "constraints", "blocks", "iterations",
               "rounds", "hinges_solved", "hinge_candidates", "partitions", "files", "timings")


def _state_doc(path: Path, keys: tuple[str, ...]) -> dict | None:
    """A JSON document of the resume state with these keys, or ``None`` when it is
    damaged: cut, edited, not an object, not a file (the part it records is done again)."""
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return doc if isinstance(doc, dict) and all(k in doc for k in keys) else None


def stream_infer(model, data, out: Path, partitioning: Partitioning, *, ground_config=None, solver=None,
                 config: StreamConfig | None = None, progress: Callable[[str], None] | None = None,
                 _again: bool = False) -> dict:
    """Streaming MAP inference of ``model`` over ``data`` (a config, ``.data`` file or folder)
    into ``out``; returns the summary (also written to ``out/summary.json``)."""
    from pslc.backend.clarabel_backend import SolverConfig
    from pslc.data.load import load_from_spec
    from pslc.ground.grounder import GroundConfig
    from pslc.pipeline import release_memory

    cfg = config or StreamConfig()
    say = progress or (lambda s: None)
    t_start = time.perf_counter()
    ground_config = ground_config or GroundConfig()
    solver = solver or SolverConfig()
    solver = solver.model_copy(update={"threads": 1, "block_size": max(solver.block_size, STREAM_BLOCK_SIZE)})
    try:
        spec = load_spec(str(data))
    except SpecError as e:
        raise DataError(e.diagnostics) from None
    if spec.has_errors:
        raise DataError([d for d in spec.diagnostics])
    total = data_bytes(spec)
    n_batches = max(1, math.ceil(total / cfg.batch_bytes))
    n_buckets = FINE * n_batches
    settings = {"positions": partitioning.positions, "buckets": n_buckets, "ground": repr(ground_config),
                "solver": solver.model_dump(), "chunk": cfg.chunk_bytes}
    fp = fingerprint(model, spec, settings)
    state = Path(out) / STATE
    manifest = state / "manifest.json"
    resumed = False
    if manifest.exists() or manifest.is_dir():
        doc = _state_doc(manifest, ("fingerprint",))
        resumed = doc is not None and doc["fingerprint"] == fp
        if not resumed:
            say("the rules, settings or data changed since the interrupted run (or its state is damaged): "
                "starting over")
            shutil.rmtree(state)
    store, batches = state / "spill", state / "batches"
    batches.mkdir(parents=True, exist_ok=True)
    if not resumed:
        _write_atomic(manifest, json.dumps({"fingerprint": fp, "buckets": n_buckets, "version": VERSION}))
    spilled = state / "spilled.json"
    t0 = time.perf_counter()
    info = _state_doc(spilled, _SPILLED_KEYS) if spilled.exists() else None
    if info is not None and not (isinstance(info["batches"], list) and isinstance(info["arities"], dict)):
        info = None
    if info is not None:
        say(f"resuming: {info['rows']:,} rows already spilled into {len(info['batches'])} batches")
    else:
        if spilled.exists():  # damaged (cut, edited, not a file): the spill and its batches again
            say("the interrupted run's spill record is damaged: reading the data again")
            shutil.rmtree(spilled) if spilled.is_dir() else spilled.unlink()
            shutil.rmtree(batches)
            batches.mkdir()
        shutil.rmtree(store, ignore_errors=True)
        arities = {p.name: p.arity for p in model.predicates}
        say(f"reading {total / 2**20:.1f} MiB of data into about {n_batches} batches "
            f"(partitioned by {partitioning.variable})")
        res = spill(spec, arities, partitioning.positions, store, n_buckets, max_errors=cfg.max_errors,
                    chunk_bytes=cfg.chunk_bytes, range_bytes=cfg.range_bytes, executor=cfg.executor)
        if res.errors:
            shutil.rmtree(state, ignore_errors=True)
            raise DataError(res.diagnostics)
        info = {"rows": res.rows, "bytes": res.bytes_read, "arities": res.arities,
                "batches": pack(res.sizes, n_batches)}
        _write_atomic(spilled, json.dumps(info))
        release_memory()
    spill_s = time.perf_counter() - t0
    arities = {k: int(v) for k, v in info["arities"].items()}
    for ps in spec.predicates.values():
        if ps.arity is None and ps.name in arities:
            ps.arity = arities[ps.name]
    # the checks that need no rows (undeclared predicates, arities, closed targets), once
    load_from_spec(spec, model=model, partition="infer", max_errors=cfg.max_errors, reader=_EmptyReader(arities))
    job = _Job(model, spec, sources_of(spec, partitioning.positions), arities, partitioning.positions,
               store, batches, ground_config, solver, cfg.max_errors)
    groups = info["batches"]
    n_batches = len(groups)
    docs: dict[int, dict] = {}
    for b in range(n_batches):
        p = batches / f"b{b:05d}.json"
        doc = _state_doc(p, _BATCH_KEYS) if p.exists() else None  # a damaged one is solved again
        if doc is not None and doc["batch"] == b and isinstance(doc["files"], list) and all(
                (batches / f"b{b:05d}" / f"{name}.tsv").is_file() for name in doc["files"]):
            docs[b] = doc
    todo = [(b, groups[b]) for b in range(n_batches) if b not in docs]
    done_before = len(docs)
    errors, kinds, damaged = [], set(), False
    for doc in run_map(run_batch, todo, job, cfg.executor):
        if doc.get("damaged"):
            damaged = True
            continue
        if "error" in doc:
            errors.extend(doc["error"])
            kinds.add(doc["kind"])
            continue
        docs[doc["batch"]] = doc
        say(f"batch {len(docs)}/{n_batches}: {sum(doc['ground_rules_per_rule']):,} ground rules, "
            f"{doc['partitions']:,} partitions, {doc['status']}")
    if damaged and not _again:
        say("the interrupted run's spill is damaged: starting over")
        shutil.rmtree(state)
        return stream_infer(model, data, out, partitioning, ground_config=ground_config, solver=solver,
                            config=config, progress=progress, _again=True)
    if damaged:
        errors.append(Diagnostic("PSL463", f"the spill under `{state}` was changed while this run read it",
                                 path=str(state), help="run the command again, alone"))
    if errors:
        raise _fail(errors, kinds)
    summary = _merge(model, out, docs, n_batches, batches)
    summary.update(_stream_info(partitioning, n_batches, done_before, cfg, info, docs))
    summary["timings"] = {"spill_s": spill_s, **_sum_timings(docs), "total_s": time.perf_counter() - t_start}
    shutil.rmtree(state, ignore_errors=True)
    return summary


def _merge(model, out: Path, docs: dict[int, dict], n_batches: int, batches: Path) -> dict:
    names = [p.name for p in model.predicates if any(p.name in d["files"] for d in docs.values())]
    for name in names:
        tmp = out / f".{name}.tsv.tmp"
        with open(tmp, "wb") as f:
            for b in range(n_batches):
                if name in docs[b]["files"]:
                    with open(batches / f"b{b:05d}" / f"{name}.tsv", "rb") as src:
                        shutil.copyfileobj(src, f, 1 << 20)
        os.replace(tmp, out / f"{name}.tsv")
    counts = np.sum([d["ground_rules_per_rule"] for d in docs.values()], axis=0) if docs else \
        np.zeros(len(model.rules), dtype=np.int64)
    statuses = {d["status"] for d in docs.values()}  # failures raised in the batch
    status = next((s for s in ("optimal_inaccurate", "optimal") if s in statuses), "empty")

    def total(k):
        return int(sum(d[k] for d in docs.values()))

    per_rule = [{"ground_rules": int(counts[i])} for i in range(len(model.rules))]
    pslc_counts: dict = {}
    for d in docs.values():  # pslc's own figures (summary.json of the in-memory path), added up
        for i, row in enumerate(d["counts"]["per_rule"]):
            for k, v in row.items():
                if k != "ground_rules":
                    per_rule[i][k] = per_rule[i].get(k, 0) + v
        for k, v in d["counts"]["pslc"].items():
            pslc_counts[k] = pslc_counts.get(k, 0) + v
    pslc_counts["hinges_screened_out"] = total("hinge_candidates") - total("hinges_solved")
    return {
        "status": status,
        "objective": math.fsum(d["objective"] for d in docs.values()),
        "ground_rules": int(counts.sum()),
        "ground_rules_per_rule": [
            {"rule": i, "line": model.rule_line(r), "kind": r.kind, "weight": r.weight, "squared": r.squared,
             **per_rule[i]} for i, r in enumerate(model.rules)],
        "pslc_counts": pslc_counts,
        "max_constraint_violation": max((d["max_constraint_violation"] for d in docs.values()), default=0.0),
        "atoms": total("atoms"), "potentials": total("potentials"), "constraints": total("constraints"),
        "blocks": total("blocks"), "iterations": max((d["iterations"] for d in docs.values()), default=0),
        "screening": {"rounds": max((d["rounds"] for d in docs.values()), default=0),
                      "hinges_solved": total("hinges_solved"), "hinge_candidates": total("hinge_candidates")},
    }


def _stream_info(partitioning: Partitioning, n_batches: int, done_before: int, cfg: StreamConfig, info: dict,
                 docs: dict) -> dict:
    return {"stream": {
        "partitioned_by": partitioning.variable, "positions": partitioning.positions, "batches": n_batches,
        "partitions": int(sum(d["partitions"] for d in docs.values())), "resumed_batches": done_before,
        "rows": info["rows"], "executor": cfg.executor.kind, "workers": cfg.executor.workers}}


def _sum_timings(docs: dict) -> dict:
    keys = ("load_s", "ground_s", "compile_s", "solve_s", "cpu_s")  # cpu_s: the workers' CPU time in batches
    return {f"batches_{k}": float(sum(d["timings"].get(k, 0.0) for d in docs.values())) for k in keys}


__all__ = ("StreamConfig", "fingerprint", "run_batch", "stream_infer")
