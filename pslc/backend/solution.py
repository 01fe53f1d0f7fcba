"""Solver results mapped back to the ground program."""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

import numpy as np

from pslc.ground.program import GroundProgram


class Status(str, enum.Enum):
    """A closed set of outcomes (Clarabel's statuses map onto it)."""

    OPTIMAL = "optimal"
    OPTIMAL_INACCURATE = "optimal_inaccurate"
    INFEASIBLE = "infeasible"
    UNBOUNDED = "unbounded"
    ITERATION_LIMIT = "iteration_limit"
    TIME_LIMIT = "time_limit"
    NUMERICAL_ERROR = "numerical_error"
    EMPTY = "empty"  # nothing to solve: no free atoms

    @property
    def ok(self) -> bool:
        return self in (Status.OPTIMAL, Status.OPTIMAL_INACCURATE, Status.EMPTY)


@dataclass
class Solution:
    """MAP state of a ground program.

    Attributes:
        values: float64 [n_atoms], aligned with ``program.atoms``.
        objective: Σ w·φ^p with the weights used (as the reference reports it).
        distances: φ (distance to satisfaction) per potential row.
        constraint_duals: multiplier per hard-constraint row (≥ 0 for ``<=``).
        lower_duals / upper_duals: multipliers of ``x ≥ 0`` and ``x ≤ 1``.
        hinge_duals: multipliers of ``t ≥ a·x + c`` per hinge potential (aligned
            with ``InverseData.hinge_potentials``).
    """

    status: Status
    program: GroundProgram
    values: np.ndarray
    objective: float
    weights: np.ndarray
    distances: np.ndarray
    constraint_duals: np.ndarray
    lower_duals: np.ndarray
    upper_duals: np.ndarray
    hinge_duals: np.ndarray
    iterations: int = 0
    solve_time: float = 0.0
    blocks: int = 1
    stats: dict = field(default_factory=dict)

    @property
    def max_constraint_violation(self) -> float:
        v = self.program.constraint_violation(self.values)
        return float(v.max()) if v.size else 0.0

    def rule_distances(self) -> np.ndarray:
        """Σ φ per rule (unweighted, before the power)."""
        prog = self.program
        return np.bincount(prog.pot_rule, weights=self.distances, minlength=len(prog.model.rules))

    def rule_objective(self) -> np.ndarray:
        """Each rule's share of the objective, Σ w·φ^p."""
        prog = self.program
        d = self.distances
        v = self.weights[prog.pot_rule] * np.where(prog.pot_power == 2, d * d, d)
        return np.bincount(prog.pot_rule, weights=v, minlength=len(prog.model.rules))

    def value_of(self, predicate: str, *args: str) -> float:
        """The value of one target atom, by predicate name and constants."""
        prog = self.program
        db = prog.database
        ids = [db.constant_id(a) for a in args]
        sl = prog.atoms.block(predicate)
        k = prog.atoms.names.index(predicate.upper())
        rows = prog.atoms.args[k]
        if None not in ids and len(rows):
            hit = np.flatnonzero((rows == np.asarray(ids)).all(axis=1))
            if len(hit):
                return float(self.values[sl.start + hit[0]])
        raise KeyError(f"{predicate}({', '.join(args)}) is not a target atom")

    def iter_atoms(self):
        """Yield (predicate name, constants tuple, value) for every target atom."""
        prog = self.program
        consts = prog.database.constants
        for k, name in enumerate(prog.atoms.names):
            off = int(prog.atoms.offsets[k])
            for i, row in enumerate(prog.atoms.args[k]):
                yield name, tuple(consts[j] for j in row), float(self.values[off + i])


def prediction_texts(sol: Solution) -> dict[str, str]:
    """``{predicate: TSV text}`` of the target atoms' values (arguments, then the value with
    six decimals), one per target predicate that has atoms: what ``pslc infer`` writes."""
    prog = sol.program
    consts = prog.database.constants
    rank = prog.database.rank()
    out: dict[str, str] = {}
    for k, name in enumerate(prog.atoms.names):
        args = prog.atoms.args[k]
        if not len(args):
            continue
        off = int(prog.atoms.offsets[k])
        vals = sol.values[off:off + len(args)]
        # rows in the constants' string order: the file does not depend on the input rows' order
        r = rank[args] if args.ndim == 2 else np.zeros((len(args), 0), dtype=np.int64)
        order = np.lexsort(r.T[::-1]) if r.shape[1] else np.arange(len(args))
        # column by column (one C-level map each), not a Python loop over rows
        get = consts.__getitem__
        cols = [list(map(get, args[order, j].tolist())) for j in range(args.shape[1] if args.ndim == 2 else 0)]
        cols.append(list(map("{:.6f}".format, vals[order].tolist())))
        out[name] = "\n".join(map("\t".join, zip(*cols))) + "\n"
    return out
