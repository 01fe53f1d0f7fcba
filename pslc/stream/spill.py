"""Pass 1 of streaming inference: read every data source once, in chunks, check it,
and spill its rows into buckets by the partition constant.

A file is read ``chunk_bytes`` at a time (cut after a newline) and each chunk is
parsed and checked by the same reader as a whole file (:func:`pslc.data.tsv.parse_table`)
with the file's first row put in front of it, so that the column count the first row
decides applies to every chunk; line numbers are those of the file. A row goes to
bucket ``hash(constant) mod n_buckets`` (a hash of its bytes, the same for every
file and run), stored as raw numpy arrays (:mod:`pslc.stream.records`: a JSON header
naming each array's dtype and length, then the bytes; no pickle). Memory is one chunk,
whatever the file's size.

Large files are cut into ranges of about ``range_bytes``, where a chunk of the whole
file ends (:func:`plan_ranges`, which counts the line each starts on), and the ranges
are spilled in the executor's workers, each to its own files; a bucket reads a source's ranges in order, so its rows are in
file order and the spill is the same whatever the number of workers. Errors are
gathered per file in range order and capped as one reader would cap them.

Inline rows of a runtime config are read with the config (they are part of it).
"""

from __future__ import annotations

import dataclasses
import os
import re
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pslc.data.config import PARTS, DataSpec, Item
from pslc.data.rows import table_from_rows
from pslc.data.tsv import MAX_ERRORS, Table, parse_table, read_text_bytes
from pslc.diagnostics import Diagnostic, Severity
from pslc.stream.records import append_record, read_records

CHUNK_BYTES = 2 << 20
RANGE_BYTES = 4 << 20  # a file's bytes per spill task, at least
SUFFIX = ".rec"
_HIDDEN = re.compile(r"and (\d+) more error")
# odd multipliers, one per 8-byte word of a constant: trailing zero words add nothing,
# so a constant hashes the same in a column of any width
_K = np.array([0x9E3779B97F4A7C15, 0xC2B2AE3D27D4EB4F, 0x165667B19E3779F9, 0xD6E8FEB86659FD93,
               0xFF51AFD7ED558CCD, 0xC4CEB9FE1A85EC53, 0x27D4EB2F165667C5, 0x94D049BB133111EB],
              dtype=np.uint64)


def bucket_of(col: np.ndarray, n_buckets: int) -> np.ndarray:
    """Bucket of each constant of a fixed-width bytes column (or any string column)."""
    col = _as_bytes(col)
    n, w = len(col), col.dtype.itemsize
    k = max(1, (w + 7) // 8)
    raw = np.zeros((n, 8 * k), dtype=np.uint8)
    raw[:, :w] = np.ascontiguousarray(col).view(np.uint8).reshape(n, w)
    words = raw.view("<u8").reshape(n, k)
    h = np.zeros(n, dtype=np.uint64)
    with np.errstate(over="ignore"):
        for j in range(k):
            h += words[:, j] * (_K[j % 8] + np.uint64(2 * (j // 8)))
        h ^= h >> np.uint64(29)
        h *= np.uint64(0xBF58476D1CE4E5B9)
        h ^= h >> np.uint64(32)
    return (h % np.uint64(n_buckets)).astype(np.int64)


@dataclass
class SourceRef:
    """One data source of the spec, in the order the spill visits them."""

    index: int
    predicate: str
    part: str
    item: Item
    position: int | None  # the partition argument; None: the rules do not use the predicate


@dataclass
class SpillResult:
    n_buckets: int
    sources: list[SourceRef]
    arities: dict[str, int]
    rows: int = 0
    bytes_read: int = 0
    sizes: list[int] = field(default_factory=list)  # bytes spilled per bucket
    diagnostics: list[Diagnostic] = field(default_factory=list)

    @property
    def errors(self) -> list[Diagnostic]:
        return [d for d in self.diagnostics if d.severity is Severity.ERROR]


def sources_of(spec: DataSpec, positions: dict[str, int], split: str = "infer") -> list[SourceRef]:
    out = []
    for ps in spec.predicates.values():
        for part in PARTS:
            for it in ps.items(part, ("all", split)):
                out.append(SourceRef(len(out), ps.name, part, it, positions.get(ps.name)))
    return out


def _size(ref: SourceRef) -> int:
    """The bytes of a source's file (0 for inline rows, or a file the system refuses)."""
    if ref.item.path is None:
        return 0
    try:
        return os.stat(ref.item.path).st_size
    except OSError:
        return 0


def data_bytes(spec: DataSpec, split: str = "infer") -> int:
    return sum(_size(ref) for ref in sources_of(spec, {}, split))


# -- chunked reading ------------------------------------------------------------------------
def _check_chunk(data: bytes, path: str, line0: int) -> Diagnostic | None:
    """The checks :func:`read_text_bytes` makes on a whole file, on one chunk (lines offset)."""
    nul = data.find(b"\x00")
    if nul != -1:
        return Diagnostic("PSL404", f"data file `{path}` is binary (it holds NUL bytes), not text", path=path,
                          line=line0 + data.count(b"\n", 0, nul),
                          help="data files are UTF-8 text, tab-separated; export the data as TSV")
    if not data.isascii():
        try:
            data.decode("utf-8")
        except UnicodeDecodeError as e:
            line = line0 + data.count(b"\n", 0, e.start)
            col = e.start - (data.rfind(b"\n", 0, e.start) + 1) + 1
            return Diagnostic("PSL404", f"data file `{path}` is not valid UTF-8 (byte 0x{data[e.start]:02x})",
                              path=path, line=line, column=col,
                              help="re-save the file as UTF-8, e.g. `iconv -f latin1 -t utf-8 in.tsv > out.tsv`")
    return None


def _n_lines(data: bytes) -> int:
    if b"\r" in data:
        data = data.replace(b"\r\n", b"\n").replace(b"\r", b"\n")
    return data.count(b"\n")


def read_chunks(path: str, chunk_bytes: int = CHUNK_BYTES, start: int = 0, end: int | None = None,
                line: int = 1) -> Iterator[tuple[bytes, int]]:
    """(bytes, line number of its first line) of ``path`` (of its bytes ``start:end``, the
    first of them on line ``line``), each cut after a newline.

    Blocks are read at the file's multiples of ``chunk_bytes`` whatever ``start`` is, so a
    range that starts where a chunk of the whole file ends is read as the same chunks as the
    whole file (:func:`plan_ranges` cuts only there): every chunk parses alike, and the spill
    is the same bytes however the file is cut."""
    with open(path, "rb") as f:
        first = start == 0
        f.seek(start)
        pos = -(-start // chunk_bytes) * chunk_bytes  # where the next block of the whole file starts
        rest = f.read((pos if end is None else min(pos, end)) - start)
        pos = start + len(rest)
        while True:
            block = f.read(chunk_bytes if end is None else min(chunk_bytes, end - pos))
            if not block:
                break
            pos += len(block)
            data = rest + block
            cut = data.rfind(b"\n") + 1
            if cut == 0:  # no newline yet: keep reading
                rest = data
                continue
            chunk, rest = data[:cut], data[cut:]
            if first and chunk.startswith(b"\xef\xbb\xbf"):
                chunk = chunk[3:]
            first = False
            yield chunk, line
            line += _n_lines(chunk)
    if rest:
        if first and rest.startswith(b"\xef\xbb\xbf"):
            rest = rest[3:]
        yield rest, line


def _first_row(chunk: bytes) -> bytes | None:
    for raw in chunk.replace(b"\r\n", b"\n").replace(b"\r", b"\n").split(b"\n"):
        s = raw.strip(bytes(range(33)))
        if s:
            return s
    return None


def _shift(d: Diagnostic, offset: int) -> Diagnostic:
    return dataclasses.replace(d, line=d.line + offset) if d.line is not None else d


def iter_tables(path: str, arity: int | None, part: str, predicate: str, max_errors: int = MAX_ERRORS,
                chunk_bytes: int = CHUNK_BYTES, span: tuple[int, int, int, bytes] | None = None) -> Iterator[Table]:
    """The tables of ``path``'s chunks, with the file's line numbers and at most ``max_errors``
    errors in all (then one PSL422 with the count). With ``span`` (start byte, end byte, its
    line, the file's first row), only those bytes, read as the rest of the file after its
    first row."""
    start, end, line, head = span if span is not None else (0, None, 1, None)
    try:
        chunks = read_chunks(path, chunk_bytes, start, end, line)
        first = next(chunks, None)
    except OSError:
        _, err = read_text_bytes(path)
        yield Table.empty(path, arity or 0, [err] if err else [])
        return
    if first is None:  # an empty file: the whole-file reader's message
        if start == 0:
            yield parse_table(b"", path, arity, part, predicate=predicate, max_errors=max_errors)
        return

    def chunk_tables():
        yield first
        yield from chunks

    def tables():
        nonlocal head, arity
        for data, line0 in chunk_tables():
            bad = _check_chunk(data, path, line0)
            if bad is not None:
                yield Table.empty(path, arity or 0, [bad])
                return
            if head is None:
                t = parse_table(data, path, arity, part, predicate=predicate, max_errors=max_errors)
                head = _first_row(data)
                arity = t.arity
                offset = line0 - 1
                t.diagnostics = [_shift(d, offset) for d in t.diagnostics]
            else:
                t = parse_table(head + b"\n" + data, path, arity, part, predicate=predicate, max_errors=max_errors)
                keep = t.lines != 1
                offset = line0 - 2
                t = Table(path, t.arity, [c[keep] for c in t.columns], None if t.values is None else t.values[keep],
                          t.lines[keep], [_shift(d, offset) for d in t.diagnostics if d.line != 1], t.row_word)
            t.lines = (t.lines + offset).astype(np.int32)
            yield t

    yield from capped(tables(), path, max_errors)


def capped(tables: Iterator[Table], path: str, max_errors: int) -> Iterator[Table]:
    """``tables`` of one file with at most ``max_errors`` errors in all: the rest (and the
    counts of earlier PSL422s) counted in one PSL422 after the last table."""
    shown = hidden = 0
    arity = 0
    for t in tables:
        out = []
        for d in t.diagnostics:
            m = _HIDDEN.search(d.message) if d.code == "PSL422" else None
            if m:
                hidden += int(m.group(1))
            elif d.severity is Severity.ERROR:
                if shown < max_errors:
                    out.append(d)
                    shown += 1
                else:
                    hidden += 1
            else:
                out.append(d)
        t.diagnostics = out
        arity = t.arity
        yield t
    if hidden:
        yield Table.empty(path, arity, [Diagnostic(
            "PSL422", f"and {hidden} more error{'s' if hidden > 1 else ''} in this file "
            f"(the first {max_errors} are shown)", path=path,
            help="fix the errors above; they often share one cause")])


# -- the spill ------------------------------------------------------------------------------
def _tables(ref: SourceRef, arity: int | None, max_errors: int, chunk_bytes: int) -> Iterator[Table]:
    it = ref.item
    if it.path is not None:
        yield from iter_tables(str(it.path), arity, ref.part, ref.predicate, max_errors, chunk_bytes)
    elif it.rows is not None:
        yield table_from_rows(it.rows, arity, ref.part, label=it.origin or "<config>", line=it.line,
                              predicate=ref.predicate, inline=True, max_errors=max_errors)
    else:
        yield table_from_rows(it.obj, arity, ref.part, label=it.origin or "<python>", predicate=ref.predicate,
                              max_errors=max_errors)


def _as_bytes(col: np.ndarray) -> np.ndarray:
    """A column as fixed-width UTF-8 bytes (what the file reader makes; saved without pickle)."""
    if col.dtype.kind == "S":
        return col
    return np.char.encode(np.asarray(col, dtype=str), "utf-8")


class _Buffers:
    """Rows waiting to be written, per bucket; each flush appends one record to the
    bucket's file of this source (and range), so that a bucket gets a few records per
    source rather than one per chunk."""

    def __init__(self, store: Path, n_buckets: int, flush_bytes: int, budget: int, name: str):
        self.store, self.flush_bytes, self.budget, self.name = store, flush_bytes, budget, name
        self.parts: dict[int, list[Table]] = {}
        self.held: dict[int, int] = {}
        self.total = 0
        self.sizes = np.zeros(n_buckets, dtype=np.int64)

    def add(self, b: int, t: Table) -> None:
        self.parts.setdefault(b, []).append(t)
        n = sum(c.nbytes for c in t.columns) + t.lines.nbytes + (t.values.nbytes if t.values is not None else 0)
        self.held[b] = self.held.get(b, 0) + n
        self.sizes[b] += n
        self.total += n
        if self.held[b] >= self.flush_bytes:
            self.flush(b)
        elif self.total > self.budget:  # all buffers together stay below the budget, whatever the buckets
            self.flush_all()

    def flush(self, b: int) -> None:
        parts = self.parts.pop(b, [])
        self.total -= self.held.pop(b, 0)
        if not parts:
            return
        arrays = {f"c{j}": np.concatenate([_as_bytes(t.columns[j]) for t in parts]) for j in range(parts[0].arity)}
        arrays["lines"] = np.concatenate([t.lines for t in parts])
        if parts[0].values is not None:
            arrays["values"] = np.concatenate([t.values for t in parts])
        append_record(self.store / f"b{b:05d}" / self.name, arrays)

    def flush_all(self) -> None:
        for b in list(self.parts):
            self.flush(b)

    def spill(self, t: Table, position: int, n_buckets: int) -> None:
        """The rows of ``t`` into their buckets (by the constant at ``position``)."""
        bucket = bucket_of(t.columns[position], n_buckets)
        order = np.argsort(bucket, kind="stable")
        bounds = np.searchsorted(bucket[order], np.arange(n_buckets + 1))
        for b in np.flatnonzero(np.diff(bounds)).tolist():
            rows = order[bounds[b]:bounds[b + 1]]
            self.add(b, Table(t.path, t.arity, [c[rows] for c in t.columns],
                              None if t.values is None else t.values[rows], t.lines[rows], [], t.row_word))


def _file_name(src: int, number: int) -> str:
    return f"s{src:05d}-{number:05d}{SUFFIX}"


@dataclass(frozen=True)
class _Range:
    """Bytes ``start:end`` of a source's file (on line ``line``); ``head``: the file's first
    row when the range is not the file's start."""

    src: int
    number: int
    start: int
    end: int
    line: int
    head: bytes | None


@dataclass
class _SpillJob:
    """What every range task needs (inherited by forked workers, or one object in Ray's store)."""

    refs: list[SourceRef]
    arities: dict[str, int]
    store: Path
    n_buckets: int
    max_errors: int
    chunk_bytes: int
    flush_bytes: int
    budget: int


def plan_ranges(path: str, src: int, range_bytes: int, chunk_bytes: int) -> list[_Range]:
    """``path`` cut into ranges of about ``range_bytes``, each where a chunk of the whole file
    ends (:func:`read_chunks`), with the line it starts on (one range when the file is small
    or unreadable)."""
    try:
        size = os.stat(path).st_size
        if size <= range_bytes:
            return [_Range(src, 0, 0, size, 1, None)]
        with open(path, "rb") as f:
            bom = 3 if f.read(3) == b"\xef\xbb\xbf" else 0
        out, start, start_line, head, offset = [], 0, 1, None, 0
        for chunk, line in read_chunks(path, chunk_bytes):  # the whole file's chunks, one in memory
            offset += len(chunk) + (bom if offset == 0 else 0)
            head = head if head is not None else _first_row(chunk)  # the row iter_tables puts in front
            if head is not None and offset - start >= range_bytes and offset < size:
                out.append(_Range(src, len(out), start, offset, start_line, head if out else None))
                start, start_line = offset, line + _n_lines(chunk)
        out.append(_Range(src, len(out), start, size, start_line, head if out else None))
        return out
    except OSError:  # the reader reports it
        return [_Range(src, 0, 0, 0, 1, None)]


def spill_range(job: _SpillJob, r: _Range) -> dict:
    """Spill one range of a file; its rows, bytes per bucket and (capped) diagnostics."""
    ref = job.refs[r.src]
    buf = _Buffers(job.store, job.n_buckets, job.flush_bytes, job.budget, _file_name(r.src, r.number))
    span = (r.start, r.end, r.line, r.head)
    diags, rows, arity = [], 0, None
    for t in iter_tables(str(ref.item.path), job.arities.get(ref.predicate), ref.part, ref.predicate,
                         job.max_errors, job.chunk_bytes, span):
        diags.extend(t.diagnostics)
        arity = arity or t.arity or None
        if not len(t) or t.arity <= ref.position:
            continue
        rows += len(t)
        buf.spill(t, ref.position, job.n_buckets)
    buf.flush_all()
    fatal = any(d.code == "PSL404" for d in diags)
    return {"src": r.src, "number": r.number, "rows": rows, "sizes": buf.sizes, "diagnostics": diags,
            "arity": arity, "fatal": fatal}


def spill(spec: DataSpec, arities: dict[str, int], positions: dict[str, int], store: Path, n_buckets: int,
          split: str = "infer", max_errors: int = MAX_ERRORS, chunk_bytes: int = CHUNK_BYTES,
          flush_bytes: int = 1 << 18, budget: int = 16 << 20, range_bytes: int | None = None,
          executor=None) -> SpillResult:
    """Read every source of ``spec`` once and write its rows to ``store/b<bucket>/``.

    Files the rules use are spilled by ranges (of ``range_bytes``; default: a few per
    worker) in ``executor``'s workers (in this process without one); the spill is the same
    whatever the ranges. Sources of predicates the rules do not use are read only for their
    first chunk (their arity, when nothing else gives it); the loader reports them.
    """
    from pslc.executor import Executor, capacity, run_map

    executor = executor or Executor()
    if range_bytes is None:  # a few ranges per worker: fewer ranges make fewer spill files
        range_bytes = max(RANGE_BYTES, data_bytes(spec, split) // (3 * capacity(executor)) + 1)
    store = Path(store)
    for b in range(n_buckets):
        (store / f"b{b:05d}").mkdir(parents=True, exist_ok=True)
    refs = sources_of(spec, positions, split)
    res = SpillResult(n_buckets, refs, dict(arities))
    job = _SpillJob(refs, dict(arities), store, n_buckets, max_errors, chunk_bytes, flush_bytes, budget)
    ranges = [r for ref in refs if ref.item.path is not None and ref.position is not None
              for r in plan_ranges(str(ref.item.path), ref.index, range_bytes, chunk_bytes)]
    done: dict[int, list[dict]] = {}
    for out in run_map(spill_range, ranges, job, executor):
        done.setdefault(out["src"], []).append(out)
    sizes = np.zeros(n_buckets, dtype=np.int64)
    for ref in refs:
        if ref.item.path is not None and ref.position is not None:
            parts = sorted(done.get(ref.index, []), key=lambda o: o["number"])
            tables = []
            for o in parts:
                res.rows += o["rows"]
                sizes += o["sizes"]
                tables.append(Table.empty(str(ref.item.path), o["arity"] or 0, o["diagnostics"]))
                if o["fatal"]:  # one reader stops at a binary / non-UTF-8 chunk
                    break
            for t in capped(iter(tables), str(ref.item.path), max_errors):
                res.diagnostics.extend(t.diagnostics)
            arity = next((o["arity"] for o in parts if o["arity"]), None)
            if arity and ref.predicate not in res.arities:
                res.arities[ref.predicate] = arity
        else:
            sizes += _spill_here(ref, res, job)
        res.bytes_read += _size(ref)
    res.sizes = sizes.tolist()
    return res


def _spill_here(ref: SourceRef, res: SpillResult, job: _SpillJob) -> np.ndarray:
    """A source spilled in this process: inline rows, a Python object, or the first chunk of
    a file the rules do not use."""
    buf = _Buffers(job.store, job.n_buckets, job.flush_bytes, job.budget, _file_name(ref.index, 0))
    for t in _tables(ref, res.arities.get(ref.predicate), job.max_errors, job.chunk_bytes):
        res.diagnostics.extend(t.diagnostics)
        if t.arity and ref.predicate not in res.arities:
            res.arities[ref.predicate] = t.arity
        if ref.position is None:
            break  # an unused predicate: its first rows only
        if not len(t) or t.arity <= ref.position:
            continue
        res.rows += len(t)
        buf.spill(t, ref.position, job.n_buckets)
    buf.flush_all()
    return buf.sizes


def pack(sizes: list[int], n_batches: int) -> list[list[int]]:
    """Consecutive buckets grouped into batches of at most about ``sum / n_batches`` each
    (a new batch starts when the next bucket would pass it)."""
    target = max(sum(sizes) / max(n_batches, 1), 1)
    groups: list[list[int]] = [[]]
    acc = 0
    for b, s in enumerate(sizes):
        if groups[-1] and acc + s > target:
            groups.append([])
            acc = 0
        groups[-1].append(b)
        acc += s
    return groups


def load_buckets(store: Path, buckets: list[int], ref: SourceRef, arity: int) -> Table:
    """:func:`load_bucket` over several buckets, concatenated."""
    tables = [load_bucket(store, b, ref, arity) for b in buckets]
    tables = [t for t in tables if len(t)] or tables[:1]
    if len(tables) == 1:
        return tables[0]
    t0 = tables[0]
    values = None if t0.values is None else np.concatenate([t.values for t in tables])
    return Table(t0.path, arity, [np.concatenate([t.columns[j] for t in tables]) for j in range(arity)], values,
                 np.concatenate([t.lines for t in tables]), [], t0.row_word)


def load_bucket(store: Path, bucket: int, ref: SourceRef, arity: int) -> Table:
    """The rows of one source that fell in ``bucket``, in file order (an empty table if none)."""
    files = sorted((Path(store) / f"b{bucket:05d}").glob(f"s{ref.index:05d}-*{SUFFIX}"))
    label = str(ref.item.path) if ref.item.path is not None else (ref.item.origin or "<config>")
    word = "line" if ref.item.path is not None else "inline row"
    records = [rec for f in files for rec in read_records(f)]
    if not records:
        return Table.empty(label, arity, row_word=word)
    cat = (lambda xs: xs[0]) if len(records) == 1 else np.concatenate
    values = [r["values"] for r in records if "values" in r]
    return Table(label, arity, [cat([r[f"c{j}"] for r in records]) for j in range(arity)],
                 cat(values) if values else None, cat([r["lines"] for r in records]), [], word)
