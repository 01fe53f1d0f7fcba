"""The canonical order of a ground program: what the solver sees, as a function of the program.

The grounder numbers atoms and rows in the order the data rows came in. Two
programs that differ only by that order are the same program, but an interior-point
solver given the rows in another order rounds differently, and where the MAP state
is not unique it lands on another point of the optimal face. With the canonical
optimum (:mod:`pslc.backend.canonical`) that point is unique in exact arithmetic,
but its numerical solve still moves it by ~1e-5. Ordering the program canonically
before solving removes that last dependence: any row order gives a bit-identical
solver input, hence a bit-identical answer.

* atoms by ``(predicate name, constants in string order)``;
* inside a row, entries by their atom's canonical rank;
* rows by a 64-bit hash of their content (length, the entries' ranks and
  coefficients, constant, power, weight and kind): one sort, not one per key.
  Rows with one hash are checked to be identical (interchangeable); if two
  different rows ever share one, the rows are sorted by that content itself.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from pslc.backend.conic import NEVER, Terms
from pslc.ground.graph import gather_rows, ranges


def atom_ranks(prog) -> np.ndarray:
    """``rank[atom]``: the atom's position in ``(predicate name, constants)`` order."""
    atoms = prog.atoms
    const_rank = prog.database.rank()
    rank = np.empty(atoms.n, dtype=np.int64)
    pos = 0
    for k in sorted(range(len(atoms.names)), key=lambda k: atoms.names[k]):
        off, args = int(atoms.offsets[k]), np.asarray(atoms.args[k])
        m = int(atoms.offsets[k + 1]) - off
        if m == 0:
            continue
        r = const_rank[args] if args.ndim == 2 else np.zeros((m, 0), dtype=np.int64)
        order = np.lexsort(r.T[::-1]) if r.shape[1] else np.arange(m)
        rank[off + order] = pos + np.arange(m)
        pos += m
    return rank


def _renumber(mat: sp.csr_matrix, rank: np.ndarray, rows: np.ndarray | None = None) -> sp.csr_matrix:
    """``mat`` (or its ``rows``) with column ``j`` moved to ``rank[j]``, entries sorted inside each row."""
    # copies: sorting below works in place, and ``mat`` is the program's
    if rows is None:
        out = sp.csr_matrix((mat.data.copy(), rank[mat.indices], mat.indptr.copy()), shape=mat.shape)
    else:
        lengths, cols, vals = gather_rows(mat, rows)
        indptr = np.zeros(len(rows) + 1, dtype=mat.indptr.dtype)
        np.cumsum(lengths, out=indptr[1:])
        out = sp.csr_matrix((vals, rank[cols], indptr), shape=(len(rows), mat.shape[1]))
    out.has_sorted_indices = False
    out.sort_indices()
    return out


def _mix(x: np.ndarray) -> np.ndarray:
    """SplitMix64's finaliser on uint64 (wrapping arithmetic): a hash of each value."""
    x = (x ^ (x >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    x = (x ^ (x >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return x ^ (x >> np.uint64(31))


def _bits(a: np.ndarray) -> np.ndarray:
    if a.dtype.kind == "f":
        return (a.astype(np.float64) + 0.0).view(np.uint64)  # + 0.0: -0.0 and 0.0 are one value
    return a.astype(np.int64).view(np.uint64)


def row_order(mat: sp.csr_matrix, *keys: np.ndarray, last: np.ndarray | None = None) -> np.ndarray:
    """The rows of ``mat`` (indices sorted) in an order of their content alone: by a
    64-bit hash of the length, the entries' columns and values and ``keys``; rows with
    the same hash are identical (checked), so interchangeable. Where two different
    rows share a hash, :func:`content_order` instead. The rows ``last`` marks come
    after all others, in their own order."""
    m = mat.shape[0]
    if last is None:
        sort = np.arange(m)
        lengths, cols, vals = np.diff(mat.indptr), mat.indices, mat.data
    else:
        sort = np.flatnonzero(~last)
        lengths, cols, vals = gather_rows(mat, sort)  # only the rows sorted are hashed
    h = _mix(lengths.astype(np.uint64) + np.uint64(0x9E3779B97F4A7C15))
    if len(cols):
        starts = np.cumsum(lengths) - lengths
        pos = np.arange(len(cols)) - np.repeat(starts, lengths)
        e = _mix(_mix(cols.astype(np.uint64) * np.uint64(0x100000001B3) + pos.astype(np.uint64)) ^ _bits(vals))
        full = np.flatnonzero(lengths > 0)
        h[full] ^= _mix(np.add.reduceat(e, starts[full]))
    for i, k in enumerate(keys):
        k = np.asarray(k)
        h = _mix(h ^ (_bits(k if last is None else k[sort]) + np.uint64(i + 1)))
    order = sort[np.argsort(h)]  # rows with one hash are identical: no need for a stable sort
    h_of = np.empty(m, dtype=np.uint64)
    h_of[sort] = h
    h = h_of
    if not _same_where_equal(mat, keys, h, order):
        return content_order(mat, *keys, last=last)
    return np.concatenate([order, np.flatnonzero(last)]) if last is not None else order


def _same_where_equal(mat: sp.csr_matrix, keys, h: np.ndarray, order: np.ndarray) -> bool:
    """Whether rows next to each other in ``order`` with one hash have one content."""
    if len(order) < 2:
        return True
    tie = np.flatnonzero(h[order[1:]] == h[order[:-1]])
    a, b = order[tie], order[tie + 1]
    lengths = np.diff(mat.indptr)
    if not np.array_equal(lengths[a], lengths[b]):
        return False
    if not all(np.array_equal(_bits(np.asarray(k)[a]), _bits(np.asarray(k)[b])) for k in keys):
        return False
    ia, ib = ranges(mat.indptr[a], lengths[a]), ranges(mat.indptr[b], lengths[b])
    return bool(np.array_equal(mat.indices[ia], mat.indices[ib])
                and np.array_equal(_bits(mat.data[ia]), _bits(mat.data[ib])))


def content_order(mat: sp.csr_matrix, *keys: np.ndarray, last: np.ndarray | None = None) -> np.ndarray:
    """The rows of ``mat`` (indices sorted) in content order: length, then the
    entries' columns and values, then ``keys`` (first most significant); the rows
    ``last`` marks come after all others, in their own order."""
    m = mat.shape[0]
    lengths = np.diff(mat.indptr)
    sort = np.ones(m, dtype=bool) if last is None else ~last
    out = []
    for L in np.unique(lengths[sort]).tolist():  # rows of one length are padded to it
        rows = np.flatnonzero((lengths == L) & sort)
        start = mat.indptr[rows]
        idx = start[:, None] + np.arange(L)[None, :]
        cols, vals = mat.indices[idx], mat.data[idx]
        # np.lexsort sorts by its last key first
        sort_keys = [k[rows] for k in reversed(keys)]
        sort_keys += [vals[:, j] for j in range(L - 1, -1, -1)]
        sort_keys += [cols[:, j] for j in range(L - 1, -1, -1)]
        out.append(rows[np.lexsort(sort_keys)] if sort_keys else rows)
    if last is not None:
        out.append(np.flatnonzero(last))
    return np.concatenate(out) if out else np.zeros(m, dtype=np.int64)


def canonical_terms(t: Terms, rank: np.ndarray) -> tuple[Terms, np.ndarray, np.ndarray]:
    """``t`` in the canonical order: atom ``j`` becomes ``rank[j]``, and the rows
    are sorted; the rows no point activates (``NEVER``) are left out, as the solver
    never reads them (:class:`pslc.backend.blocks.Blocks`). Returns the new terms and,
    for the potential and constraint rows, which row of ``t`` each new row is
    (``hinge_id`` travels with its row)."""
    keep = np.flatnonzero(t.hinge_id != NEVER)
    pm, cm = _renumber(t.pot_matrix, rank, keep), _renumber(t.con_matrix, rank)
    hid = t.hinge_id[keep]
    kind = np.where(hid >= 0, 1, hid)  # hinge or LINEAR; not the ordinal
    const, power, weight = t.pot_constant[keep], t.pot_power[keep], t.pot_weight[keep]
    p = row_order(pm, const, power, weight, kind)
    c = row_order(cm, t.con_rhs, t.con_sense)
    return Terms(t.n, pm[p], const[p], power[p], weight[p], hid[p],
                 cm[c], t.con_rhs[c], t.con_sense[c]), keep[p], c
