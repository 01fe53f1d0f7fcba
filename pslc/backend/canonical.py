"""The canonical optimum: the MAP state as a function of the program alone.

A PSL program's MAP state is often not unique (linear hinges, and atoms no
potential pins down, leave a face of optimal points). Which point of that face an
interior-point solve returns depends on the rows' order, on the block layout and on
screening. The canonical optimum is the optimal point nearest the reference point
``r = ½`` (every atom at ½: within a sum-to-one block the uniform distribution):

    minimise ½‖x − r‖²  over the optimal face  F = {z feasible : P z = P z*, qᵀz ≤ qᵀz*}

— for a convex quadratic program ``min ½zᵀPz + qᵀz`` the optimal set is exactly ``F``
for any optimum ``z*``. Here ``P z = P z*`` says: every squared hinge keeps its
slack, ``a·x + c ≤ t*`` (the slack itself is no variable of the second solve), and
every squared potential lowered without a slack keeps its linear part
(``|a·x − a·x*| ≤ δ``); the part of the objective that is linear (linear hinges'
slacks, linear potentials) may not grow (``qᵀz ≤ qᵀz* + δ·max(1, |qᵀz*|)``). The
second solve is strictly convex in ``x``, so its answer is unique; ``δ`` (a few
times the solver tolerance) only absorbs the first solve's own error.

Most atoms have the same value at every optimum, and those need no second solve
(:func:`face_fixed`): an atom whose bound has a positive multiplier in the first
solve sits at that bound on the whole face (complementary slackness holds between any
primal and any dual optimum), as does a row with a positive multiplier (a squared
hinge, a ``<=`` constraint: active on the whole face); with the equality
constraints and the pinned linear parts these rows are equalities on ``F``, and an
equality whose other atoms are all fixed fixes its last one (found by peeling, an
exact and combinatorial test). The second solve is over the other atoms only, with
the fixed ones' values moved into the right-hand sides; it is skipped where every
atom is fixed (the optimum is unique). A multiplier counts as positive above
:data:`POSITIVE`, a million times the first solve's tolerance, and a bound fixes its atom
only when the first solve has the atom within :data:`AT_BOUND` of it; anything else
leaves the row an inequality and the atom free, which is always exact (only slower). A
point whose fixed atoms leave a hard constraint short by more than :data:`FEASIBLE` is
solved again over every atom.

Hinges that screening left out are checked at the new point, and added if the move
activated any. The first solve's multipliers stay valid (any primal optimum pairs
with any dual optimum in the KKT conditions), so explanations and learning are unchanged.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from pslc.backend.conic import LINEAR, ConicProgram, Terms
from pslc.backend.solution import Status
from pslc.ground.graph import gather_rows
from pslc.ground.program import EQ

REFERENCE = 0.5  # the point the canonical optimum is nearest to (every atom)
TIGHT = 1e-12  # the first solve's tolerances: the face is pinned at its slacks, so they must be accurate
SLACK = 10.0  # δ = SLACK × the solver's feasibility tolerance (of the tight solve)
POSITIVE = 1e-6  # a multiplier above this (1e6 × TIGHT) is positive: its bound or row is active on the face
AT_BOUND = 1e-9  # ... and an atom is fixed at its bound only if the first solve has it this close to it:
# at a 1e-12 complementarity gap an atom at 1.2e-6 can carry a bound multiplier of 1e-6
# (seen at 5,000 x 30: snapping it to 0 broke its sum-to-one by 1.2e-6)
FEASIBLE = 1e-9  # the canonical point's largest hard-constraint violation before the full face solve is used
MAX_ROUNDS = 4  # rounds that add hinges a move activated; the last adds every hinge


def face_fixed(t: Terms, res) -> tuple[np.ndarray, np.ndarray]:
    """Which atoms of the block have one value on the whole optimal face, and the values
    (``res`` is the first solve's :class:`pslc.backend.solve.BlockResult`)."""
    n = t.n
    value = np.clip(res.z[:n], 0.0, 1.0)
    low = (res.lower > POSITIVE) & (value <= AT_BOUND)
    high = (res.upper > POSITIVE) & (value >= 1.0 - AT_BOUND) & ~low
    value[low], value[high] = 0.0, 1.0
    known = low | high
    cand = np.flatnonzero(t.hinge_id >= 0)
    sel = cand[res.selected]
    duals = res.hinge_duals[res.selected]
    equal = [
        (t.con_matrix, np.flatnonzero((t.con_sense == EQ) | (res.con_duals > POSITIVE))),
        (t.pot_matrix, sel[(t.pot_power[sel] == 2) & (duals > POSITIVE)]),
        (t.pot_matrix, _pinned_rows(t)),
    ]
    parts = [gather_rows(mat, rows) + (len(rows),) for mat, rows in equal]
    offs = np.cumsum([0] + [p[3] for p in parts])
    r = np.concatenate([np.repeat(np.arange(p[3]), p[0]) + o for p, o in zip(parts, offs)]).astype(np.int64)
    key = r * n + np.concatenate([p[1] for p in parts])
    vals = np.concatenate([p[2] for p in parts])
    order = np.argsort(key, kind="stable")
    key, vals = key[order], vals[order]
    first = np.flatnonzero(np.r_[True, key[1:] != key[:-1]]) if len(key) else np.zeros(0, dtype=np.int64)
    total = np.add.reduceat(vals, first) if len(key) else vals
    key = key[first][total != 0.0]  # an atom whose coefficients cancel is not in the row
    rows, cols = key // max(n, 1), key % max(n, 1)
    unknown = ~known
    while True:  # an equality with one atom not fixed fixes it
        open_ = unknown[cols]
        single = np.bincount(rows[open_], minlength=int(offs[-1])) == 1
        hit = open_ & single[rows]
        if not hit.any():
            break
        unknown[cols[hit]] = False
    return ~unknown, value


def _pinned_rows(t: Terms) -> np.ndarray:
    """Squared potentials without a slack: their linear part is the same on the face."""
    return np.flatnonzero((t.hinge_id == LINEAR) & (t.pot_power == 2) & (t.pot_weight > 0))


@dataclass
class _Rows:
    """Rows ``a·x (+ slack) ≤ b`` (or ``=``) over the free atoms, as COO pieces."""

    r: list
    c: list
    v: list
    b: list
    count: int = 0

    def add(self, rr: np.ndarray, cc: np.ndarray, vv: np.ndarray, bb: np.ndarray) -> None:
        self.r.append(rr + self.count)
        self.c.append(cc)
        self.v.append(vv)
        self.b.append(bb)
        self.count += len(bb)


def _restricted(mat, rows: np.ndarray, local: np.ndarray, value: np.ndarray):
    """``mat``'s rows over the free atoms (``local >= 0``): the rows touching one, their
    entries there (row, local column, value) and the fixed atoms' part ``Σ a·value``."""
    lengths, cols, vals = gather_rows(mat, rows)
    rr = np.repeat(np.arange(len(rows)), lengths)
    lc = local[cols]
    free = lc >= 0
    fixed_part = np.bincount(rr[~free], weights=vals[~free] * value[cols[~free]], minlength=len(rows))
    touches = np.bincount(rr[free], minlength=len(rows)) > 0
    keep = np.flatnonzero(touches)
    renum = np.cumsum(touches) - 1
    return keep, renum[rr[free]], lc[free], vals[free], fixed_part[keep]


def face_program(t: Terms, fixed: np.ndarray, value: np.ndarray, hinges: np.ndarray, slack: np.ndarray,
                 delta: float, lin_bound: float | None) -> tuple[ConicProgram, np.ndarray]:
    """The second solve over the free atoms (then the slacks of the linear hinges among
    ``hinges``, the hinge rows kept, whose first-solve slacks are ``slack``); the atoms
    fixed at ``value`` move into the right-hand sides. ``lin_bound`` bounds the linear
    part of the objective (None: there is none). Returns it with the free atoms."""
    free = np.flatnonzero(~fixed)
    m = len(free)
    local = np.full(t.n, -1, dtype=np.int64)
    local[free] = np.arange(m)
    zero, le = _Rows([], [], [], []), _Rows([], [], [], [])
    eq = np.flatnonzero(t.con_sense == EQ)
    keep, rr, cc, vv, fx = _restricted(t.con_matrix, eq, local, value)
    exact = np.bincount(rr, minlength=len(keep)) == np.diff(t.con_matrix.indptr)[eq[keep]]
    # an equality of free atoms only stays exact; one with fixed atoms becomes a band of ±δ
    _add_subset(zero, rr, cc, vv, t.con_rhs[eq[keep]], exact)
    _add_band(le, rr, cc, vv, t.con_rhs[eq[keep]] - fx, ~exact, delta)
    leq = np.flatnonzero(t.con_sense != EQ)
    keep, rr, cc, vv, fx = _restricted(t.con_matrix, leq, local, value)
    le.add(rr, cc, vv, t.con_rhs[leq[keep]] - fx + delta)
    pinned = _pinned_rows(t)
    keep, rr, cc, vv, _ = _restricted(t.pot_matrix, pinned, local, value)
    ax = np.bincount(rr, weights=vv * value[free[cc]], minlength=len(keep))
    _add_band(le, rr, cc, vv, ax, np.ones(len(keep), dtype=bool), delta)
    sq = t.pot_power[hinges] == 2
    h2 = hinges[sq]
    keep, rr, cc, vv, fx = _restricted(t.pot_matrix, h2, local, value)
    le.add(rr, cc, vv, slack[sq][keep] - t.pot_constant[h2[keep]] - fx + delta)
    h1 = hinges[~sq]
    n_s = len(h1)  # (lin_bound is not None when there are any)
    if n_s:  # linear hinges keep their slacks: a·x − t ≤ −c, −t ≤ 0, and the linear part's bound
        lengths, cols, vals = gather_rows(t.pot_matrix, h1)
        rr = np.repeat(np.arange(n_s), lengths)
        lc = local[cols]
        f = lc >= 0
        fx = np.bincount(rr[~f], weights=vals[~f] * value[cols[~f]], minlength=n_s)
        k = np.arange(n_s)
        le.add(np.concatenate([rr[f], k]), np.concatenate([lc[f], m + k]),
               np.concatenate([vals[f], -np.ones(n_s)]), -t.pot_constant[h1] - fx + delta)
        le.add(k, m + k, -np.ones(n_s), np.zeros(n_s))
    if lin_bound is not None:
        qx, q_fixed = _linear_part(t, free, value)
        w1 = t.pot_weight[h1]
        cols = np.concatenate([np.flatnonzero(qx), m + np.arange(n_s)])
        vals = np.concatenate([qx[qx != 0], w1])
        le.add(np.zeros(len(cols), dtype=np.int64), cols, vals, np.array([lin_bound - q_fixed]))
    ar = np.arange(m)
    le.add(np.concatenate([ar, m + ar]), np.concatenate([ar, ar]),
           np.concatenate([-np.ones(m), np.ones(m)]), np.concatenate([np.zeros(m), np.ones(m)]))
    return _conic(zero, le, m, n_s), free


def _add_subset(rows: _Rows, rr, cc, vv, b, take: np.ndarray) -> None:
    pick = take[rr]
    renum = np.cumsum(take) - 1
    rows.add(renum[rr[pick]], cc[pick], vv[pick], b[take])


def _add_band(rows: _Rows, rr, cc, vv, center, take: np.ndarray, delta: float) -> None:
    """``center − δ ≤ a·x ≤ center + δ`` for the rows ``take`` marks."""
    pick = take[rr]
    renum = np.cumsum(take) - 1
    k = int(take.sum())
    r2 = renum[rr[pick]]
    rows.add(np.concatenate([r2, k + r2]), np.concatenate([cc[pick], cc[pick]]),
             np.concatenate([vv[pick], -vv[pick]]),
             np.concatenate([center[take] + delta, -center[take] + delta]))


def _linear_part(t: Terms, free: np.ndarray, value: np.ndarray) -> tuple[np.ndarray, float]:
    """The linear potentials' ``Σ w·a`` on the free atoms, and their value on the fixed ones."""
    rows = np.flatnonzero((t.hinge_id == LINEAR) & (t.pot_power == 1) & (t.pot_weight != 0))
    lengths, cols, vals = gather_rows(t.pot_matrix, rows)
    q = np.bincount(cols, weights=vals * np.repeat(t.pot_weight[rows], lengths), minlength=t.n)
    fixed = np.ones(t.n, dtype=bool)
    fixed[free] = False
    return q[free], float(q[fixed] @ value[fixed])


def _conic(zero: _Rows, le: _Rows, m: int, n_s: int) -> ConicProgram:
    def cat(parts, dtype=np.float64):
        return np.concatenate(parts).astype(dtype) if parts else np.zeros(0, dtype=dtype)

    r = np.concatenate([cat(zero.r, np.int64), cat(le.r, np.int64) + zero.count])
    c = np.concatenate([cat(zero.c, np.int64), cat(le.c, np.int64)])
    v = np.concatenate([cat(zero.v), cat(le.v)])
    b = np.concatenate([cat(zero.b), cat(le.b)])
    nv = m + n_s
    A = sp.csc_matrix((v, (r, c)), shape=(len(b), nv))
    indptr = np.concatenate([np.arange(m + 1), np.full(n_s, m)])  # ½‖x − r‖²: identity on the atoms
    P = sp.csc_matrix((np.ones(m), np.arange(m), indptr), shape=(nv, nv))
    q = np.concatenate([np.full(m, -REFERENCE), np.zeros(n_s)])
    return ConicProgram(P, q, A, b, zero.count, le.count)


def _linear_bound(t: Terms, res, delta: float) -> float | None:
    """``qᵀz*`` of the objective's linear part (+ its slack), or None when it has none."""
    n = t.n
    cand = np.flatnonzero(t.hinge_id >= 0)
    sel = cand[res.selected]
    lin = np.flatnonzero((t.hinge_id == LINEAR) & (t.pot_power == 1) & (t.pot_weight != 0))
    if not len(lin) and not (t.pot_power[cand] == 1).any():
        return None
    s1 = t.pot_power[sel] == 1
    x = res.z[:n]
    lengths, cols, vals = gather_rows(t.pot_matrix, lin)
    value = float(np.sum(np.repeat(t.pot_weight[lin], lengths) * vals * x[cols]))
    value += float(t.pot_weight[sel[s1]] @ res.z[n:][s1])
    return value + delta * max(1.0, abs(value))


def canonical_point(t: Terms, res, config, delta: float) -> tuple[np.ndarray | None, int, float]:
    """The canonical optimum of one block (its atoms) from the first solve's result
    ``res``, the solver iterations it took and its seconds; ``None`` when the second
    solve failed (the caller keeps the first optimum). ``delta`` is the face's slack."""
    fixed, value = face_fixed(t, res)
    x, iters, spent = _face_point(t, res, config, delta, fixed, value)
    if x is not None and fixed.any() and _violation(t, x) > FEASIBLE:
        # the fixed atoms' values (the first solve's, to its tolerance) leave a hard
        # constraint short: the face solve over every atom instead (exact, slower)
        none = np.zeros_like(fixed)
        x, more, secs = _face_point(t, res, config, delta, none, value)
        iters, spent = iters + more, spent + secs
    return x, iters, spent


def _violation(t: Terms, x: np.ndarray) -> float:
    """The largest violation of the block's hard constraints at ``x``."""
    if not t.con_rhs.shape[0]:
        return 0.0
    r = t.con_matrix @ x - t.con_rhs
    return float(np.max(np.where(t.con_sense == EQ, np.abs(r), np.maximum(r, 0.0))))


def _face_point(t: Terms, res, config, delta: float, fixed: np.ndarray,
                value: np.ndarray) -> tuple[np.ndarray | None, int, float]:
    """The second solve over the atoms not ``fixed`` (the others at ``value``)."""
    from pslc.backend.clarabel_backend import solve_conic

    n = t.n
    if fixed.all():
        return value, 0, 0.0  # the optimum is unique
    cand, H, c = t.hinges
    work = res.selected.copy()
    slack = np.zeros(len(cand))
    slack[work] = res.z[n:]
    lin_bound = _linear_bound(t, res, delta)
    iters, spent = 0, 0.0
    cfg = config.model_copy(update={"screening": False})
    for rnd in range(MAX_ROUNDS):
        cp, free = face_program(t, fixed, value, cand[work], slack[work], delta, lin_bound)
        out = solve_conic(cp, cfg)
        iters += out.iterations
        spent += out.solve_time
        if not out.status.ok:
            return None, iters, spent
        x = value.copy()
        x[free] = np.clip(out.x[:len(free)], 0.0, 1.0)
        if work.all():
            return x, iters, spent
        new = ~work & (H @ x + c > config.tol_feas)
        if not new.any():
            return x, iters, spent
        # the move activated left-out hinges (slack 0 at the first optimum): add them
        work = work | new if rnd + 2 < MAX_ROUNDS else np.ones_like(work)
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
    x, iters, spent = canonical_point(t, res, tight, SLACK * tol)
    res.iterations += iters
    res.solve_time += spent
    if x is None:
        res.canonical = -1
    else:
        res.x, res.canonical = x, 1
    return res
