"""Solve a lowered program, whole or as independent blocks, and map the result back."""

from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp

from pslc.backend.clarabel_backend import RawResult, SolverConfig, solve_conic
from pslc.backend.conic import ConicProgram, InverseData
from pslc.backend.solution import Solution, Status
from pslc.ground.program import GroundProgram

_STATUS_ORDER = [Status.OPTIMAL, Status.OPTIMAL_INACCURATE, Status.ITERATION_LIMIT, Status.TIME_LIMIT,
                 Status.NUMERICAL_ERROR, Status.UNBOUNDED, Status.INFEASIBLE]


def column_components(cp: ConicProgram) -> tuple[int, np.ndarray]:
    """Connected components of the conic variables (linked through rows of A or P)."""
    from scipy.sparse.csgraph import connected_components

    A = cp.A.tocsr()
    pattern = sp.csr_matrix((np.ones_like(A.data), A.indices, A.indptr), shape=A.shape)
    adj = (pattern.T @ pattern)
    if cp.P.nnz:
        Pp = cp.P.copy()
        Pp.data = np.ones_like(Pp.data)
        adj = adj + Pp + Pp.T
    return connected_components(adj, directed=False)


def _take(mat: sp.csr_matrix, rows: np.ndarray, newcol: np.ndarray, ncols: int) -> sp.csc_matrix:
    """Rows of a CSR matrix with columns relabelled (all columns of these rows are in the group)."""
    starts, ends = mat.indptr[rows], mat.indptr[rows + 1]
    counts = ends - starts
    idx = np.repeat(starts - np.concatenate([[0], np.cumsum(counts)[:-1]]), counts) + np.arange(counts.sum())
    indptr = np.concatenate([[0], np.cumsum(counts)])
    return sp.csr_matrix((mat.data[idx], newcol[mat.indices[idx]], indptr), shape=(len(rows), ncols)).tocsc()


def _groups(comp: np.ndarray, n_comp: int, target: int) -> np.ndarray:
    """Merge components into groups of about ``target`` columns (fewer, larger solves)."""
    sizes = np.bincount(comp, minlength=n_comp)
    group_of = np.empty(n_comp, dtype=np.int64)
    g, acc = 0, 0
    for k in range(n_comp):
        if acc and acc + sizes[k] > target:
            g, acc = g + 1, 0
        group_of[k] = g
        acc += sizes[k]
    return group_of


def _subproblems(cp: ConicProgram, target: int):
    n_comp, comp = column_components(cp)
    grp_of = _groups(comp, n_comp, target)
    col_grp = grp_of[comp]
    n_grp = int(col_grp.max()) + 1 if len(col_grp) else 0
    A = cp.A.tocsr()
    P = cp.P.tocsr()
    row_grp = col_grp[A.indices[A.indptr[:-1]]]
    order_cols = np.argsort(col_grp, kind="stable")
    col_bounds = np.searchsorted(col_grp[order_cols], np.arange(n_grp + 1))
    newcol = np.empty(cp.n_vars, dtype=np.int64)
    for k in range(n_grp):
        cols = order_cols[col_bounds[k]:col_bounds[k + 1]]
        newcol[cols] = np.arange(len(cols))
    order_rows = np.argsort(row_grp, kind="stable")  # keeps zero-cone rows first within a group
    row_bounds = np.searchsorted(row_grp[order_rows], np.arange(n_grp + 1))
    out = []
    for k in range(n_grp):
        cols = order_cols[col_bounds[k]:col_bounds[k + 1]]
        rows = order_rows[row_bounds[k]:row_bounds[k + 1]]
        n_zero = int(np.sum(rows < cp.n_zero))
        sub = ConicProgram(sp.triu(_take(P, cols, newcol, len(cols)), format="csc"), cp.q[cols],
                           _take(A, rows, newcol, len(cols)), cp.b[rows], n_zero, len(rows) - n_zero)
        out.append((cols, rows, sub))
    return out, n_comp


_SHARED: dict = {}


def _solve_range(bounds: tuple[int, int]) -> list[RawResult]:
    parts, config = _SHARED["parts"], _SHARED["config"]
    return [solve_conic(parts[k][2], config) for k in range(*bounds)]


def _solve_split(cp: ConicProgram, config: SolverConfig) -> tuple[RawResult, int]:
    t0 = time.perf_counter()
    parts, n_comp = _subproblems(cp, config.block_size)
    x = np.zeros(cp.n_vars)
    z = np.zeros(cp.A.shape[0])
    workers = min(config.threads, len(parts))
    if workers > 1:
        import multiprocessing as mp

        # the forked workers inherit the sub-problems; only index ranges and results travel
        _SHARED.update(parts=parts, config=config)
        edges = np.linspace(0, len(parts), 4 * workers + 1).astype(int)
        ranges = [(int(a), int(b)) for a, b in zip(edges[:-1], edges[1:]) if b > a]
        try:
            with mp.get_context("fork").Pool(workers) as pool:
                results = [r for chunk in pool.map(_solve_range, ranges) for r in chunk]
        finally:
            _SHARED.clear()
    else:
        results = [solve_conic(sub, config) for _, _, sub in parts]
    iters, worst = 0, Status.OPTIMAL
    for (cols, rows, _), res in zip(parts, results):
        x[cols] = res.x
        z[rows] = res.z
        iters = max(iters, res.iterations)
        if _STATUS_ORDER.index(res.status) > _STATUS_ORDER.index(worst):
            worst = res.status
    return RawResult(worst, x, z, iters, time.perf_counter() - t0, worst.value), n_comp


def solve_lowered(prog: GroundProgram, cp: ConicProgram, inv: InverseData, weights: np.ndarray,
                  config: SolverConfig | None = None) -> Solution:
    config = config or SolverConfig()
    n = prog.n_atoms
    if cp.n_vars == 0:
        return _invert(prog, inv, weights, RawResult(Status.EMPTY, np.zeros(0), np.zeros(cp.A.shape[0]), 0, 0.0,
                                                     "empty"), 0)
    mode = config.blocks
    if mode == "auto":
        # one interior-point run over many independent blocks iterates until the
        # slowest block converges and factors one large system; small separate
        # solves are faster past a few thousand variables
        mode = "split" if cp.n_vars > config.block_size * 4 else "whole"
    if mode == "split":
        res, n_blocks = _solve_split(cp, config)
    else:
        res, n_blocks = solve_conic(cp, config), 1
    del n
    return _invert(prog, inv, weights, res, n_blocks)


def _invert(prog: GroundProgram, inv: InverseData, weights: np.ndarray, res: RawResult, n_blocks: int) -> Solution:
    n = prog.n_atoms
    x = np.clip(res.x[:n], 0.0, 1.0) if res.status.ok else res.x[:n]
    d = np.zeros(prog.n_potentials)
    if prog.n_potentials:
        lin = prog.pot_matrix @ x + prog.pot_constant
        d = np.where(prog.pot_hinge, np.maximum(lin, 0.0), lin)
    w = weights[prog.pot_rule]
    obj = float(np.sum(w * np.where(prog.pot_power == 2, d * d, d))) if prog.n_potentials else 0.0
    z = res.z
    n_eq, n_le = len(inv.eq_constraints), len(inv.le_constraints)
    h = len(inv.hinge_potentials)
    con_duals = np.zeros(prog.n_constraints)
    if len(z):
        con_duals[inv.eq_constraints] = z[:n_eq]
        con_duals[inv.le_constraints] = z[n_eq:n_eq + n_le]
        hinge_duals = z[inv.row_hinge:inv.row_hinge + h]
        lower = z[inv.row_lower:inv.row_lower + n]
        upper = z[inv.row_upper:inv.row_upper + n]
    else:
        hinge_duals = np.zeros(h)
        lower = upper = np.zeros(n)
    return Solution(res.status, prog, x, obj, weights, d, con_duals, lower, upper, hinge_duals,
                    res.iterations, res.solve_time, n_blocks, {"raw_status": res.raw_status})
