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
* rows by their content (length, the entries' ranks and coefficients, then
  constant, power, weight and kind), identical rows staying interchangeable.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from pslc.backend.conic import NEVER, Terms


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


def _renumber(mat: sp.csr_matrix, rank: np.ndarray) -> sp.csr_matrix:
    """``mat`` with column ``j`` moved to ``rank[j]``, entries sorted inside each row."""
    # copies: sorting below works in place, and ``mat`` is the program's
    out = sp.csr_matrix((mat.data.copy(), rank[mat.indices], mat.indptr.copy()), shape=mat.shape)
    out.has_sorted_indices = False
    out.sort_indices()
    return out


def row_order(mat: sp.csr_matrix, *keys: np.ndarray, last: np.ndarray | None = None) -> np.ndarray:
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
    are sorted. Returns the new terms and, for the potential and constraint rows,
    which row of ``t`` each new row is (``hinge_id`` travels with its row)."""
    pm, cm = _renumber(t.pot_matrix, rank), _renumber(t.con_matrix, rank)
    kind = np.where(t.hinge_id >= 0, 1, t.hinge_id)  # hinge, LINEAR or NEVER; not the ordinal
    # rows no point activates are never solved (:class:`pslc.backend.blocks.Blocks`): not sorted
    p = row_order(pm, t.pot_constant, t.pot_power, t.pot_weight, kind, last=t.hinge_id == NEVER)
    c = row_order(cm, t.con_rhs, t.con_sense)
    return Terms(t.n, pm[p], t.pot_constant[p], t.pot_power[p], t.pot_weight[p], t.hinge_id[p],
                 cm[c], t.con_rhs[c], t.con_sense[c]), p, c
