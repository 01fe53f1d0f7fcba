"""Solve a ground program exactly: by independent blocks, with hinge screening, and map the result back.

Screening. Most hinges of a PSL program are inactive at the optimum (on the
paper model about 3 % are active). A block is first solved with only the hinges
active at a central starting point; then every left-out hinge is evaluated at
the solution, the violated ones (``a·x + c > tol_feas``) are added, with those
within ``NEAR`` of it, and the block is solved again, until none is violated. The result is the optimum of the full
block: a left-out hinge is zero with zero gradient there, so the KKT conditions
of the smaller program are those of the full one (its multiplier is 0).

Two things keep the rounds cheap. The first round only picks the hinges, so it is
solved to :data:`SCOUT_TOL`; the next round (to the asked tolerance) has its hinges
plus any it violates. And a block is a union of independent components: after a
round at the asked tolerance, only the components with a violated hinge are solved
again (the others are optimal already), not the whole block.
"""

from __future__ import annotations

import itertools
import time
from dataclasses import dataclass

import numpy as np

from pslc.backend.blocks import Blocks, atom_components
from pslc.backend.clarabel_backend import SolverConfig, solve_conic
from pslc.backend.conic import InverseData, Terms, activity_bounds, assemble, atom_objective
from pslc.backend.solution import Solution, Status
from pslc.ground.graph import gather_rows
from pslc.ground.program import EQ, GroundProgram

NEAR = 0.1  # when hinges are added, also add those within this of being active at the point
MAX_ROUNDS = 8  # screening rounds per block; the last gives every hinge its slack
SCOUT_TOL = 1e-4  # the first round's tolerances: it only picks the hinges of the next round

_STATUS_ORDER = [Status.OPTIMAL, Status.OPTIMAL_INACCURATE, Status.ITERATION_LIMIT, Status.TIME_LIMIT,
                 Status.NUMERICAL_ERROR, Status.UNBOUNDED, Status.INFEASIBLE]


@dataclass
class BlockResult:
    status: Status
    raw_status: str
    x: np.ndarray  # atoms of the block
    con_duals: np.ndarray  # constraint rows of the block
    lower: np.ndarray
    upper: np.ndarray
    hinge_duals: np.ndarray  # hinge candidates of the block, in row order (0 when left out)
    iterations: int  # summed over rounds
    rounds: int
    hinges_solved: int  # slacks in the last round
    solve_time: float
    canonical: int = 0  # 1: x is the canonical optimum; -1: its solve failed (x is the first optimum)
    selected: np.ndarray | None = None  # hinge candidates in the last round (bool)
    z: np.ndarray | None = None  # the last round's primal: atoms, then the selected hinges' slacks


def start_point(t: Terms) -> np.ndarray:
    """A central point of the box and the equality sums: ``rhs / Σa`` for atoms of an
    equality with positive coefficients (the uniform distribution of a categorical), else ½."""
    x0 = np.full(t.n, 0.5)
    C = t.con_matrix
    if C.shape[0]:
        total, negative = activity_bounds(C, np.zeros(C.shape[0]))  # Σ max(a, 0), Σ min(a, 0)
        ok = (t.con_sense == EQ) & (negative == 0) & (total > 0) & (t.con_rhs > 0) & (t.con_rhs <= total)
        row = np.repeat(np.arange(C.shape[0]), np.diff(C.indptr))
        use = ok[row]
        x0[C.indices[use]] = (t.con_rhs / np.where(ok, total, 1.0))[row[use]]
    return x0


def _scout_config(config: SolverConfig) -> SolverConfig:
    loose = {k: max(getattr(config, k), SCOUT_TOL) for k in ("tol_gap_abs", "tol_gap_rel", "tol_feas")}
    return config.model_copy(update=loose)


def solve_block(t: Terms, config: SolverConfig) -> BlockResult:
    """Solve one block; with ``config.screening``, through rounds over growing hinge sets;
    with ``config.canonical``, then the canonical optimum (:mod:`pslc.backend.canonical`)."""
    if config.canonical:
        from pslc.backend.canonical import solve_canonical

        return solve_canonical(t, config, solve_block)
    cand, H, c = t.hinges
    work = np.ones(len(cand), dtype=bool)
    if config.screening and len(cand):
        work = H @ start_point(t) + c > 0
    # the first round only finds the hinges the optimum needs: a loose tolerance does that
    return _screened(t, config, work, config.screening and not work.all(), 0)


def _screened(t: Terms, config: SolverConfig, work: np.ndarray, scout: bool, done: int) -> BlockResult:
    """Rounds over growing hinge sets from ``work`` (``done`` rounds spent before). After a
    round at the asked tolerance, only the components with a violated hinge are solved
    again: the others are optimal already (their left-out hinges are inactive)."""
    n = t.n
    obj = atom_objective(t)
    cand, H, c = t.hinges
    rounds, iters, spent = done, 0, 0.0
    round_config = config
    scout_config = _scout_config(config) if scout else None
    cp, grow = None, None
    while True:
        rounds += 1
        if cp is None:
            sel = cand[work]
            cp, (eq, le) = assemble(t, sel, obj, csc=True)
        res = solve_conic(cp, scout_config or round_config)
        iters += res.iterations
        spent += res.solve_time
        scouting, scout_config = scout_config is not None, None
        if not scouting and (not res.status.ok or work.all()):
            break
        grow = None
        if res.status.ok:
            ell = H @ np.clip(res.x[:n], 0.0, 1.0) + c
            violated = ~work & (ell > config.tol_feas)
            if violated.any():
                grow = ell > -NEAR  # the violated ones, and those close to active (fewer rounds)
        if grow is None and not scouting:
            break
        if spent >= config.time_limit:  # the limit holds for the block's rounds together
            res.status, res.raw_status = Status.TIME_LIMIT, "MaxTime"
            grow = None
            break
        if np.isfinite(config.time_limit):
            round_config = config.model_copy(update={"time_limit": config.time_limit - spent})
        if grow is not None and not scouting and rounds + 1 < MAX_ROUNDS:
            part = _affected(t, cand[violated])
            if not part.all():
                break  # solve those components again, below
        if grow is not None:  # else the scout's hinges again, to the asked tolerance
            work |= grow
            grow = None
            cp = None
            if rounds + 1 >= MAX_ROUNDS:
                work[:] = True  # a bounded number of solves: the last one has every hinge
    out = _result(t, res, cand, work, eq, le, sel, iters, rounds, spent)
    if grow is not None:
        out = _resolve_part(t, round_config, out, part, cand, work | grow)
    return out


def _result(t: Terms, res, cand, work, eq, le, sel, iters, rounds, spent) -> BlockResult:
    n = t.n
    z = res.z
    n_eq, n_le, h = len(eq), len(le), len(sel)
    con_duals = np.zeros(t.con_rhs.shape[0])
    con_duals[eq] = z[:n_eq]
    con_duals[le] = z[n_eq:n_eq + n_le]
    hinge_duals = np.zeros(len(cand))
    r = n_eq + n_le
    hinge_duals[work] = z[r:r + h]
    r += h + int(np.count_nonzero(t.pot_power[sel] == 1))
    return BlockResult(res.status, res.raw_status, res.x[:n], con_duals, z[r:r + n], z[r + n:r + 2 * n],
                       hinge_duals, iters, rounds, h, spent, 0, work.copy(), res.x)


def _affected(t: Terms, rows: np.ndarray) -> np.ndarray:
    """The atoms of the block's components (atoms linked as in :class:`Blocks`) that
    ``rows`` touch (``t.components`` where the blocks found them: a block is whole components)."""
    comp = t.components if t.components is not None else atom_components(t)[1]
    hit = np.zeros(int(comp.max()) + 1 if t.n else 0, dtype=bool)
    hit[comp[gather_rows(t.pot_matrix, rows)[1]]] = True
    return hit[comp]


def _resolve_part(t: Terms, config: SolverConfig, res: BlockResult, part: np.ndarray, cand: np.ndarray,
                  work: np.ndarray) -> BlockResult:
    """``res`` with the components ``part`` marks solved again, from the hinges ``work``."""
    atoms = np.flatnonzero(part)
    pots = np.flatnonzero(np.bincount(np.repeat(np.arange(t.pot_matrix.shape[0]), np.diff(t.pot_matrix.indptr)),
                                      weights=part[t.pot_matrix.indices], minlength=t.pot_matrix.shape[0]) > 0)
    cons = np.flatnonzero(np.bincount(np.repeat(np.arange(t.con_matrix.shape[0]), np.diff(t.con_matrix.indptr)),
                                      weights=part[t.con_matrix.indices], minlength=t.con_matrix.shape[0]) > 0)
    sub = Terms(len(atoms), t.pot_matrix[pots][:, atoms], t.pot_constant[pots], t.pot_power[pots],
                t.pot_weight[pots], t.hinge_id[pots], t.con_matrix[cons][:, atoms], t.con_rhs[cons],
                t.con_sense[cons], None if t.components is None else t.components[atoms])
    pos = np.searchsorted(cand, pots[t.hinge_id[pots] >= 0])  # the sub-block's hinges among cand
    if res.rounds + 1 >= MAX_ROUNDS:
        work = np.ones_like(work)
    r = _screened(sub, config, work[pos], False, res.rounds)
    n = t.n
    slack = np.zeros(len(cand))
    slack[res.selected] = res.z[n:]
    slack[pos] = 0.0
    slack[pos[r.selected]] = r.z[r.x.shape[0]:]
    selected = res.selected.copy()
    selected[pos] = r.selected
    x, lower, upper = res.x.copy(), res.lower.copy(), res.upper.copy()
    x[atoms], lower[atoms], upper[atoms] = r.x, r.lower, r.upper
    con_duals, hinge_duals = res.con_duals.copy(), res.hinge_duals.copy()
    con_duals[cons] = r.con_duals
    hinge_duals[pos] = r.hinge_duals
    status = r.status if _STATUS_ORDER.index(r.status) > _STATUS_ORDER.index(res.status) else res.status
    raw = r.raw_status if status is r.status else res.raw_status
    return BlockResult(status, raw, x, con_duals, lower, upper, hinge_duals, res.iterations + r.iterations,
                       r.rounds, int(selected.sum()), res.solve_time + r.solve_time, 0, selected,
                       np.concatenate([x, slack[selected]]))


def _solve_range(shared: tuple, bounds: tuple[int, int]) -> list[BlockResult]:
    blocks, config = shared
    return [solve_block(blocks.terms(k), config) for k in range(*bounds)]


def _solve_blocks(blocks: Blocks, config: SolverConfig) -> list[BlockResult]:
    """The blocks' results in order, solved here or by the executor (pslc.executor): forked
    workers inherit the blocks, Ray tasks read them from the object store; each task builds
    its own sub-problems, so only index ranges and results travel."""
    workers = min(config.threads, blocks.n)
    if blocks.n <= 1 or (config.executor == "local" and workers <= 1):
        return [solve_block(blocks.terms(k), config) for k in range(blocks.n)]
    from pslc.executor import Executor, run_map

    edges = np.linspace(0, blocks.n, 4 * max(workers, 1) + 1).astype(int)
    ranges = [(int(a), int(b)) for a, b in itertools.pairwise(edges) if b > a]
    ex = Executor(config.executor, workers=workers, address=config.address)
    return [r for chunk in run_map(_solve_range, ranges, (blocks, config), ex) for r in chunk]


# The solver is handed weights of this order: a program whose largest weight is outside this
# range is solved with every weight divided by the largest (the MAP state is the same; the
# objective is reported with the weights as written).
WEIGHT_RANGE = (1e-3, 1e3)


def weight_scale(weights: np.ndarray) -> float:
    """The factor the solver's weights are multiplied by (1, unless the largest is extreme)."""
    top = float(np.max(weights, initial=0.0))
    if top <= 0.0 or WEIGHT_RANGE[0] <= top <= WEIGHT_RANGE[1]:
        return 1.0
    return 1.0 / top


def solve_program(prog: GroundProgram, inv: InverseData, weights: np.ndarray,
                  config: SolverConfig | None = None) -> Solution:
    """The exact MAP state of ``prog`` with ``weights`` (one per rule, no NaN)."""
    config = config or SolverConfig()
    t0 = time.perf_counter()
    n, h = prog.n_atoms, len(inv.hinge_potentials)
    values = np.zeros(n)
    con_duals = np.zeros(prog.n_constraints)
    lower, upper = np.zeros(n), np.zeros(n)
    hinge_duals = np.zeros(h)
    stats = {"raw_status": "empty", "rounds": 0, "hinges_solved": 0, "hinge_candidates": h}
    if n == 0:
        return _invert(prog, weights, Status.EMPTY, values, con_duals, lower, upper, hinge_duals, 0,
                       time.perf_counter() - t0, 0, stats)
    mode = config.blocks
    if config.canonical:
        # the canonical layout: the components, in the order of their smallest atom's
        # canonical key, packed into solves of about block_size variables, whatever
        # ``blocks`` says (the answer is a function of the program and block_size)
        mode = "split"
    elif mode == "auto":
        # one interior-point run over many independent blocks iterates until the
        # slowest block converges and factors one large system; small separate
        # solves are faster past a few thousand variables
        mode = "split" if n + h > config.block_size * 4 else "whole"
    scale = weight_scale(weights)
    t = Terms.of(prog, weights * scale, inv)
    atom_of = con_of = None  # the canonical order's atoms and constraints, as those of prog
    if config.canonical:
        from pslc.backend.order import atom_ranks, canonical_terms

        rank = atom_ranks(prog)
        t, _, con_of = canonical_terms(t, rank)  # hinge_id travels with its row
        atom_of = np.argsort(rank)
        del rank
    blocks = Blocks(t, config.block_size if mode == "split" else None)
    worst, iters = Status.OPTIMAL, 0
    raw = "Solved"
    for k, res in enumerate(_solve_blocks(blocks, config)):
        atoms, cons = blocks.group_atoms(k), blocks.group_constraints(k)
        if atom_of is not None:
            atoms, cons = atom_of[atoms], con_of[cons]
        values[atoms] = res.x
        lower[atoms], upper[atoms] = res.lower, res.upper
        con_duals[cons] = res.con_duals
        hid = t.hinge_id[blocks.group_potentials(k)]
        hinge_duals[hid[hid >= 0]] = res.hinge_duals
        iters = max(iters, res.iterations)
        stats["rounds"] = max(stats["rounds"], res.rounds)
        stats["hinges_solved"] += res.hinges_solved
        stats["canonical_failed"] = stats.get("canonical_failed", 0) + (res.canonical < 0)
        if _STATUS_ORDER.index(res.status) > _STATUS_ORDER.index(worst):
            worst, raw = res.status, res.raw_status
    stats["raw_status"] = raw
    n_components = blocks.n_components
    del blocks, t, res  # before the objective's temporaries
    if scale != 1.0:  # the multipliers of the problem as written
        for duals in (con_duals, lower, upper, hinge_duals):
            duals /= scale
    return _invert(prog, weights, worst, values, con_duals, lower, upper, hinge_duals, iters,
                   time.perf_counter() - t0, n_components, stats)


def _invert(prog: GroundProgram, weights: np.ndarray, status: Status, x: np.ndarray, con_duals: np.ndarray,
            lower: np.ndarray, upper: np.ndarray, hinge_duals: np.ndarray, iterations: int, seconds: float,
            n_blocks: int, stats: dict) -> Solution:
    x = np.clip(x, 0.0, 1.0) if status.ok else x
    d = prog.potential_values(x) if prog.n_potentials else np.zeros(0)
    obj = prog.objective_of(d, weights) if prog.n_potentials else 0.0
    return Solution(status, prog, x, obj, weights, d, con_duals, lower, upper, hinge_duals,
                    iterations, seconds, n_blocks, stats)
