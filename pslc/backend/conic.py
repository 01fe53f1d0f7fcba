"""GroundProgram -> Clarabel's conic form, with the data to map solutions back.

    minimise ½ zᵀPz + qᵀz   subject to   A z + s = b,  s ∈ {0}^e × R₊^k

``z = [x, t]``: ``x`` are the free atoms, ``t`` one slack per hinge potential
(cvxpy's epigraph trick: ``w·max(0, a·x + c)`` becomes ``w·t`` with
``t ≥ a·x + c`` and ``t ≥ 0``; squared hinges put ``2w`` on ``P``'s diagonal).
Single-literal (linear) potentials go straight into ``q`` (and ``P`` when
squared). Row order: equalities (zero cone) first, then ``<=`` constraints,
hinge rows, ``t ≥ 0``, ``x ≥ 0``, ``x ≤ 1`` (non-negative cone).

The same assembly serves the whole program (:func:`lower`, for exports and
learning) and one independent block of it with some of its hinges
(:func:`assemble` on the block's :class:`Terms`, for the solver's screening).
It writes the sparse arrays directly; scipy only converts CSR to CSC.

Only ``P`` and ``q`` depend on the weights, so :func:`reweight` gives a new
objective for new weights without touching ``A`` or ``b``.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from pslc.ground.graph import gather_rows, ranges
from pslc.ground.program import EQ, GroundProgram

NEVER, LINEAR = -2, -1  # slack classes of potentials that get no slack


@dataclass
class ConicProgram:
    P: sp.csc_matrix  # upper triangular
    q: np.ndarray
    A: sp.csr_matrix  # CSR from lower(); CSC from assemble(csc=True); Clarabel gets CSC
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
    slack_of_potential: np.ndarray  # int [m]: slack column; -1 lowered linearly; -2 never active
    hinge_potentials: np.ndarray  # int [h]: potential rows that get a slack
    eq_constraints: np.ndarray  # constraint rows in the zero cone, in order
    le_constraints: np.ndarray  # constraint rows that are `<=`, in order
    row_hinge: int  # first A row of the hinge block
    row_slack_nonneg: int
    row_lower: int  # first row of x >= 0
    row_upper: int  # first row of x <= 1


@dataclass
class Terms:
    """What lowering reads: a whole ground program, or one independent block of it.

    ``hinge_id`` numbers the rows that may get a slack (``>= 0``, the program's
    hinge ordinal), or is ``LINEAR`` / ``NEVER``; ``NEVER`` rows are left out.
    """

    n: int
    pot_matrix: sp.csr_matrix
    pot_constant: np.ndarray
    pot_power: np.ndarray
    pot_weight: np.ndarray  # per row
    hinge_id: np.ndarray
    con_matrix: sp.csr_matrix
    con_rhs: np.ndarray
    con_sense: np.ndarray
    components: np.ndarray | None = None  # per atom, its component's label where known (Blocks)

    @functools.cached_property
    def hinges(self) -> tuple[np.ndarray, sp.csr_matrix, np.ndarray]:
        """The hinge candidates (rows with a hinge id), their rows of ``pot_matrix`` and
        their constants: built once, read by every screening round and the canonical solve."""
        cand = np.flatnonzero(self.hinge_id >= 0)
        return cand, self.pot_matrix[cand], self.pot_constant[cand]

    @classmethod
    def of(cls, prog: GroundProgram, weights: np.ndarray, inv: InverseData) -> Terms:
        """The whole of ``prog`` with ``weights`` (one per rule) and ``inv``'s classification."""
        s = inv.slack_of_potential
        return cls(prog.n_atoms, prog.pot_matrix, prog.pot_constant, prog.pot_power,
                   np.asarray(weights, dtype=np.float64)[prog.pot_rule], np.where(s >= 0, s - inv.n_atoms, s),
                   prog.con_matrix, prog.con_rhs, prog.con_sense)


def classify(prog: GroundProgram) -> InverseData:
    """Which potentials need a slack, and the row layout of the whole program's conic form.

    Two exact reductions keep the program small: a hinge that no point of the
    box ``[0, 1]^n`` can activate (``c + Σ max(a_i, 0) ≤ 0``) is left out, and one
    that every point activates (``c + Σ min(a_i, 0) ≥ 0``) is lowered like a
    linear potential, without a slack. A squared hinge needs no ``t ≥ 0`` row
    (``min t²`` over ``t ≥ ℓ`` is ``max(0, ℓ)²``).
    """
    n, m = prog.n_atoms, prog.n_potentials
    hi, lo = activity_bounds(prog.pot_matrix, prog.pot_constant)
    never = prog.pot_hinge & (hi <= 0)
    hinge = prog.pot_hinge & (lo < 0) & ~never
    hinge_rows = np.flatnonzero(hinge).astype(np.int32 if m < 2**31 else np.int64)
    h = len(hinge_rows)
    slack = np.full(m, LINEAR, dtype=np.int32 if n + h < 2**31 else np.int64)
    slack[never] = NEVER
    slack[hinge_rows] = n + np.arange(h)
    eq = np.flatnonzero(prog.con_sense == EQ)
    le = np.flatnonzero(prog.con_sense != EQ)
    n_t = int(np.count_nonzero(prog.pot_power[hinge_rows] == 1))
    r_h = len(eq) + len(le)
    return InverseData(n, slack, hinge_rows, eq, le, r_h, r_h + h, r_h + h + n_t, r_h + h + n_t + n)


def activity_bounds(A: sp.csr_matrix, c: np.ndarray, chunk: int = 1 << 16):
    """Per row, the largest and smallest ``a·x + c`` over the box: ``c + Σ max(a, 0)`` and
    ``c + Σ min(a, 0)`` (computed over slices of rows, so the working memory stays small)."""
    hi, lo = c.copy(), c.copy()
    for r0 in range(0, A.shape[0], chunk):
        ptr = A.indptr[r0:r0 + chunk + 1]
        rows = np.flatnonzero(ptr[1:] > ptr[:-1])
        if not len(rows):
            continue
        seg = A.data[ptr[0]:ptr[-1]]
        starts = ptr[rows] - ptr[0]
        hi[r0 + rows] += np.add.reduceat(np.maximum(seg, 0.0), starts)
        lo[r0 + rows] += np.add.reduceat(np.minimum(seg, 0.0), starts)
    return hi, lo


@dataclass
class AtomObjective:
    """The part of the objective without slacks (potentials lowered linearly): P over atoms, q, offset."""

    P: sp.csc_matrix | None  # upper triangular n x n, None when zero
    q: np.ndarray
    offset: float


def atom_objective(t: Terms) -> AtomObjective:
    n = t.n
    rows = np.flatnonzero(t.hinge_id == LINEAR)
    q = np.zeros(n)
    offset = 0.0
    P = None
    if len(rows):
        lengths, cols, vals = gather_rows(t.pot_matrix, rows)
        w, c = t.pot_weight[rows], t.pot_constant[rows]
        sq = t.pot_power[rows] == 2
        # linear: w (a.x + c);  squared: w (a.x + c)^2 = w x'aa'x + 2wc a.x + wc^2
        coef = np.where(sq, 2.0 * w * c, w)
        q += np.bincount(cols, weights=vals * np.repeat(coef, lengths), minlength=n)
        offset = float(np.sum(np.where(sq, w * c * c, w * c)))
        if sq.any():
            P = _gram_upper(t.pot_matrix, rows[sq], 2.0 * w[sq], n)
    return AtomObjective(P, q, offset)


def _gram_upper(mat: sp.csr_matrix, rows: np.ndarray, w: np.ndarray, n: int) -> sp.csc_matrix:
    """The upper triangle of ``Σ_r w_r a_r a_rᵀ`` over the rows ``rows`` of ``mat``: every pair
    of entries of a row, written directly (one sparse conversion, not three products)."""
    lengths, cols, vals = gather_rows(mat, rows)
    starts = np.cumsum(lengths) - lengths
    row_of = np.repeat(np.arange(len(rows)), lengths)
    i = np.repeat(np.arange(len(cols)), lengths[row_of])  # each entry with every entry of its row
    j = ranges(starts[row_of], lengths[row_of])
    up = cols[i] <= cols[j]
    i, j = i[up], j[up]
    P = sp.csc_matrix((w[row_of[i]] * vals[i] * vals[j], (cols[i], cols[j])), shape=(n, n))
    P.sum_duplicates()
    return P


def assemble(t: Terms, hinges: np.ndarray | None = None, obj: AtomObjective | None = None,
             *, csc: bool = False) -> tuple[ConicProgram, tuple[np.ndarray, np.ndarray]]:
    """The conic program of ``t`` with slacks for the potential rows ``hinges`` (default:
    every row with a hinge id), in that order. Returns it with the ``(eq, le)`` constraint rows."""
    n = t.n
    if hinges is None:
        hinges = np.flatnonzero(t.hinge_id >= 0)
    obj = obj or atom_objective(t)
    h = len(hinges)
    itype = np.int32 if n + h + t.con_rhs.shape[0] + 2 * n < 2**31 else np.int64
    eq = np.flatnonzero(t.con_sense == EQ)
    le = np.flatnonzero(t.con_sense != EQ)
    power = t.pot_power[hinges]
    w = t.pot_weight[hinges]
    lin_t = np.flatnonzero(power == 1)
    slack_cols = np.arange(n, n + h, dtype=itype)

    len_eq, ind_eq, dat_eq = gather_rows(t.con_matrix, eq)
    len_le, ind_le, dat_le = gather_rows(t.con_matrix, le)
    len_h, ind_h, dat_h = gather_rows(t.pot_matrix, hinges)
    # a·x - t <= -c: each hinge row gets its slack entry last (slack columns follow the atoms)
    pos = np.arange(len(ind_h)) + np.repeat(np.arange(h), len_h)
    ends = np.cumsum(len_h + 1) - 1
    ind_hr = np.empty(len(ind_h) + h, dtype=itype)
    dat_hr = np.empty(len(ind_h) + h)
    ind_hr[pos], dat_hr[pos] = ind_h, dat_h
    ind_hr[ends], dat_hr[ends] = slack_cols, -1.0
    atoms = np.arange(n, dtype=itype)
    n_single = len(lin_t) + 2 * n
    lengths = np.concatenate([len_eq, len_le, len_h + 1, np.ones(n_single, dtype=len_h.dtype)])
    indptr = np.zeros(len(lengths) + 1, dtype=itype)
    np.cumsum(lengths, out=indptr[1:])
    indices = np.concatenate([ind_eq.astype(itype), ind_le.astype(itype), ind_hr, slack_cols[lin_t], atoms, atoms])
    data = np.concatenate([dat_eq, dat_le, dat_hr, np.full(len(lin_t) + n, -1.0), np.ones(n)])
    shape = (len(lengths), n + h)
    A = sp.csr_matrix((data, indices, indptr), shape=shape)
    if csc:
        A = A.tocsc()
    b = np.concatenate([t.con_rhs[eq], t.con_rhs[le], -t.pot_constant[hinges], np.zeros(n_single - n),
                        np.ones(n)])
    P, q = _full_objective(n, obj, power, w)
    return ConicProgram(P, q, A, b, len(eq), shape[0] - len(eq), obj.offset), (eq, le)


def _full_objective(n: int, obj: AtomObjective, power: np.ndarray, w: np.ndarray):
    h = len(power)
    sq = power == 2
    q = np.concatenate([obj.q, np.where(sq, 0.0, w)])
    Pa = obj.P
    if Pa is None:
        a_ptr, a_ind, a_dat = np.zeros(n + 1, dtype=np.int32), np.zeros(0, dtype=np.int32), np.zeros(0)
    else:
        a_ptr, a_ind, a_dat = Pa.indptr, Pa.indices, Pa.data
    s_ptr = a_ptr[-1] + np.cumsum(sq)
    indptr = np.concatenate([a_ptr, s_ptr]).astype(np.int64 if n + h >= 2**31 else np.int32)
    indices = np.concatenate([a_ind, n + np.flatnonzero(sq)]).astype(indptr.dtype)
    data = np.concatenate([a_dat, 2.0 * w[sq]])
    return sp.csc_matrix((data, indices, indptr), shape=(n + h, n + h)), q


def lower(prog: GroundProgram, weights: np.ndarray | None = None) -> tuple[ConicProgram, InverseData]:
    """Build the conic program of the whole of ``prog`` (with its weights, or ``weights``)."""
    w = prog.weights if weights is None else np.asarray(weights, dtype=np.float64)
    inv = classify(prog)
    cp, _ = assemble(Terms.of(prog, np.nan_to_num(w), inv), inv.hinge_potentials)
    return cp, inv


def reweight(prog: GroundProgram, cp: ConicProgram, inv: InverseData, weights: np.ndarray) -> ConicProgram:
    """The same feasible set with the objective of new weights."""
    t = Terms.of(prog, weights, inv)
    obj = atom_objective(t)
    hp = inv.hinge_potentials
    P, q = _full_objective(t.n, obj, t.pot_power[hp], t.pot_weight[hp])
    return ConicProgram(P, q, cp.A, cp.b, cp.n_zero, cp.n_nonneg, obj.offset)
