"""GroundProgram -> Clarabel's conic form, with the data to map solutions back.

    minimise ½ zᵀPz + qᵀz   subject to   A z + s = b,  s ∈ {0}^e × R₊^k

``z = [x, t]``: ``x`` are the free atoms, ``t`` one slack per hinge potential
(cvxpy's epigraph trick: ``w·max(0, a·x + c)`` becomes ``w·t`` with
``t ≥ a·x + c`` and ``t ≥ 0``; squared hinges put ``2w`` on ``P``'s diagonal).
Single-literal (linear) potentials go straight into ``q`` (and ``P`` when
squared). Row order: equalities (zero cone) first, then ``<=`` constraints,
hinge rows, ``t ≥ 0``, ``x ≥ 0``, ``x ≤ 1`` (non-negative cone).

Only ``P`` and ``q`` depend on the weights, so :func:`reweight` gives a new
objective for new weights without touching ``A`` or ``b``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from pslc.ground.program import EQ, GroundProgram


@dataclass
class ConicProgram:
    P: sp.csc_matrix  # upper triangular
    q: np.ndarray
    A: sp.csr_matrix  # Clarabel gets a CSC copy
    b: np.ndarray
    n_zero: int  # rows in the zero cone
    n_nonneg: int  # rows in the non-negative cone
    objective_offset: float = 0.0

    @property
    def n_vars(self) -> int:
        return int(self.q.shape[0])


@dataclass
class InverseData:
    """Where each part of the ground program went."""

    n_atoms: int
    slack_of_potential: np.ndarray  # int64 [m]: slack column; -1 lowered linearly; -2 never active
    hinge_potentials: np.ndarray  # int64 [h]: potential rows that got a slack
    eq_constraints: np.ndarray  # constraint rows in the zero cone, in order
    le_constraints: np.ndarray  # constraint rows that are `<=`, in order
    row_hinge: int  # first A row of the hinge block
    row_slack_nonneg: int
    row_lower: int  # first row of x >= 0
    row_upper: int  # first row of x <= 1


def _objective(prog: GroundProgram, inv: InverseData, weights: np.ndarray):
    n = inv.n_atoms
    h = len(inv.hinge_potentials)
    nz = n + h
    w_row = weights[prog.pot_rule]
    q = np.zeros(nz)
    diag = np.zeros(nz)
    hp = inv.hinge_potentials
    sq = prog.pot_power[hp] == 2
    slack_cols = n + np.arange(h)
    q[slack_cols[~sq]] += w_row[hp][~sq]
    diag[slack_cols[sq]] += 2.0 * w_row[hp][sq]
    offset = 0.0
    lin = np.flatnonzero(inv.slack_of_potential == -1)
    blocks = []
    if len(lin):
        A_lin = prog.pot_matrix[lin]
        c_lin = prog.pot_constant[lin]
        w_lin = w_row[lin]
        p1 = prog.pot_power[lin] == 1
        if p1.any():
            q[:n] += A_lin[p1].T @ w_lin[p1]
            offset += float(np.sum(w_lin[p1] * c_lin[p1]))
        if (~p1).any():
            A2 = A_lin[~p1]
            w2 = w_lin[~p1]
            c2 = c_lin[~p1]
            # w (a.x + c)^2 = w x'aa'x + 2wc a.x + wc^2  ->  P += 2w aa'
            blocks.append((A2.T @ sp.diags(2.0 * w2) @ A2))
            q[:n] += A2.T @ (2.0 * w2 * c2)
            offset += float(np.sum(w2 * c2 * c2))
    P = sp.diags(diag, format="csc", shape=(nz, nz))
    for blk in blocks:
        P = P + sp.block_diag([blk, sp.csc_matrix((h, h))], format="csc")
    P = sp.triu(P, format="csc")
    return P, q, offset


def lower(prog: GroundProgram, weights: np.ndarray | None = None) -> tuple[ConicProgram, InverseData]:
    """Build the conic program of ``prog`` (with its weights, or ``weights``).

    Two exact reductions keep the program small: a hinge that no point of the
    box ``[0, 1]^n`` can activate (``c + Σ max(a_i, 0) ≤ 0``) is left out, and one
    that every point activates (``c + Σ min(a_i, 0) ≥ 0``) is lowered like a
    linear potential, without a slack. A squared hinge needs no ``t ≥ 0`` row
    (``min t²`` over ``t ≥ ℓ`` is ``max(0, ℓ)²``).
    """
    w = prog.weights if weights is None else np.asarray(weights, dtype=np.float64)
    n = prog.n_atoms
    m = prog.n_potentials
    A_pot = prog.pot_matrix
    hi = prog.pot_constant + np.asarray(A_pot.maximum(0).sum(axis=1)).ravel()
    lo = prog.pot_constant + np.asarray(A_pot.minimum(0).sum(axis=1)).ravel()
    hinge = prog.pot_hinge & (lo < 0)
    never = prog.pot_hinge & (hi <= 0)
    hinge &= ~never
    hinge_rows = np.flatnonzero(hinge).astype(np.int32 if m < 2**31 else np.int64)
    h = len(hinge_rows)
    slack = np.full(m, -1, dtype=np.int32 if n + h < 2**31 else np.int64)
    slack[never] = -2
    slack[hinge_rows] = n + np.arange(h)
    eq = np.flatnonzero(prog.con_sense == EQ)
    le = np.flatnonzero(prog.con_sense != EQ)
    nz = n + h
    linear_hinge = prog.pot_power[hinge_rows] == 1
    n_t = int(linear_hinge.sum())

    # A is assembled once from COO parts (no intermediate stacked copies)
    parts_r, parts_c, parts_v = [], [], []
    row0 = 0

    def add_rows(mat: sp.csr_matrix) -> None:
        nonlocal row0
        coo = mat.tocoo()
        parts_r.append(coo.row.astype(np.int32) + np.int32(row0))
        parts_c.append(coo.col.astype(np.int32))
        parts_v.append(coo.data)
        row0 += mat.shape[0]

    def add_diag(cols: np.ndarray, value: float) -> None:
        nonlocal row0
        parts_r.append(row0 + np.arange(len(cols), dtype=np.int32))
        parts_c.append(cols.astype(np.int32))
        parts_v.append(np.full(len(cols), value))
        row0 += len(cols)

    add_rows(prog.con_matrix[eq])
    add_rows(prog.con_matrix[le])
    r_hinge = row0
    add_rows(A_pot[hinge_rows])  # a·x - t <= -c
    parts_r.append(r_hinge + np.arange(h, dtype=np.int32))
    parts_c.append(n + np.arange(h, dtype=np.int32))
    parts_v.append(np.full(h, -1.0))
    add_diag(n + np.flatnonzero(linear_hinge), -1.0)  # -t <= 0 (linear hinges)
    add_diag(np.arange(n), -1.0)  # -x <= 0
    add_diag(np.arange(n), 1.0)  # x <= 1
    # CSR: the block split slices rows; a whole solve converts to CSC on the fly
    A = sp.csr_matrix((np.concatenate(parts_v), (np.concatenate(parts_r), np.concatenate(parts_c))),
                      shape=(row0, nz))
    del parts_r, parts_c, parts_v
    b = np.concatenate([prog.con_rhs[eq], prog.con_rhs[le], -prog.pot_constant[hinge_rows],
                        np.zeros(n_t), np.zeros(n), np.ones(n)])
    r_h = len(eq) + len(le)
    inv = InverseData(n, slack, hinge_rows, eq, le, r_h, r_h + h, r_h + h + n_t, r_h + h + n_t + n)
    P, q, offset = _objective(prog, inv, w)
    cp = ConicProgram(P, q, A, b, len(eq), A.shape[0] - len(eq), offset)
    return cp, inv


def reweight(prog: GroundProgram, cp: ConicProgram, inv: InverseData, weights: np.ndarray) -> ConicProgram:
    """The same feasible set with the objective of new weights."""
    P, q, offset = _objective(prog, inv, np.asarray(weights, dtype=np.float64))
    return ConicProgram(P, q, cp.A, cp.b, cp.n_zero, cp.n_nonneg, offset)
