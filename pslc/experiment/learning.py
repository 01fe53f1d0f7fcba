"""Weight learning for the experiment: pslc's learner on the training split.

The rule weights are learned from the training split's ground-truth observations
(features measured on the ground-truth segmentation) and the oracle classes as
truth, by maximum likelihood with the MAP approximation (the reference 2.x default,
``MaxLikelihoodMPE``): each step solves MAP with the current weights on the one
compiled program and moves every weight by its rule's expected-minus-observed
incompatibility, scaled by its number of groundings; weights are clipped at 0.

:func:`learn_weights` uses the learner of :mod:`pslc.learn` when that package
provides one (``pslc.learn.learn``) and otherwise the small implementation below,
which follows the same update (psl-reference.md §4.2).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from pslc.experiment.config import LearnConfig
from pslc.model import ir


@dataclass
class LearnResult:
    """Learned weights (NaN for hard rules) and how they were found."""

    weights: np.ndarray
    initial: np.ndarray
    backend: str
    steps: int
    seconds: float
    history: list[dict] = field(default_factory=list)


def _initial(model: ir.Model) -> np.ndarray:
    return np.array([np.nan if r.weight is None else float(r.weight) for r in model.rules])


def _library_learner():
    """``pslc.learn.learn`` if the learning package provides it, else None."""
    try:
        import pslc.learn as lib
    except ImportError:  # pragma: no cover
        return None
    fn = getattr(lib, "learn", None)
    return fn if callable(fn) else None


def learn_weights(model: ir.Model, db, config: LearnConfig, progress=None) -> LearnResult:
    """Learn the weights of ``model`` on ``db`` (observations, ISTYPE targets and truth)."""
    fn = _library_learner()
    if fn is not None:
        t0 = time.perf_counter()
        out = fn(model, db, method=config.method, steps=config.steps,
                 step_size=config.step_size, seed=config.seed)
        w = np.asarray(getattr(out, "weights", out), dtype=np.float64)
        hist = list(getattr(out, "history", []) or [])
        return LearnResult(w, _initial(model), "pslc.learn", config.steps,
                           time.perf_counter() - t0, [dict(h) if isinstance(h, dict) else
                                                      {"value": h} for h in hist])
    return voted_perceptron(model, db, config, progress)


def voted_perceptron(model: ir.Model, db, config: LearnConfig, progress=None) -> LearnResult:
    """MaxLikelihoodMPE: ``w_r += eta/(t+1) * (Phi_r(MAP) - Phi_r(truth)) / max(1, n_r)``."""
    from pslc.pipeline import compile as compile_model

    t0 = time.perf_counter()
    compiled = compile_model(model, db)
    prog = compiled.program
    truth = prog.atoms.truth
    if truth is None or np.isnan(truth).all():
        from pslc.diagnostics import Diagnostic
        from pslc.errors import DataError

        raise DataError(Diagnostic("PSL751", "the training split has no truth for ISTYPE: "
                                             "weights cannot be learned"))
    x_truth = np.where(np.isnan(truth), 0.0, truth)
    phi_truth = prog.rule_incompatibility(x_truth)
    counts = np.maximum(1, prog.ground_counts()).astype(np.float64)
    w0 = _initial(model)
    hard = np.isnan(w0)
    w = np.where(hard, np.nan, w0)
    history = []
    it = range(config.steps)
    if progress is not None:
        it = progress(it, "learn weights")
    for t in it:
        sol = compiled.with_weights(np.nan_to_num(w)).solve()
        phi_map = prog.rule_incompatibility(sol.values)
        grad = (phi_map - phi_truth) / counts
        eta = config.step_size / (t + 1)
        w = np.where(hard, np.nan, np.maximum(0.0, w + eta * grad))
        acc = _accuracy(prog, sol.values, x_truth)
        history.append({"step": t + 1, "objective": float(sol.objective),
                        "accuracy": acc, "seconds": round(time.perf_counter() - t0, 3)})
    return LearnResult(w, w0, "pslc.experiment (voted perceptron)", config.steps,
                       time.perf_counter() - t0, history)


def _accuracy(prog, x: np.ndarray, truth: np.ndarray) -> float:
    """Categorical accuracy of ISTYPE on the training split (argmax per object)."""
    k = prog.atoms.names.index("ISTYPE")
    off = int(prog.atoms.offsets[k])
    rows = prog.atoms.args[k]
    if not len(rows):
        return float("nan")
    vals = x[off:off + len(rows)]
    tv = truth[off:off + len(rows)]
    keys = [(int(a), int(c)) for a, _, c in rows]
    best: dict = {}
    for (o, i), v, t, cls in zip(keys, vals, tv, rows[:, 1]):
        b = best.get((o, i))
        if b is None or v > b[0]:
            best[(o, i)] = (v, t)
    return float(np.mean([t > 0.5 for _, t in best.values()]))
