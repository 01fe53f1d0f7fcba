"""Vectorised relational pieces of grounding: key encoding, joins, atom indexes.

A relation is a set of variable bindings: ``vars`` (variable indexes of a
rule) and ``data`` (int32 ``[n, len(vars)]`` constant ids). Joins are
sort/search based (numpy), never a Python loop per row.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from pslc.ground.graph import ranges

_INT64_LIMIT = 2**62


def encode(columns: list[np.ndarray], radix: int) -> np.ndarray:
    """Combine integer columns (values in ``[0, radix)``) into one int64 key per row.

    Keys are injective. When the mixed-radix product would overflow, the partial
    key is compressed with ``np.unique`` first (keys stay comparable only
    within one call).
    """
    if not columns:
        return np.zeros(0, dtype=np.int64)
    key = columns[0].astype(np.int64, copy=False)
    span = max(int(radix), 1)
    for col in columns[1:]:
        if span * radix >= _INT64_LIMIT:
            uniq, key = np.unique(key, return_inverse=True)
            key = key.astype(np.int64)
            span = max(len(uniq), 1)
        key = key * radix + col.astype(np.int64, copy=False)
        span = span * radix
    return key


def encode_pair(left: list[np.ndarray], right: list[np.ndarray], radix: int) -> tuple[np.ndarray, np.ndarray]:
    """Encode two column lists with one shared, consistent key space."""
    n_left = len(left[0]) if left else 0
    both = [np.concatenate([a, b]) for a, b in zip(left, right)]
    key = encode(both, radix)
    return key[:n_left], key[n_left:]


def key_space(uniq: list[np.ndarray]) -> int:
    """The number of keys of columns coded by their distinct values (one more code each
    for a value not there)."""
    space = 1
    for u in uniq:
        space *= len(u) + 1
    return space


def column_codes(uniq: list[np.ndarray], radix: int, space: int, order=None) -> list[np.ndarray]:
    """Per column a table id -> code: the rank of the id among the column's distinct
    values ``uniq[i]`` (one more code for an id not there), weighted by the column's
    stride, so that a key is the sum of its columns' codes; columns take strides in
    ``order`` (the first varies slowest)."""
    codes: list[np.ndarray] = [np.zeros(0, np.int64)] * len(uniq)
    stride = space
    ctype = np.int32 if space < 2**31 else np.int64
    for i in range(len(uniq)) if order is None else order:
        size = len(uniq[i])
        stride //= size + 1
        code = np.full(radix, size * stride, dtype=ctype)  # "not in this column"
        code[uniq[i]] = np.arange(size, dtype=ctype) * stride
        codes[i] = code
    return codes


def present(col: np.ndarray, radix: int) -> np.ndarray:
    """The distinct values of a column of ids in ``[0, radix)``, ascending (``np.unique``
    by a table of the ids seen: one pass, no sort)."""
    seen = np.zeros(max(int(radix), 1), dtype=bool)
    seen[col] = True
    return np.flatnonzero(seen)


@dataclass
class Relation:
    vars: tuple[int, ...]
    data: np.ndarray  # int32 [n, len(vars)]
    # what was computed from ``data`` (distinct counts, probes), shared by the relations
    # over the same rows (a base relation of a grounding); None: nothing kept
    memo: dict | None = field(default=None, compare=False, repr=False)

    def __len__(self) -> int:
        return int(self.data.shape[0])

    def column(self, var: int) -> np.ndarray:
        return self.data[:, self.vars.index(var)]

    def distinct(self, radix: int | None = None) -> Relation:
        """Drop repeated bindings (keeps the first occurrence order-independent: sorted)."""
        if len(self) <= 1 or not self.vars:
            return self
        return Relation(self.vars, self.data[unique_rows(self.data, radix)])

    def project(self, keep: tuple[int, ...]) -> Relation:
        idx = [self.vars.index(v) for v in keep]
        return Relation(keep, self.data[:, idx])

    def select(self, mask: np.ndarray) -> Relation:
        return Relation(self.vars, self.data[mask])

    def _kept(self, key, make):
        if self.memo is None:
            return make()
        out = self.memo.get(key)
        if out is None:
            out = self.memo[key] = make()
        return out

    def n_distinct(self, keys: tuple[int, ...]) -> int:
        """How many distinct bindings of the variables ``keys`` (1 for none, 0 when empty)."""
        if not keys or not len(self):
            return min(len(self), 1)
        idx = tuple(self.vars.index(v) for v in keys)
        return self._kept(("distinct", idx), lambda: count_distinct(self.data, idx))

    def probe(self, keys: tuple[int, ...], radix: int) -> Probe:
        """The rows grouped by the variables ``keys`` (a join's right side)."""
        idx = tuple(self.vars.index(v) for v in keys)
        return self._kept(("probe", idx), lambda: Probe(self.data, idx, radix))

    def columns(self, keys: tuple[int, ...]) -> np.ndarray:
        """The data of the variables ``keys``, in that order (contiguous)."""
        idx = tuple(self.vars.index(v) for v in keys)
        return self._kept(("columns", idx), lambda: np.ascontiguousarray(self.data[:, list(idx)]))


def count_distinct(data: np.ndarray, cols: tuple[int, ...]) -> int:
    """How many distinct rows the columns ``cols`` of ``data`` hold."""
    if not len(data):
        return 0
    sizes = [int(data[:, c].max()) + 1 for c in cols]
    space = 1
    for sz in sizes:
        space *= sz
    if space >= _INT64_LIMIT:
        return len(unique_rows(data[:, list(cols)]))
    key = data[:, cols[0]].astype(np.int64)
    for c, sz in zip(cols[1:], sizes[1:]):
        key = key * sz + data[:, c]
    if space <= max(4 * len(data), 1 << 20):  # a table of the keys seen
        seen = np.zeros(space, dtype=bool)
        seen[key] = True
        return int(np.count_nonzero(seen))
    return len(np.unique(key))


class Probe:
    """The rows of a relation grouped by the values of some of its columns: a join's right
    side, built once and probed by any number of left rows. Columns are coded by their
    distinct values (in ascending order, and one more code for a value not there), so keys
    sort as the rows' values do; the groups are in that order, rows in a group in row order."""

    DENSE_FACTOR = 2  # a count table when the key space is at most this many times the rows
    DENSE_MIN = 1 << 20  # (or at most this many keys)

    def __init__(self, data: np.ndarray, cols: tuple[int, ...], radix: int):
        radix = max(int(radix), 1)
        uniq = [present(data[:, c], radix) for c in cols]
        space = key_space(uniq)
        self.fallback = space >= _INT64_LIMIT
        if self.fallback:  # keys from the joint encoding of each probe (rare: many wide columns)
            self.data, self.cols, self.radix = data, cols, radix
            return
        self.codes = column_codes(uniq, radix, space)
        rk = self.keys([data[:, c] for c in cols])
        self.order = np.argsort(rk, kind="stable")
        self.dense = space <= max(self.DENSE_FACTOR * len(data), self.DENSE_MIN)
        if self.dense:
            itype = np.int32 if len(data) < 2**31 else np.int64  # kept for the grounding: small
            self.counts_t = np.bincount(rk, minlength=space).astype(itype)
            self.starts_t = (np.cumsum(self.counts_t) - self.counts_t).astype(itype)
        else:
            self.sorted = rk[self.order]

    def keys(self, cols: list[np.ndarray]) -> np.ndarray:
        key = self.codes[0][cols[0]]
        for code, col in zip(self.codes[1:], cols[1:]):
            key += code[col]
        return key

    def ranges(self, cols: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """For left rows with values ``cols``: the start of their group in :attr:`order`,
        the group's size, and the order (positions into the right rows)."""
        if self.fallback:
            lk, rk = encode_pair(cols, [self.data[:, c] for c in self.cols], self.radix)
            order = np.argsort(rk, kind="stable")
            srt = rk[order]
            lo = np.searchsorted(srt, lk, side="left")
            return lo, np.searchsorted(srt, lk, side="right") - lo, order
        lk = self.keys(cols)
        if self.dense:
            return self.starts_t[lk], self.counts_t[lk], self.order
        lo = np.searchsorted(self.sorted, lk, side="left")
        return lo, np.searchsorted(self.sorted, lk, side="right") - lo, self.order


@dataclass
class Matches:
    """Where each left row's matches are among a join's right rows: ``order[lo[i] :
    lo[i] + counts[i]]``."""

    lo: np.ndarray
    counts: np.ndarray
    order: np.ndarray | None  # None: a cross product (every right row, in order)

    def slice(self, a: int, b: int) -> Matches:
        return Matches(self.lo[a:b], self.counts[a:b], self.order)

    def right_rows(self) -> np.ndarray:
        """The right row of every match, grouped by left row in order."""
        rp = ranges(self.lo, self.counts)
        return rp if self.order is None else self.order[rp]


def matches(left: Relation, right: Relation, radix: int) -> Matches:
    """The matches of each left row in ``right`` on their shared variables (nothing of the
    join is allocated)."""
    shared = tuple(v for v in left.vars if v in right.vars)
    if not shared:
        return Matches(np.zeros(len(left), np.int64), np.full(len(left), len(right), dtype=np.int64), None)
    lo, counts, order = right.probe(shared, radix).ranges([left.column(v) for v in shared])
    return Matches(lo, counts, order)


def pairs(m: Matches) -> tuple[np.ndarray, np.ndarray]:
    """The matches as pairs (left row, right row), int64, grouped by left row in order."""
    left = np.repeat(np.arange(len(m.counts), dtype=np.int64), m.counts)
    return left, m.right_rows().astype(np.int64, copy=False)


def join_matches(left: Relation, right: Relation, m: Matches) -> Relation:
    """The natural join of ``left`` and ``right`` from their :func:`matches`: pairs grouped
    by left row in order, within a row in the right rows' key order (then row order)."""
    extra = tuple(v for v in right.vars if v not in left.vars)
    counts = m.counts
    total = int(counts.sum())
    out = np.empty((total, len(left.vars) + len(extra)), dtype=np.int32)
    for j in range(len(left.vars)):  # a column's repeat is cheaper than a gather of rows
        out[:, j] = np.repeat(left.data[:, j], counts)
    if extra and total:
        out[:, len(left.vars):] = right.columns(extra)[m.right_rows()]
    return Relation(left.vars + extra, out)


def unique_rows(data: np.ndarray, radix: int | None = None) -> np.ndarray:
    """Indexes of the first occurrence of each distinct row, in ascending order."""
    if data.shape[1] == 0:
        return np.arange(min(len(data), 1))
    r = int(radix) if radix else int(data.max()) + 1
    key = encode([data[:, i] for i in range(data.shape[1])], max(r, 1))
    _, first = np.unique(key, return_index=True)
    return np.sort(first)


class AtomIndex:
    """Lookup of ground atoms of one predicate: free variable id or observed value.

    Rows are the predicate's targets (free) and observations (fixed); missing
    atoms come back as kind ``MISSING``. Each argument column is mapped to a
    compact code (its distinct constants, and one more code for "not in this
    column"), so the key space is usually small enough for a dense table (one
    array lookup per query); otherwise keys are sorted and searched. A query
    gives a position into the tables :attr:`kind_t`, :attr:`var_t`, :attr:`value_t`
    (whose last entry is the missing atom), so that a caller gathers only what it needs.
    """

    MISSING, OBSERVED, FREE = 0, 1, 2
    DENSE_LIMIT = 1 << 24

    def __init__(self, arity: int, radix: int, target_args: np.ndarray, target_var: np.ndarray,
                 obs_args: np.ndarray, obs_values: np.ndarray):
        self.arity = arity
        self.radix = max(int(radix), 1)
        args = np.concatenate([obs_args, target_args]) if len(target_args) else obs_args
        kind = np.concatenate([np.full(len(obs_args), self.OBSERVED, np.int8),
                               np.full(len(target_args), self.FREE, np.int8)])
        var = np.concatenate([np.full(len(obs_args), -1, np.int64), target_var.astype(np.int64)])
        value = np.concatenate([obs_values, np.zeros(len(target_args))])
        # per-column codes, weighted by the column's stride: a key is their sum
        uniq = [present(args[:, i], self.radix) for i in range(arity)]
        space = key_space(uniq)
        self.wide = space >= _INT64_LIMIT
        self.dense = space <= self.DENSE_LIMIT
        # the column with the most values varies slowest: rows that share it (a batch's
        # images) look up nearby entries
        self.codes = [np.zeros(0, np.int64)] * arity if self.wide else column_codes(
            uniq, self.radix, space, sorted(range(arity), key=lambda i: -len(uniq[i])))
        n = len(args)
        if self.wide:
            sel = self._wide_select(args)
        else:
            key = self._key([args[:, i] for i in range(arity)], n)
            # later rows win (targets over observations: a target is the variable)
            if self.dense:
                slot = np.full(space, -1, dtype=np.int64 if n >= 2**31 else np.int32)
                slot[key] = np.arange(n)
                filled = slot >= 0
                sel = slot[filled].astype(np.int64)
                slot[filled] = np.arange(len(sel))
                self.slot = slot
            else:
                order = np.lexsort((np.arange(n), key))
                ks = key[order]
                last = np.ones(n, dtype=bool)
                if n > 1:
                    last[:-1] = ks[1:] != ks[:-1]
                sel = order[last]
                self.keys = key[sel]
        self.unique = len(sel) == n  # no atom twice among the rows
        kind_s = kind[sel]
        self.kind_t = np.append(kind_s, np.int8(self.MISSING))
        self.var_t = np.append(var[sel], np.int64(-1))
        self.value_t = np.append(np.where(kind_s == self.OBSERVED, value[sel], 0.0), 0.0)
        self.has_free = bool((kind_s == self.FREE).any())
        self.has_observed = bool((kind_s == self.OBSERVED).any())
        self.var32 = self.var_t.astype(np.int32) if len(self.var_t) and self.var_t.max() < 2**31 else self.var_t
        self._derived: dict = {}

    def _wide_select(self, args: np.ndarray) -> np.ndarray:
        """The last row of each distinct atom, when the key space would overflow int64."""
        n = len(args)
        _, inv = np.unique(args, axis=0, return_inverse=True)
        inv = inv.reshape(n)
        last = np.full(int(inv.max()) + 1 if n else 0, -1, dtype=np.int64)
        last[inv] = np.arange(n)
        self._wide_rows = args[last]
        return last

    def _key(self, cols: list, n: int, names=None, memo: dict | None = None) -> np.ndarray:
        """Keys of query columns (int arrays of ids in ``[0, radix)``, or one int each).
        With ``memo``, a column named ``names[i]`` (a variable) is coded once per code
        table (atoms of one predicate that share it); the key is never one of its arrays
        changed in place."""
        base = 0
        parts = []
        for i, (code, col) in enumerate(zip(self.codes, cols)):
            if isinstance(col, (int, np.integer)):
                base += int(code[col])
            elif memo is None or names[i] is None:
                parts.append(code.take(col))
            else:
                mk = (id(code), names[i])
                got = memo.get(mk)
                if got is None:
                    got = memo[mk] = code.take(col)
                parts.append(got)
        if not parts:
            return np.full(n, base, dtype=self.codes[0].dtype if self.codes else np.int64)
        key = parts[0] + parts[1] if len(parts) > 1 else (parts[0] + base if base else parts[0])
        for part in parts[2:]:
            key += part
        if base and len(parts) > 1:
            key += base
        return key

    def positions(self, cols: list, n: int, names=None, memo: dict | None = None) -> np.ndarray:
        """Table positions of the ``n`` atoms whose argument ``i`` is ``cols[i]``: an int
        array of ids in ``[0, radix)``, or one id (negative: a constant not in the
        database, so every atom is missing); -1 (the missing entry) for atoms not here.
        ``names``/``memo``: see :meth:`_key`."""
        if len(self.kind_t) == 1 or any(isinstance(c, (int, np.integer)) and c < 0 for c in cols):
            return np.full(n, -1, dtype=np.int64)
        if self.wide:
            return self._wide_positions(cols, n)
        q = self._key(cols, n, names, memo)
        if self.dense:
            return self.slot.take(q)
        pos = np.searchsorted(self.keys, q)
        np.minimum(pos, len(self.keys) - 1, out=pos)
        return np.where(self.keys[pos] == q, pos, -1)

    def _wide_positions(self, cols: list, n: int) -> np.ndarray:
        rows = np.stack([np.full(n, c) if isinstance(c, (int, np.integer)) else c for c in cols],
                        axis=1).astype(np.int64)
        both = np.concatenate([self._wide_rows.astype(np.int64), rows])
        _, inv = np.unique(both, axis=0, return_inverse=True)
        inv = inv.reshape(len(both))
        slot = np.full(int(inv.max()) + 1, -1, dtype=np.int64)
        slot[inv[:len(self._wide_rows)]] = np.arange(len(self._wide_rows))
        return slot[inv[len(self._wide_rows):]]

    def derived(self, name, make):
        """A table computed once from the others (``make(self)``), by a hashable name
        (what it holds is up to ``make``: an array, or ``True``/``False`` for a uniform one)."""
        t = self._derived.get(name)
        if t is None:
            t = self._derived[name] = make(self)
        return t

    def lookup(self, args: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """For query rows ``args`` [n, arity]: (kind, free var id, observed value)."""
        args = np.asarray(args)
        n = len(args)
        if len(self.kind_t) == 1:
            return np.zeros(n, np.int8), np.full(n, -1, np.int64), np.zeros(n)
        cols, ok = [], np.ones(n, dtype=bool)
        for i in range(self.arity):
            col = args[:, i]
            inside = (col >= 0) & (col < self.radix)
            ok &= inside
            cols.append(np.where(inside, col, 0))
        pos = self.positions(cols, n)
        pos[~ok] = -1
        return self.kind_t[pos], self.var_t[pos], self.value_t[pos]
