"""The ground program: arrays only, with provenance back to rules and constants.

Free atoms (the targets) are the variables ``x[0..n)``. Observed atoms are
folded into constants while grounding, as the reference does for ADMM.

* Potentials (weighted ground rules): row ``i`` is ``w[rule[i]] * phi(a_i . x + c_i)``
  with ``phi = max(0, .)`` for hinges (or the identity for single-literal
  linear terms) raised to ``power[i]``; ``a`` is the CSR matrix ``pot_matrix``.
* Constraints (hard ground rules): ``con_matrix @ x  (== | <=)  con_rhs``.
* Provenance: every row has ``rule`` and ``binding`` (a row of
  ``bindings[rule]``, the constant ids of the rule's variables).

Weights are a separate vector indexed by rule, so a new weight vector never
needs regrounding.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from pslc.data.database import ObjectDatabase
from pslc.model import ir

EQ, LE = 0, 1  # constraint senses


@dataclass
class AtomTable:
    """The free atoms: for predicate ``name``, rows ``args`` get variables
    ``offset .. offset + len(args)``."""

    names: list[str]
    args: list[np.ndarray]
    offsets: np.ndarray  # int64 [n_predicates + 1]
    truth: np.ndarray | None = None  # float64 [n] truth value (NaN when unlabelled)
    initial: np.ndarray | None = None  # float64 [n] initial value from targets (NaN when none)

    @property
    def n(self) -> int:
        return int(self.offsets[-1])

    def locate(self, var: int) -> tuple[str, np.ndarray]:
        k = int(np.searchsorted(self.offsets, var, side="right") - 1)
        return self.names[k], self.args[k][var - self.offsets[k]]

    def block(self, name: str) -> slice:
        k = self.names.index(name.upper())
        return slice(int(self.offsets[k]), int(self.offsets[k + 1]))


@dataclass
class GroundProgram:
    model: ir.Model
    database: ObjectDatabase
    atoms: AtomTable
    # weighted potentials
    pot_matrix: sp.csr_matrix
    pot_constant: np.ndarray  # float64 [m]
    pot_rule: np.ndarray  # int32 [m]
    pot_power: np.ndarray  # int8 [m]: 1 or 2
    pot_hinge: np.ndarray  # bool [m]: max(0, .) applied
    pot_binding: np.ndarray  # int64 [m]: row of bindings[rule]
    # hard constraints
    con_matrix: sp.csr_matrix
    con_rhs: np.ndarray
    con_sense: np.ndarray  # int8: EQ or LE
    con_rule: np.ndarray
    con_binding: np.ndarray
    # provenance
    bindings: list[np.ndarray]  # per rule: int32 [n_groundings, n_vars]
    weights: np.ndarray  # float64 [n_rules] (NaN for hard rules)
    timings: dict = field(default_factory=dict)
    # per rule: ground rules as the reference counts them, and what pslc dropped that it keeps
    reference_counts: np.ndarray | None = None  # int64 [n_rules]
    dropped: dict = field(default_factory=dict)  # name -> int64 [n_rules]

    @property
    def n_atoms(self) -> int:
        return self.atoms.n

    @property
    def n_potentials(self) -> int:
        return int(self.pot_constant.shape[0])

    @property
    def n_constraints(self) -> int:
        return int(self.con_rhs.shape[0])

    def ground_counts(self) -> np.ndarray:
        """Ground rules per rule, as the reference counts them: tautologies and true
        constant comparisons included, a weighted arithmetic ``=`` as one ground rule per
        side it keeps (see docs/inference.md, "Counting ground rules")."""
        if self.reference_counts is not None:
            return self.reference_counts.astype(np.int64, copy=True)
        return self.row_counts()

    def row_counts(self) -> np.ndarray:
        """Rows of the program per rule: potentials plus constraints (pslc's own count)."""
        n = len(self.model.rules)
        return (np.bincount(self.pot_rule, minlength=n) + np.bincount(self.con_rule, minlength=n)).astype(np.int64)

    def count_report(self) -> dict:
        """Ground-rule counts for ``summary.json``: the reference's count, and pslc's own figures
        beside it (per rule and in total)."""
        n = len(self.model.rules)
        ref = self.ground_counts()
        pots = np.bincount(self.pot_rule, minlength=n)
        cons = np.bincount(self.con_rule, minlength=n)
        zero = np.zeros(n, np.int64)
        taut = self.dropped.get("tautologies", zero)
        true = self.dropped.get("constants_true", zero)
        per_rule = [{"ground_rules": int(ref[i]), "potentials": int(pots[i]), "constraints": int(cons[i]),
                     "tautologies_dropped": int(taut[i]), "true_constants_dropped": int(true[i])}
                    for i in range(n)]
        total = {"potentials": self.n_potentials, "constraints": self.n_constraints,
                 "tautologies_dropped": int(taut.sum()), "true_constants_dropped": int(true.sum())}
        return {"ground_rules": int(ref.sum()), "per_rule": per_rule, "pslc": total}

    def constant_rows(self) -> tuple[np.ndarray, np.ndarray]:
        """Potential rows and constraint rows without atoms (constant comparisons)."""
        return (np.flatnonzero(np.diff(self.pot_matrix.indptr) == 0),
                np.flatnonzero(np.diff(self.con_matrix.indptr) == 0))

    def with_weights(self, weights) -> GroundProgram:
        """The same program with another weight vector (one entry per rule)."""
        w = np.asarray(weights, dtype=np.float64)
        if w.shape != self.weights.shape:
            raise ValueError(f"expected {self.weights.shape[0]} weights, got {w.shape}")
        hard = np.isnan(self.weights)
        w = np.where(hard, np.nan, w)
        from dataclasses import replace

        return replace(self, weights=w)

    # -- evaluation -----------------------------------------------------------------
    def potential_values(self, x: np.ndarray) -> np.ndarray:
        """Distance to satisfaction of every potential row, ``phi(a.x + c)`` (before the power)."""
        lin = self.pot_matrix @ x
        lin += self.pot_constant
        np.maximum(lin, 0.0, out=lin, where=self.pot_hinge)
        return lin

    def objective(self, x: np.ndarray, weights: np.ndarray | None = None) -> float:
        """Σ w·φ^p with the weights as written (the reference's reported objective)."""
        return self.objective_of(self.potential_values(x), weights)

    def objective_of(self, distances: np.ndarray, weights: np.ndarray | None = None) -> float:
        """Σ w·φ^p from the distances φ of every potential row (summed per rule, then weighted).

        The sums are exact (``math.fsum``, then rounded once), so the objective has the same
        bits whatever the order of the rows: the canonical optimum's values are bit-identical
        under any row order, and so is the objective ``summary.json`` reports."""
        import itertools
        import math

        w = np.nan_to_num(self.weights if weights is None else weights)
        v = distances.copy()
        np.multiply(v, distances, out=v, where=self.pot_power == 2)
        rule = np.asarray(self.pot_rule)
        if len(rule) > 1 and (np.diff(rule) < 0).any():
            order = np.argsort(rule, kind="stable")
            rule, v = rule[order], v[order]
        bounds = np.searchsorted(rule, np.arange(len(w) + 1))
        per_rule = [math.fsum(v[a:b].tolist()) if b > a else 0.0 for a, b in itertools.pairwise(bounds)]
        terms = w * np.asarray(per_rule, dtype=float)
        return math.fsum(terms.tolist()) if np.isfinite(terms).all() else float(terms.sum())

    def rule_incompatibility(self, x: np.ndarray) -> np.ndarray:
        """Σ φ^p per rule (unweighted), the quantity weight learning uses."""
        d = self.potential_values(x)
        np.multiply(d, d, out=d, where=self.pot_power == 2)
        return np.bincount(self.pot_rule, weights=d, minlength=len(self.model.rules))

    def constraint_violation(self, x: np.ndarray) -> np.ndarray:
        """Per constraint row: |lhs - rhs| for equalities, max(0, lhs - rhs) for ``<=``."""
        lhs = self.con_matrix @ x
        r = lhs - self.con_rhs
        return np.where(self.con_sense == EQ, np.abs(r), np.maximum(r, 0.0))

    def binding_constants(self, rule: int, row: int) -> dict[str, str]:
        names = self.model.rules[rule].variables
        ids = self.bindings[rule][row]
        return {n: self.database.constants[int(i)] for n, i in zip(names, ids) if i >= 0}

    def blocks(self) -> tuple[int, np.ndarray]:
        """Connected components of free atoms linked by potentials or constraints."""
        from pslc.ground.graph import components, star_edges

        def edges():
            for mat in (self.pot_matrix, self.con_matrix):
                yield from star_edges(mat, np.flatnonzero(np.diff(mat.indptr) > 1))

        return components(self.n_atoms, edges=edges())
