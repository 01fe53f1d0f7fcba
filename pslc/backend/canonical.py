"""The canonical optimum: the MAP state as a function of the program alone.

A PSL program's MAP state is often not unique (linear hinges, and atoms no
potential pins down, leave a face of optimal points). Which point of that face an
interior-point solve returns depends on the rows' order, on the block layout and on
screening. The canonical optimum is the optimal point nearest the reference point
``r = ½`` (every atom at ½: within a sum-to-one block the uniform distribution):

    minimise ½‖x − r‖²  over the optimal face  F = {z feasible : P z = P z*, qᵀz ≤ qᵀz*}

— for a convex quadratic program ``min ½zᵀPz + qᵀz`` the optimal set is exactly ``F``
for any optimum ``z*``. Here ``P z = P z*`` says: every squared hinge keeps its
slack (``t_j ≤ t_j* + δ``) and every squared potential lowered without a slack
keeps its linear part (``|a·x − a·x*| ≤ δ``); the linear part of the objective may
not grow (``qᵀz ≤ qᵀz* + δ·max(1, |qᵀz*|)``). The second solve is strictly convex
in ``x``, so its answer is unique; ``δ`` (a few times the solver tolerance) only
absorbs the first solve's own error. Hinges that screening left out are checked at
the new point, and added (with their slacks) if the move activated any.

The first solve's multipliers stay valid (any primal optimum pairs with any dual
optimum in the KKT conditions), so explanations and learning are unchanged.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from pslc.backend.conic import LINEAR, AtomObjective, ConicProgram, Terms, assemble, atom_objective
from pslc.backend.solution import Status

REFERENCE = 0.5  # the point the canonical optimum is nearest to (every atom)
TIGHT = 1e-12  # the first solve's tolerances: the face is pinned at its slacks, so they must be accurate
SLACK = 10.0  # δ = SLACK × the solver's feasibility tolerance (of the tight solve)
MAX_ROUNDS = 4  # rounds that add hinges a move activated; the last adds every hinge


def face_program(t: Terms, sel: np.ndarray, obj: AtomObjective, z: np.ndarray, delta: float) -> ConicProgram:
    """The second solve over the optimal face around the first solve's ``z`` (atoms,
    then the slacks of the hinge rows ``sel`` in that order)."""
    n, h = t.n, len(sel)
    cp, _ = assemble(t, sel, obj)
    A = cp.A.tocsr()
    rows, rhs = [], []
    # squared hinges keep their slack
    sq = np.flatnonzero(t.pot_power[sel] == 2)
    if len(sq):
        rows.append(sp.csr_matrix((np.ones(len(sq)), (np.arange(len(sq)), n + sq)), shape=(len(sq), n + h)))
        rhs.append(z[n + sq] + delta)
    # squared potentials without a slack keep a·x
    lin_sq = np.flatnonzero((t.hinge_id == LINEAR) & (t.pot_power == 2) & (t.pot_weight > 0))
    if len(lin_sq):
        a = t.pot_matrix[lin_sq]
        a = sp.hstack([a, sp.csr_matrix((len(lin_sq), h))], format="csr")
        ax = a @ z
        rows += [a, -a]
        rhs += [ax + delta, -ax + delta]
    # the linear part of the objective does not grow
    lin = float(cp.q @ z)
    rows.append(sp.csr_matrix(cp.q.reshape(1, -1)))
    rhs.append(np.array([lin + delta * max(1.0, abs(lin))]))
    A2 = sp.vstack([A, *rows], format="csc")
    b2 = np.concatenate([cp.b, *rhs])
    P = sp.diags(np.concatenate([np.ones(n), np.zeros(h)]), format="csc")
    q = np.concatenate([np.full(n, -REFERENCE), np.zeros(h)])
    return ConicProgram(P, q, A2, b2, cp.n_zero, A2.shape[0] - cp.n_zero)


def canonical_point(t: Terms, cand: np.ndarray, work: np.ndarray, obj: AtomObjective, z: np.ndarray,
                    config, delta: float) -> tuple[np.ndarray | None, int, float]:
    """The canonical optimum of one block (its atoms), the solver iterations it took and
    its seconds; ``None`` when the second solve failed (the caller keeps ``z``).

    ``cand`` are the block's hinge rows, ``work`` which of them the first solve had
    (``z``'s slacks are those of ``cand[work]``, in order); ``delta`` is the face's
    slack."""
    from pslc.backend.clarabel_backend import solve_conic

    n = t.n
    H, c = t.pot_matrix[cand], t.pot_constant[cand]
    work = work.copy()
    iters, spent = 0, 0.0
    cfg = config.model_copy(update={"screening": False})
    zc = z
    for rnd in range(MAX_ROUNDS):
        sel = cand[work]
        res = solve_conic(face_program(t, sel, obj, zc, delta), cfg)
        iters += res.iterations
        spent += res.solve_time
        if not res.status.ok:
            return None, iters, spent
        x = np.clip(res.x[:n], 0.0, 1.0)
        if work.all():
            return x, iters, spent
        ell = H @ x + c
        new = ~work & (ell > config.tol_feas)
        if not new.any():
            return x, iters, spent
        # the move activated left-out hinges: give them slacks (zero at the first optimum)
        grown = work | new if rnd + 2 < MAX_ROUNDS else np.ones_like(work)
        slacks = np.zeros(int(grown.sum()))
        slacks[np.flatnonzero(work[grown])] = zc[n:]
        zc = np.concatenate([zc[:n], slacks])
        work = grown
    return None, iters, spent


def solve_canonical(t: Terms, config, solve_block):
    """``solve_block`` at the tight tolerance :data:`TIGHT`, then the canonical optimum.

    Where the tight solve ends inaccurate (Clarabel could not reach 1e-12), the block
    is solved again at the asked tolerance and its first optimum is kept
    (``canonical = -1``, counted in the solution's ``stats``)."""
    plain = config.model_copy(update={"canonical": False})
    tol = min(TIGHT, config.tol_feas)
    tight = plain.model_copy(update={"tol_gap_abs": min(TIGHT, config.tol_gap_abs),
                                     "tol_gap_rel": min(TIGHT, config.tol_gap_rel), "tol_feas": tol})
    res = solve_block(t, tight)
    if res.status is Status.OPTIMAL_INACCURATE:
        res = solve_block(t, plain)
        res.canonical = -1
        return res
    if not res.status.ok:
        return res
    cand = np.flatnonzero(t.hinge_id >= 0)
    x, iters, spent = canonical_point(t, cand, res.selected, atom_objective(t), res.z, tight, SLACK * tol)
    res.iterations += iters
    res.solve_time += spent
    if x is None:
        res.canonical = -1
    else:
        res.x, res.canonical = x, 1
    return res
