"""The only place the stages are chained: model + data -> ground -> lower -> solve.

Example:
    >>> import pslc
    >>> from pslc.data.database import ObjectDatabase
    >>> model = pslc.load_model_text("1.0: Friend(A, B) >> Knows(A, B) ^2\\n0.1: ~Knows(A, B) ^2")
    >>> db = ObjectDatabase()
    >>> db.add_observations("Friend", [("a", "b")], [0.9])
    >>> db.add_targets("Knows", [("a", "b")])
    >>> sol = pslc.compile(model, db).solve()
    >>> round(sol.value_of("Knows", "a", "b"), 4)  # argmin (0.9-x)^2 + 0.1 x^2
    0.8182
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from pslc.backend.clarabel_backend import SolverConfig
from pslc.backend.conic import ConicProgram, InverseData, classify, lower, reweight
from pslc.backend.solution import Solution, Status
from pslc.backend.solve import solve_program
from pslc.data.database import ObjectDatabase
from pslc.diagnostics import Diagnostic
from pslc.errors import SolverError
from pslc.ground.grounder import GroundConfig, ground
from pslc.ground.program import GroundProgram
from pslc.model import ir


def _check_weights(model: ir.Model, weights: np.ndarray) -> None:
    big = [i for i, w in enumerate(weights) if not np.isnan(w) and w > ir.MAX_WEIGHT]
    if big:
        r = model.rules[big[0]]
        w = weights[big[0]]
        text = r.node.weight.text if r.node.weight is not None and r.weight == w else f"{w:g}"
        raise SolverError(Diagnostic(
            "PSL504", f"weight `{text}` is larger than the largest pslc solves with (1e300)",
            source=model.source, span=r.span,
            help="weights up to 1e300 are solved exactly (scaled by the largest); for a rule that "
                 "must hold, make it hard (end it with `.`)"))
    bad = [i for i, w in enumerate(weights) if not np.isnan(w) and w < 0]
    if bad:
        r = model.rules[bad[0]]
        raise SolverError(Diagnostic(
            "PSL501", f"negative weight {weights[bad[0]]:g} makes the MAP problem non-convex",
            source=model.source, span=r.span,
            help="PSL weights must be >= 0; to push an atom down, negate the head instead"))


@dataclass
class Compiled:
    """A grounded program, classified for lowering; solve it, or re-solve with new weights.

    The whole program's conic form (:attr:`conic`) is built on first use (exports,
    learning); :meth:`solve` lowers each independent block on its own instead.
    """

    program: GroundProgram
    inverse: InverseData
    weights: np.ndarray
    solver: SolverConfig = field(default_factory=SolverConfig)
    timings: dict = field(default_factory=dict)
    _conic: ConicProgram | None = field(default=None, repr=False)

    @property
    def model(self) -> ir.Model:
        return self.program.model

    @property
    def conic(self) -> ConicProgram:
        """The whole program in Clarabel's conic form (built once, on first use)."""
        if self._conic is None:
            self._conic, _ = lower(self.program, np.nan_to_num(self.weights))
        return self._conic

    def with_weights(self, weights) -> "Compiled":
        """The same ground program with a new weight vector (no regrounding)."""
        w = np.asarray(weights, dtype=np.float64)
        if w.shape != self.weights.shape:
            raise ValueError(f"expected {self.weights.shape[0]} weights, got {w.shape}")
        w = np.where(np.isnan(self.weights), np.nan, w)
        _check_weights(self.model, w)
        cp = None if self._conic is None else reweight(self.program, self._conic, self.inverse, np.nan_to_num(w))
        return Compiled(self.program, self.inverse, w, self.solver, dict(self.timings), cp)

    def solve(self, *, check: bool = True) -> Solution:
        """Solve exactly; raise :class:`SolverError` (with the rules involved) when
        the hard constraints are infeasible or the solver fails, unless ``check=False``."""
        t0 = time.perf_counter()
        sol = solve_program(self.program, self.inverse, np.nan_to_num(self.weights), self.solver)
        self.timings["solve_s"] = time.perf_counter() - t0
        if check and not sol.status.ok:
            raise SolverError(failure_diagnostics(self, sol))
        return sol


def failure_diagnostics(compiled: Compiled, sol: Solution) -> list[Diagnostic]:
    """Explain a failed solve; for infeasibility, name the hard rules (and constants)
    whose constraints carry Clarabel's certificate of infeasibility."""
    model = compiled.model
    prog = compiled.program
    if sol.status is not Status.INFEASIBLE:
        cfg = compiled.solver
        hint = {Status.TIME_LIMIT: f"raise the time limit (now {cfg.time_limit:g} s per block; "
                                   "`--time-limit` or `SolverConfig.time_limit`)",
                Status.ITERATION_LIMIT: f"raise `max_iter` in the solver settings (now {cfg.max_iter})"}
        return [Diagnostic("PSL503", f"solver stopped: {sol.status.value} after {sol.iterations} iterations",
                           path=model.source.name,
                           help=hint.get(sol.status, "check the model's scale (very large or tiny weights), "
                                                     "or loosen `--tolerance`"))]
    from pslc.audit.feasibility import infeasibility_diagnostics

    explained = infeasibility_diagnostics(prog)  # the audit's minimal conflicting subsets (PSL308)
    if explained:
        return explained
    duals = np.abs(sol.constraint_duals)
    scale = duals.max() if duals.size else 0.0
    rows = np.flatnonzero(duals > 1e-6 * max(scale, 1e-12)) if scale > 0 else np.arange(prog.n_constraints)
    rules = sorted(set(int(r) for r in prog.con_rule[rows]))
    notes = []
    for row in rows[np.argsort(-duals[rows])][:6]:
        r = int(prog.con_rule[row])
        b = prog.binding_constants(r, int(prog.con_binding[row]))
        shown = ", ".join(f"{k}={v!r}" for k, v in b.items() if not v == "")
        notes.append(f"line {model.rule_line(model.rules[r])}: {shown}")
    from pslc.diagnostics import Label

    first = model.rules[rules[0]] if rules else model.rules[0]
    labels = tuple(Label(model.rules[r].span, "conflicts") for r in rules[1:])
    lines = ", ".join(str(model.rule_line(model.rules[r])) for r in rules)
    return [Diagnostic("PSL502", f"hard constraints cannot all hold (rules at line {lines})",
                       source=model.source, span=first.span, labels=labels, notes=tuple(notes),
                       help="the data makes these constraints contradict each other; "
                            "`pslc audit` lists a minimal conflicting set")]


def _release_memory() -> None:
    """Hand freed heap memory back to the system (glibc keeps it otherwise); a no-op elsewhere."""
    try:
        import ctypes

        ctypes.CDLL("libc.so.6").malloc_trim(0)
    except (OSError, AttributeError):  # not glibc
        pass


def compile(model: ir.Model, database: ObjectDatabase, *, ground_config: GroundConfig | None = None,
            solver: SolverConfig | None = None, weights=None) -> Compiled:
    """Ground ``model`` over ``database`` and prepare it for lowering to conic programs.

    Raises:
        GroundingError, DataError: grounding failed (too large, unlisted targets).
        SolverError: a negative weight (non-convex).
    """
    t0 = time.perf_counter()
    prog = ground(model, database, ground_config)
    _release_memory()  # grounding's transients would otherwise stay resident under the later stages
    t1 = time.perf_counter()
    w = prog.weights if weights is None else np.asarray(weights, dtype=np.float64)
    _check_weights(model, w)
    inv = classify(prog)
    _release_memory()
    t2 = time.perf_counter()
    return Compiled(prog, inv, w, solver or SolverConfig(), {"ground_s": t1 - t0, "compile_s": t2 - t1})


def infer(model: ir.Model, database: ObjectDatabase, **kw) -> Solution:
    """``compile(model, database, **kw).solve()``."""
    return compile(model, database, **kw).solve()
