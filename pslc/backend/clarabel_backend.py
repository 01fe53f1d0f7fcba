"""Clarabel: an interior-point solver for the conic program (exact MAP).

Clarabel is imported only when a program is solved.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from pslc.backend.conic import ConicProgram
from pslc.backend.solution import Status


class SolverConfig(BaseModel):
    """Solver settings (Clarabel's names where they exist)."""

    model_config = ConfigDict(extra="forbid")

    tol_gap_abs: float = Field(1e-8, gt=0)
    tol_gap_rel: float = Field(1e-8, gt=0)
    tol_feas: float = Field(1e-8, gt=0)
    max_iter: int = Field(200, ge=1)
    time_limit: float = Field(float("inf"), gt=0)
    blocks: str = Field("auto", pattern="^(auto|whole|split)$",
                        description="solve independent blocks separately (split), all at once (whole), "
                                    "or choose by size (auto)")
    threads: int = Field(default_factory=lambda: min(2, os.cpu_count() or 1), ge=1,
                         description="worker processes for independent blocks")
    executor: str = Field("local", pattern="^(local|ray)$",
                          description="where independent blocks are solved: forked local processes or Ray")
    address: str | None = Field(None, description="the Ray cluster (None: RAY_ADDRESS or a new local one)")
    block_size: int = Field(6000, ge=1, description="merge independent blocks into solves of about "
                                                    "this many variables")
    iterative_refinement: bool = Field(
        False, description="Clarabel's iterative refinement of each KKT solve; off is about a third "
                           "faster on PSL programs and still meets the tolerances (checked in tests)")
    screening: bool = Field(
        True, description="solve each block with the hinges that can be active at a central point, then "
                          "add any left-out hinge the solution violates and solve again (exact)")
    canonical: bool = Field(
        True, description="return the canonical optimum (the optimal point nearest ½, by a second solve "
                          "over the optimal face), of the program in a canonical order and block "
                          "layout (``blocks`` unused), so the answer does not depend on row order or blocks")
    accept_inaccurate: bool = Field(
        False, description="take an optimal_inaccurate answer as a result (else PSL510); an answer that "
                           "violates a hard constraint is refused either way (PSL511)")
    verbose: bool = False


REQUIRED_MODULES = ("clarabel",)

STATUS_MAP = {
    "Solved": Status.OPTIMAL,
    "AlmostSolved": Status.OPTIMAL_INACCURATE,
    "PrimalInfeasible": Status.INFEASIBLE,
    "AlmostPrimalInfeasible": Status.INFEASIBLE,
    "DualInfeasible": Status.UNBOUNDED,
    "AlmostDualInfeasible": Status.UNBOUNDED,
    "MaxIterations": Status.ITERATION_LIMIT,
    "MaxTime": Status.TIME_LIMIT,
    "NumericalError": Status.NUMERICAL_ERROR,
    "InsufficientProgress": Status.OPTIMAL_INACCURATE,
}


@dataclass
class RawResult:
    status: Status
    x: np.ndarray  # primal z = [atoms, slacks]
    z: np.ndarray  # duals of A z + s = b
    iterations: int
    solve_time: float
    raw_status: str


class _Csc:
    """A CSC matrix as Clarabel's wrapper reads it (the attributes it asks for), with lists."""

    __slots__ = ("data", "has_canonical_format", "indices", "indptr", "shape")

    def __init__(self, m):
        self.data, self.indices, self.indptr = m.data.tolist(), m.indices.tolist(), m.indptr.tolist()
        self.shape, self.has_canonical_format = m.shape, m.has_canonical_format


def solve_conic(cp: ConicProgram, config: SolverConfig | None = None) -> RawResult:
    """Solve one conic program with Clarabel."""
    import clarabel

    config = config or SolverConfig()
    settings = clarabel.DefaultSettings()
    settings.verbose = config.verbose
    settings.tol_gap_abs = config.tol_gap_abs
    settings.tol_gap_rel = config.tol_gap_rel
    settings.tol_feas = config.tol_feas
    settings.max_iter = config.max_iter
    settings.iterative_refinement_enable = config.iterative_refinement
    if np.isfinite(config.time_limit):
        settings.time_limit = config.time_limit
    cones = []
    if cp.n_zero:
        cones.append(clarabel.ZeroConeT(cp.n_zero))
    if cp.n_nonneg:
        cones.append(clarabel.NonnegativeConeT(cp.n_nonneg))
    t0 = time.perf_counter()
    A = cp.A if cp.A.format == "csc" else cp.A.tocsc()
    # Python lists: Clarabel's wrapper reads its inputs as sequences, element by element,
    # and a list's floats are read without making a numpy scalar of each (the same values)
    solver = clarabel.DefaultSolver(_Csc(cp.P), cp.q.tolist(), _Csc(A), cp.b.tolist(), cones, settings)
    sol = solver.solve()
    raw = str(sol.status)
    status = STATUS_MAP.get(raw.split(".")[-1], Status.NUMERICAL_ERROR)
    xs, zs = sol.x, sol.z  # lists (each read builds one): fromiter skips asarray's type discovery
    x = np.fromiter(xs, dtype=np.float64, count=len(xs))
    z = np.fromiter(zs, dtype=np.float64, count=len(zs))
    return RawResult(status, x, z, int(sol.iterations),
                     time.perf_counter() - t0, raw)
