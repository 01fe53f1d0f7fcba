"""Connected components over integer arrays (no graph library, bounded working memory).

Used to cut a ground program into independent blocks: atoms are nodes, and
every row (potential or constraint) links the atoms it touches, as a star from
its first atom.
"""

from __future__ import annotations

import numpy as np


def ranges(starts: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """Concatenated ``arange(s, s + l)`` for each pair, without a Python loop: each
    range's offset repeated over it, plus the position in the whole."""
    total = int(lengths.sum())
    if total == 0:
        return np.zeros(0, dtype=np.int64)
    dtype = np.int32 if int(starts.max()) + int(lengths.max()) < 2**31 and total < 2**31 else np.int64
    ends = np.cumsum(lengths)
    out = np.repeat((starts - (ends - lengths)).astype(dtype, copy=False), lengths)
    out += np.arange(total, dtype=dtype)
    return out


def gather_rows(mat, rows: np.ndarray):
    """``(lengths, indices, data)`` of some rows of a CSR matrix, in the given order."""
    rows = np.asarray(rows)
    starts = mat.indptr.take(rows)
    lengths = mat.indptr.take(rows + 1) - starts  # not np.diff of the whole indptr: rows may be few
    idx = ranges(starts, lengths)
    return lengths, mat.indices.take(idx), mat.data.take(idx)


def components(n: int, src: np.ndarray | None = None, dst: np.ndarray | None = None, *,
               edges=None) -> tuple[int, np.ndarray]:
    """Connected components of an undirected graph on ``n`` nodes, labelled in order of
    each component's smallest node (union by minimum with pointer jumping, vectorised).

    The edges are ``src``/``dst``, or an iterable ``edges`` of such pairs (chunks keep
    the working memory small; the result does not depend on how they are cut).
    """
    itype = np.int32 if n < 2**31 else np.int64
    parent = np.arange(n, dtype=itype)
    chunks = edges if edges is not None else [(src, dst)]
    for u, v in chunks:
        u, v = np.asarray(u, dtype=itype), np.asarray(v, dtype=itype)
        while len(u):
            pu, pv = parent[u], parent[v]
            differ = pu != pv
            if not differ.any():
                break
            u, v, pu, pv = u[differ], v[differ], pu[differ], pv[differ]
            np.minimum.at(parent, np.maximum(pu, pv), np.minimum(pu, pv))
            while True:  # every node points at its root
                pp = parent[parent]
                if np.array_equal(pp, parent):
                    break
                parent = pp
    roots, labels = np.unique(parent, return_inverse=True)
    return len(roots), labels.astype(itype)


EDGE_CHUNK = 1 << 16


def star_edges(mat, rows: np.ndarray):
    """Edges from each row's first column to its other columns, in chunks of rows."""
    for i in range(0, len(rows), EDGE_CHUNK):
        r = rows[i:i + EDGE_CHUNK]
        starts = mat.indptr.take(r)
        lengths = mat.indptr.take(r + 1) - starts - 1
        yield np.repeat(mat.indices.take(starts), lengths), mat.indices.take(ranges(starts + 1, lengths))
