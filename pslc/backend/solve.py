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
    """Connected components of the conic variables, linked through rows of A or entries of P.

    Each row links its columns to its first column (a star), so the graph has one
    edge per nonzero; forming AᵀA instead would cost far more memory than the program.
    """
    from scipy.sparse.csgraph import connected_components

    A = cp.A if cp.A.format == "csr" else cp.A.tocsr()
    n_cols = A.shape[1]
    lengths = np.diff(A.indptr)
    first = A.indices[A.indptr[:-1][lengths > 0]]
    src = np.repeat(first, lengths[lengths > 0])
    P = sp.coo_matrix(cp.P)
    off = P.row != P.col
    src = np.concatenate([src, P.row[off].astype(src.dtype)])
    dst = np.concatenate([A.indices, P.col[off].astype(A.indices.dtype)])
    graph = sp.csr_matrix((np.ones(len(src), dtype=np.int8), (src, dst)), shape=(n_cols, n_cols))
    return connected_components(graph, directed=False)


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
    # consecutive components fill a group until it would exceed the target
    group_of = np.empty(n_comp, dtype=np.int64)
    g, acc = 0, 0
    for k in range(n_comp):
        if acc and acc + sizes[k] > target:
            g, acc = g + 1, 0
        group_of[k] = g
        acc += sizes[k]
    return group_of


class Partition:
    """The program cut into independent groups; sub-problems are built on demand."""

    def __init__(self, cp: ConicProgram, target: int):
        self.cp = cp
        self.n_components, comp = column_components(cp)
        col_grp = _groups(comp, self.n_components, target)[comp]
        self.n = int(col_grp.max()) + 1 if len(col_grp) else 0
        self.A = cp.A if cp.A.format == "csr" else cp.A.tocsr()
        self.P = cp.P.tocsr()
        row_grp = col_grp[self.A.indices[self.A.indptr[:-1]]]
        self.order_cols = np.argsort(col_grp, kind="stable")
        self.col_bounds = np.searchsorted(col_grp[self.order_cols], np.arange(self.n + 1))
        # position of every column inside its group
        self.newcol = np.empty(cp.n_vars, dtype=np.int32)
        self.newcol[self.order_cols] = np.arange(cp.n_vars) - np.repeat(
            self.col_bounds[:-1], np.diff(self.col_bounds))
        self.order_rows = np.argsort(row_grp, kind="stable")  # zero-cone rows stay first in a group
        self.row_bounds = np.searchsorted(row_grp[self.order_rows], np.arange(self.n + 1))

    def columns(self, k: int) -> np.ndarray:
        return self.order_cols[self.col_bounds[k]:self.col_bounds[k + 1]]

    def rows(self, k: int) -> np.ndarray:
        return self.order_rows[self.row_bounds[k]:self.row_bounds[k + 1]]

    def sub(self, k: int) -> ConicProgram:
        cols, rows = self.columns(k), self.rows(k)
        n_zero = int(np.sum(rows < self.cp.n_zero))
        return ConicProgram(sp.triu(_take(self.P, cols, self.newcol, len(cols)), format="csc"), self.cp.q[cols],
                            _take(self.A, rows, self.newcol, len(cols)), self.cp.b[rows], n_zero,
                            len(rows) - n_zero)


_SHARED: dict = {}


def _solve_range(bounds: tuple[int, int]) -> list[RawResult]:
    part, config = _SHARED["part"], _SHARED["config"]
    return [solve_conic(part.sub(k), config) for k in range(*bounds)]


def _solve_split(cp: ConicProgram, config: SolverConfig) -> tuple[RawResult, int]:
    t0 = time.perf_counter()
    part = Partition(cp, config.block_size)
    x = np.zeros(cp.n_vars)
    z = np.zeros(cp.A.shape[0])
    workers = min(config.threads, part.n)
    if workers > 1:
        import multiprocessing as mp

        # forked workers inherit the partition and build their own sub-problems;
        # only index ranges and results travel
        _SHARED.update(part=part, config=config)
        edges = np.linspace(0, part.n, 4 * workers + 1).astype(int)
        ranges = [(int(a), int(b)) for a, b in zip(edges[:-1], edges[1:]) if b > a]
        try:
            with mp.get_context("fork").Pool(workers) as pool:
                results = [r for chunk in pool.map(_solve_range, ranges) for r in chunk]
        finally:
            _SHARED.clear()
    else:
        results = (solve_conic(part.sub(k), config) for k in range(part.n))
    iters, worst = 0, Status.OPTIMAL
    for k, res in enumerate(results):
        x[part.columns(k)] = res.x
        z[part.rows(k)] = res.z
        iters = max(iters, res.iterations)
        if _STATUS_ORDER.index(res.status) > _STATUS_ORDER.index(worst):
            worst = res.status
    return RawResult(worst, x, z, iters, time.perf_counter() - t0, worst.value), part.n_components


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
