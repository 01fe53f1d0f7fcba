"""What every learner shares: one compiled program, its truth, and MAP solves that
only change the weight vector.

A :class:`LearningProblem` never grounds: it takes a :class:`~pslc.pipeline.Compiled`
program and solves it for new weights, warm-started (:mod:`pslc.learn.mapsolve`) or
exactly with Clarabel (:meth:`Compiled.with_weights`), counting the solves.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from pslc.diagnostics import Diagnostic, Severity
from pslc.errors import DataError, SolverError
from pslc.learn.config import LearnConfig
from pslc.learn.mapsolve import FastMap, Structure

# tolerances that decide the active set at a MAP state
ACTIVE_TOL = 1e-7


@dataclass
class SolveStats:
    map_solves: int = 0
    latent_solves: int = 0
    newton_iterations: int = 0
    clarabel_solves: int = 0
    seconds: float = 0.0
    unconverged: int = 0

    def as_dict(self) -> dict:
        return dict(self.__dict__)


@dataclass
class LearningProblem:
    """A compiled program prepared for weight learning.

    Attributes:
        compiled: the program (grounded once; learners only change weights).
        truth: float64 ``[n_atoms]``, NaN where a target has no truth (latent).
        labelled: bool mask of targets with truth.
        learnable: bool ``[n_rules]``: weighted rules (hard rules keep NaN).
        counts: ground rules per rule.
        fast: the warm-started solver, or ``None`` (then Clarabel).
        notes: warnings found while preparing (latent targets, truth outside constraints).
    """

    compiled: object
    config: LearnConfig
    truth: np.ndarray = field(init=False)
    labelled: np.ndarray = field(init=False)
    learnable: np.ndarray = field(init=False)
    counts: np.ndarray = field(init=False)
    fast: FastMap | None = field(init=False, default=None)
    fast_reason: str = field(init=False, default="")
    notes: list = field(init=False, default_factory=list)
    stats: SolveStats = field(init=False, default_factory=SolveStats)

    def __post_init__(self) -> None:
        prog = self.compiled.program
        model = prog.model
        n = prog.n_atoms
        src = model.source
        if n == 0:
            used = sorted({p.name for p in model.predicates})
            raise DataError(Diagnostic(
                "PSL701", "nothing to learn from: the data gives no target atoms for the model's "
                f"predicates ({', '.join(used)})", path=src.name,
                help="weight learning needs an open predicate with targets (`<pred>_targets.tsv`) "
                     "and their truth (`<pred>_truth.tsv`)"))
        truth = prog.atoms.truth if prog.atoms.truth is not None else np.full(n, np.nan)
        self.truth = np.asarray(truth, dtype=np.float64)
        self.labelled = np.isfinite(self.truth)
        if not self.labelled.any():
            names = ", ".join(nm for nm, a in zip(prog.atoms.names, prog.atoms.args) if len(a))
            raise DataError(Diagnostic(
                "PSL702", f"no target atom has a truth value (targets of {names})",
                help="give the truth of the targets (`<pred>_truth.tsv`, or `truth` in the config's "
                     "learn split); learning fits the weights to it"))
        bad = self.labelled & ((self.truth < 0) | (self.truth > 1))
        if bad.any():
            raise DataError(Diagnostic(
                "PSL703", f"{int(bad.sum())} truth values lie outside [0, 1]",
                help="soft truth values must be in [0, 1]"))
        w = self.compiled.weights
        self.learnable = ~np.isnan(w)
        self.counts = prog.ground_counts()
        # one parameter per weight token: rules split from one written rule share it
        keys: dict[int, int] = {}
        self.param_of_rule = np.full(len(w), -1, dtype=np.int64)
        for i, r in enumerate(model.rules):
            if not self.learnable[i]:
                continue
            key = r.split_of if getattr(r, "split_of", None) is not None else -(i + 1)
            self.param_of_rule[i] = keys.setdefault(key, len(keys))
        self.n_params = len(keys)
        rows = np.flatnonzero(self.param_of_rule >= 0)
        self.T = sp.csr_matrix((np.ones(len(rows)), (rows, self.param_of_rule[rows])),
                               shape=(len(w), max(self.n_params, 0)))
        self.rules_of_param = [np.flatnonzero(self.param_of_rule == k) for k in range(self.n_params)]
        self.param_counts = self.T.T @ self.counts.astype(np.float64)
        if not self.learnable.any():
            raise DataError(Diagnostic(
                "PSL704", "the model has no weighted rule to learn (every rule is hard)",
                source=src, span=model.rules[0].span if model.rules else None,
                help="give the rules to learn a weight (`1.0: body >> head ^2`)"))
        if not (self.counts[self.learnable] > 0).any():
            raise DataError(Diagnostic(
                "PSL705", "no weighted rule has a ground rule over this data", path=src.name,
                help="check that the data's constants reach the rules (learning has no signal)"))
        n_latent = int((~self.labelled).sum())
        if n_latent:
            self.notes.append(Diagnostic(
                "PSL706", f"{n_latent} of {n} targets have no truth; they are inferred with the "
                "labelled targets fixed (latent variables)", severity=Severity.WARNING,
                help="give their truth if they are meant to be labelled"))
        if self.config.solver != "clarabel":
            built = FastMap.build(prog)
            self.fast = built if isinstance(built, FastMap) else None
            if self.fast is None:
                self.fast_reason = built.reason
                if self.config.solver == "fast":
                    raise SolverError(Diagnostic(
                        "PSL707", f"the warm-started solver does not apply: {self.fast_reason}",
                        source=src, span=model.rules[0].span if model.rules else None,
                        help="use solver='auto' or 'clarabel'"))
        self._warm = None
        self._warm_latent = None
        self._latent_fast = None
        self._latent_checked = False

    # -- basics ----------------------------------------------------------------------
    @property
    def program(self):
        return self.compiled.program

    @property
    def n_rules(self) -> int:
        return len(self.compiled.weights)

    def initial_params(self) -> np.ndarray:
        """The written weights, one per parameter (weight token)."""
        w = np.asarray(self.compiled.weights, dtype=np.float64)
        return np.array([w[r[0]] for r in self.rules_of_param], dtype=np.float64)

    def rule_weights(self, theta: np.ndarray) -> np.ndarray:
        """Per-rule weights for parameters ``theta`` (NaN for hard rules)."""
        w = np.full(self.n_rules, np.nan)
        m = self.param_of_rule >= 0
        w[m] = np.asarray(theta, dtype=np.float64)[self.param_of_rule[m]]
        return w

    def incompatibility(self, x: np.ndarray) -> np.ndarray:
        """Σ φ^p per parameter at ``x`` (the rules sharing a weight summed)."""
        return self.T.T @ self.program.rule_incompatibility(x)

    # -- MAP -------------------------------------------------------------------------
    def map_state(self, theta: np.ndarray, warm: np.ndarray | None = None) -> np.ndarray:
        """The MAP state for parameters ``theta`` (no regrounding), warm-started from
        the previous one (or ``warm``)."""
        t0 = time.perf_counter()
        self.stats.map_solves += 1
        wr = self.rule_weights(theta)
        wf = np.nan_to_num(wr)
        x0 = warm if warm is not None else self._warm
        if self.fast is not None:
            res = self.fast.solve(wf, x0, tol=self.config.map_tolerance)
            self.stats.newton_iterations += res.iterations
            x = res.x
            if not res.converged:
                self.stats.unconverged += 1
                if res.residual > 1e3 * self.config.map_tolerance:  # a safety net: solve exactly
                    self.stats.clarabel_solves += 1
                    x = self.compiled.with_weights(wr).solve().values
        else:
            self.stats.clarabel_solves += 1
            sol = self.compiled.with_weights(wr).solve()
            x = sol.values
        self._warm = x
        self.stats.seconds += time.perf_counter() - t0
        return x

    def latent_state(self, theta: np.ndarray) -> np.ndarray:
        """The truth where labelled, and the MAP state of the unlabelled targets with
        the labelled ones fixed to their truth (the reference's "latent inference")."""
        if self.labelled.all():
            return self.truth.copy()
        t0 = time.perf_counter()
        self.stats.latent_solves += 1
        wr = self.rule_weights(theta)
        wf = np.nan_to_num(wr)
        if self.fast is not None:
            fm = self._latent_solver()
            x0 = self._warm_latent if self._warm_latent is not None else np.where(self.labelled, self.truth, 0.5)
            res = fm.solve(wf, x0, tol=self.config.map_tolerance)
            self.stats.newton_iterations += res.iterations
            x = res.x
            if not res.converged and res.residual > 1e3 * self.config.map_tolerance:
                self.stats.unconverged += 1
                self.stats.clarabel_solves += 1
                x = self._clarabel_clamped(wr)
        else:
            self.stats.clarabel_solves += 1
            x = self._clarabel_clamped(wr)
        self._warm_latent = x
        self.stats.seconds += time.perf_counter() - t0
        return x

    def _latent_solver(self) -> FastMap:
        if self._latent_fast is None:
            st = self.fast.st
            lo = st.lo.copy()
            hi = st.hi.copy()
            lab = self.labelled
            lo[lab] = self.truth[lab]
            hi[lab] = self.truth[lab]
            blk = st.block
            if st.n_blocks:
                m = blk >= 0
                slo = np.bincount(blk[m], weights=lo[m], minlength=st.n_blocks)
                shi = np.bincount(blk[m], weights=hi[m], minlength=st.n_blocks)
                bad = (slo > st.rhs + 1e-9) | (st.eq & (shi < st.rhs - 1e-9))
                if bad.any():
                    # the truth breaks these sums: leave their labelled atoms free
                    free = m & bad[np.maximum(blk, 0)] & lab
                    lo[free], hi[free] = st.lo[free], st.hi[free]
                    self.notes.append(Diagnostic(
                        "PSL708", f"the truth breaks {int(bad.sum())} hard sum constraints; their "
                        "atoms are not fixed in latent inference", severity=Severity.WARNING,
                        help="check the truth files against the model's hard constraints"))
            st2 = Structure(lo, hi, st.block, st.rhs, st.eq)
            self._latent_fast = FastMap(self.program, st2)
        return self._latent_fast

    def _clarabel_clamped(self, wr: np.ndarray) -> np.ndarray:
        from pslc.backend.clarabel_backend import solve_conic
        from pslc.backend.conic import ConicProgram

        cp = self.compiled.with_weights(wr).conic
        idx = np.flatnonzero(self.labelled)
        k = len(idx)
        S = sp.csr_matrix((np.ones(k), (np.arange(k), idx)), shape=(k, cp.n_vars))
        A = cp.A.tocsr()
        A2 = sp.vstack([A[:cp.n_zero], S, A[cp.n_zero:]], format="csc")
        b2 = np.concatenate([cp.b[:cp.n_zero], self.truth[idx], cp.b[cp.n_zero:]])
        cp2 = ConicProgram(cp.P, cp.q, A2, b2, cp.n_zero + k, cp.n_nonneg, cp.objective_offset)
        res = solve_conic(cp2, self.compiled.solver)
        if not res.status.ok:
            raise SolverError(Diagnostic(
                "PSL709", f"latent inference failed ({res.status.value}): the truth contradicts the "
                "hard constraints", help="check the truth files against the model's hard constraints"))
        return np.clip(res.x[:self.program.n_atoms], 0.0, 1.0)
