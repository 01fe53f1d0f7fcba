"""Vectorised relational pieces of grounding: key encoding, joins, atom indexes.

A relation is a set of variable bindings: ``vars`` (variable indexes of a
rule) and ``data`` (int32 ``[n, len(vars)]`` constant ids). Joins are
sort/search based (numpy), never a Python loop per row.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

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


@dataclass
class Relation:
    vars: tuple[int, ...]
    data: np.ndarray  # int32 [n, len(vars)]

    def __len__(self) -> int:
        return int(self.data.shape[0])

    def column(self, var: int) -> np.ndarray:
        return self.data[:, self.vars.index(var)]

    def distinct(self, radix: int | None = None) -> "Relation":
        """Drop repeated bindings (keeps the first occurrence order-independent: sorted)."""
        if len(self) <= 1 or not self.vars:
            return self
        return Relation(self.vars, self.data[unique_rows(self.data, radix)])

    def project(self, keep: tuple[int, ...]) -> "Relation":
        idx = [self.vars.index(v) for v in keep]
        return Relation(keep, self.data[:, idx])

    def select(self, mask: np.ndarray) -> "Relation":
        return Relation(self.vars, self.data[mask])


def unique_rows(data: np.ndarray, radix: int | None = None) -> np.ndarray:
    """Indexes of the first occurrence of each distinct row, in ascending order."""
    if data.shape[1] == 0:
        return np.arange(min(len(data), 1))
    r = int(radix) if radix else int(data.max()) + 1
    key = encode([data[:, i] for i in range(data.shape[1])], max(r, 1))
    _, first = np.unique(key, return_index=True)
    return np.sort(first)


def expand_matches(left_key: np.ndarray, right_key: np.ndarray, space: int | None = None,
                   check=None) -> tuple[np.ndarray, np.ndarray]:
    """All pairs ``(i, j)`` with ``left_key[i] == right_key[j]`` (an equi-join).

    With ``space`` (keys known to lie in ``[0, space)``) and a small enough key
    space, match ranges come from a dense count table instead of binary search.
    """
    order = np.argsort(right_key, kind="stable")
    if space is not None and space <= max(4 * (len(left_key) + len(right_key)), 1 << 16):
        counts_r = np.bincount(right_key, minlength=space)
        starts_r = np.cumsum(counts_r) - counts_r
        lo = starts_r[left_key]
        counts = counts_r[left_key]
    else:
        sorted_keys = right_key[order]
        lo = np.searchsorted(sorted_keys, left_key, side="left")
        hi = np.searchsorted(sorted_keys, left_key, side="right")
        counts = hi - lo
    total = int(counts.sum())
    if check is not None:
        check(total)  # may refuse (raise) before the pairs are allocated
    left_idx = np.repeat(np.arange(len(left_key), dtype=np.int64), counts)
    if total == 0:
        return left_idx, np.zeros(0, dtype=np.int64)
    starts = np.repeat(lo - np.concatenate([[0], np.cumsum(counts)[:-1]]), counts)
    right_pos = starts + np.arange(total, dtype=np.int64)
    return left_idx, order[right_pos]


def match_counts(left: Relation, right: Relation, radix: int) -> np.ndarray:
    """How many rows of ``right`` each row of ``left`` joins with (int64, one per left
    row; nothing of the join is allocated)."""
    shared = [v for v in left.vars if v in right.vars]
    if not shared:
        return np.full(len(left), len(right), dtype=np.int64)
    lk, rk = encode_pair([left.column(v) for v in shared], [right.column(v) for v in shared], radix)
    rs = np.sort(rk)
    return (np.searchsorted(rs, lk, side="right") - np.searchsorted(rs, lk, side="left")).astype(np.int64)


def join(left: Relation, right: Relation, radix: int, check=None) -> Relation:
    """Natural join on the shared variables (a cross product when there are none);
    ``check(rows)`` is called with the result's exact size before it is allocated."""
    shared = [v for v in left.vars if v in right.vars]
    extra = [v for v in right.vars if v not in left.vars]
    if not shared:
        nl, nr = len(left), len(right)
        if check is not None:
            check(nl * nr)
        li = np.repeat(np.arange(nl), nr)
        ri = np.tile(np.arange(nr), nl)
    else:
        lk, rk = encode_pair([left.column(v) for v in shared], [right.column(v) for v in shared], radix)
        space = radix ** len(shared) if radix ** len(shared) < _INT64_LIMIT else None
        li, ri = expand_matches(lk, rk, space, check)
    cols = [left.data[li]]
    if extra:
        cols.append(right.data[ri][:, [right.vars.index(v) for v in extra]])
    data = np.concatenate(cols, axis=1) if len(cols) > 1 else cols[0]
    return Relation(left.vars + tuple(extra), data.astype(np.int32, copy=False))


class AtomIndex:
    """Lookup of ground atoms of one predicate: free variable id or observed value.

    Rows are the predicate's targets (free) and observations (fixed); missing
    atoms come back as kind ``MISSING``. Each argument column is mapped to a
    compact code (its distinct constants), so the key space is usually small
    enough for a dense table (one array lookup per query); otherwise keys are
    sorted and searched.
    """

    MISSING, OBSERVED, FREE = 0, 1, 2
    DENSE_LIMIT = 1 << 24

    def __init__(self, arity: int, radix: int, target_args: np.ndarray, target_var: np.ndarray,
                 obs_args: np.ndarray, obs_values: np.ndarray):
        self.arity = arity
        args = np.concatenate([obs_args, target_args]) if len(target_args) else obs_args
        kind = np.concatenate([np.full(len(obs_args), self.OBSERVED, np.int8),
                               np.full(len(target_args), self.FREE, np.int8)])
        var = np.concatenate([np.full(len(obs_args), -1, np.int64), target_var.astype(np.int64)])
        value = np.concatenate([obs_values, np.full(len(target_args), np.nan)])
        # per-column codes
        self.col_maps = []
        self.sizes = []
        for i in range(arity):
            col = args[:, i]
            uniq = np.unique(col)
            cmap = np.full(max(radix, 1), -1, dtype=np.int64)
            cmap[uniq] = np.arange(len(uniq))
            self.col_maps.append(cmap)
            self.sizes.append(max(len(uniq), 1))
        space = 1
        for sz in self.sizes:
            space *= sz
        self.dense = space <= self.DENSE_LIMIT
        key, ok = self._key(args)
        # later rows win (targets over observations: a target is the variable)
        if self.dense:
            self.slot = np.full(space, -1, dtype=np.int64)
            self.slot[key] = np.arange(len(key))
            sel = self.slot[self.slot >= 0]
            remap = np.full(len(key), -1, dtype=np.int64)
            remap[sel] = np.arange(len(sel))
            self.slot[self.slot >= 0] = remap[self.slot[self.slot >= 0]]
        else:
            order = np.lexsort((np.arange(len(key)), key))
            ks = key[order]
            last = np.ones(len(ks), dtype=bool)
            if len(ks) > 1:
                last[:-1] = ks[1:] != ks[:-1]
            sel = order[last]
            self.keys = key[sel]
        self.kind = kind[sel]
        self.var = var[sel]
        self.value = value[sel]

    def _key(self, args: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        n = len(args)
        key = np.zeros(n, dtype=np.int64)
        ok = np.ones(n, dtype=bool)
        for i in range(self.arity):
            code = self.col_maps[i][np.clip(args[:, i], 0, len(self.col_maps[i]) - 1)]
            ok &= (code >= 0) & (args[:, i] >= 0) & (args[:, i] < len(self.col_maps[i]))
            key = key * self.sizes[i] + np.maximum(code, 0)
        return key, ok

    def lookup(self, args: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """For query rows ``args`` [n, arity]: (kind, free var id, observed value)."""
        n = len(args)
        if len(self.kind) == 0:
            return np.zeros(n, np.int8), np.full(n, -1, np.int64), np.zeros(n)
        q, ok = self._key(args)
        if self.dense:
            pos = self.slot[q]
            hit = ok & (pos >= 0)
            pos = np.maximum(pos, 0)
        else:
            pos = np.minimum(np.searchsorted(self.keys, q), len(self.keys) - 1)
            hit = ok & (self.keys[pos] == q)
        kind = np.where(hit, self.kind[pos], self.MISSING).astype(np.int8)
        var = np.where(hit, self.var[pos], -1)
        value = np.where(hit & (kind == self.OBSERVED), self.value[pos], 0.0)
        return kind, var, value
