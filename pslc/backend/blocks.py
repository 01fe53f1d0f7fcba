"""Independent blocks of a ground program: atoms linked by no potential or constraint.

A potential that needs no slack and is not squared (``w·(a·x + c)``) adds to
``q`` only and links nothing; a hinge that can never be active is left out.
Everything else links the atoms it touches. Components are merged, in order,
into groups of about ``target`` variables (atoms plus hinge slacks), each of
which is a smaller program with the same optimum on its atoms.
"""

from __future__ import annotations

import numpy as np

from pslc.backend.conic import NEVER, Terms
from pslc.ground.graph import components, gather_rows, star_edges


class Blocks:
    """The program's rows and atoms cut into independent groups."""

    def __init__(self, t: Terms, target: int | None):
        self.t = t
        n = t.n
        M, C = t.pot_matrix, t.con_matrix
        kept = np.flatnonzero(t.hinge_id != NEVER).astype(np.int32 if M.shape[0] < 2**31 else np.int64)
        p_len = np.diff(M.indptr)
        c_len = np.diff(C.indptr)
        self.comp = None  # each atom's component (split layouts): the blocks' screening reads it
        if target is None:  # one group
            self.n = 1
            self.n_components = 1
            atom_grp = np.zeros(n, dtype=np.int32)
        else:
            self.n_components, comp = atom_components(t)
            hinge_rows = kept[t.hinge_id[kept] >= 0]
            first = M.indices[M.indptr[hinge_rows[p_len[hinge_rows] > 0]]]
            size = np.bincount(comp, minlength=self.n_components) + np.bincount(
                comp[first], minlength=self.n_components)
            del hinge_rows, first
            # consecutive components fill a group until it would pass the target
            group_of = _greedy_groups(size, target)
            self.n = int(group_of.max()) + 1 if len(group_of) else 1
            atom_grp = group_of[comp].astype(np.int32)
            self.comp = comp
        # rows go to the group of their first atom; rows without atoms to group 0
        p_first = np.zeros(len(kept), dtype=np.int32)
        nz = p_len[kept] > 0
        if n:
            p_first[nz] = atom_grp[M.indices[M.indptr[kept[nz]]]]
        del nz
        c_first = np.zeros(C.shape[0], dtype=np.int32)
        if n:
            c_first[c_len > 0] = atom_grp[C.indices[C.indptr[:-1][c_len > 0]]]
        self.atoms, self.atom_bounds = _bucket(atom_grp, self.n)
        order, self.pot_bounds = _bucket(p_first, self.n)
        self.pot_rows = kept[order]
        del order, p_first, kept
        self.con_rows, self.con_bounds = _bucket(c_first, self.n)
        self.local = np.empty(n, dtype=np.int32)  # position of every atom inside its group
        self.local[self.atoms] = np.arange(n, dtype=np.int32) - np.repeat(
            self.atom_bounds[:-1], np.diff(self.atom_bounds)).astype(np.int32)

    def group_atoms(self, k: int) -> np.ndarray:
        return self.atoms[self.atom_bounds[k]:self.atom_bounds[k + 1]]

    def group_potentials(self, k: int) -> np.ndarray:
        return self.pot_rows[self.pot_bounds[k]:self.pot_bounds[k + 1]]

    def group_constraints(self, k: int) -> np.ndarray:
        return self.con_rows[self.con_bounds[k]:self.con_bounds[k + 1]]

    def terms(self, k: int) -> Terms:
        """Group ``k`` as a program of its own (atoms renumbered from 0)."""
        t = self.t
        atoms, pots, cons = self.group_atoms(k), self.group_potentials(k), self.group_constraints(k)
        return Terms(len(atoms), self._rows(t.pot_matrix, pots, len(atoms)), t.pot_constant[pots],
                     t.pot_power[pots], t.pot_weight[pots], t.hinge_id[pots],
                     self._rows(t.con_matrix, cons, len(atoms)), t.con_rhs[cons], t.con_sense[cons],
                     None if self.comp is None else self.comp[atoms])

    def _rows(self, mat, rows: np.ndarray, n_cols: int):
        import scipy.sparse as sp

        lengths, cols, vals = gather_rows(mat, rows)
        indptr = np.zeros(len(rows) + 1, dtype=np.int32)
        np.cumsum(lengths, out=indptr[1:])
        return sp.csr_matrix((vals, self.local[cols], indptr), shape=(len(rows), n_cols))


def atom_components(t: Terms) -> tuple[int, np.ndarray]:
    """Connected components of the atoms, labelled in order of each component's smallest
    atom: atoms are linked by a constraint row, and by a potential row that some point
    activates and that couples them (a hinge, or a squared potential; a linear one adds
    per atom) — each row a star from its first atom."""
    M, C = t.pot_matrix, t.con_matrix
    p_len, c_len = np.diff(M.indptr), np.diff(C.indptr)
    linking = np.flatnonzero((t.hinge_id != NEVER) & (p_len > 1) & ((t.hinge_id >= 0) | (t.pot_power == 2)))

    def edges():
        yield from star_edges(M, linking)
        yield from star_edges(C, np.flatnonzero(c_len > 1))

    return components(t.n, edges=edges())


def _greedy_groups(size: np.ndarray, target: int) -> np.ndarray:
    """Group index per component: a new group starts when the current one would pass ``target``."""
    group_of = np.empty(len(size), dtype=np.int64)
    g, acc = 0, 0
    for k, s in enumerate(size.tolist()):
        if acc and acc + s > target:
            g, acc = g + 1, 0
        group_of[k] = g
        acc += s
    return group_of


def _bucket(labels: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Indices sorted by label (stable) and the bounds of each label's run."""
    # a stable order is unique; numpy sorts 16-bit keys by radix, a few times faster
    order = np.argsort(labels.astype(np.int16) if n < 2**15 else labels, kind="stable")
    if len(order) < 2**31:
        order = order.astype(np.int32)
    return order, np.searchsorted(labels[order], np.arange(n + 1))

