"""Learned weights that no one should be handed: checked before a rule file is written.

A step size far too large (``--step-size 1e300``) makes the reference-style learners
diverge: weights around 1e299, NaN, or every weight driven to the floor. Such a
result is refused (PSL719) instead of written with exit 0.
"""

from __future__ import annotations

import math

import numpy as np

from pslc.diagnostics import Diagnostic

MAX_WEIGHT = 1e12  # beyond this the MAP solve loses its precision (PSL510/PSL511)
FLOOR = 1e-9  # every soft weight at or below this: the learner collapsed


def diverged_weights(model, weights: np.ndarray, step_size: float | None) -> Diagnostic | None:
    """A PSL719 diagnostic when the learned ``weights`` (NaN for hard rules) are not
    a usable result, else ``None``."""
    soft = np.array([r.weight is not None for r in model.rules], dtype=bool)
    w = np.asarray(weights, dtype=np.float64)[soft]
    if not len(w):
        return None
    why = None
    if not np.isfinite(w).all():
        why = f"{int((~np.isfinite(w)).sum())} learned weight(s) are not finite numbers"
    elif float(w.max()) > MAX_WEIGHT:
        why = f"the largest learned weight is {float(w.max()):.3g} (more than {MAX_WEIGHT:.0e})"
    elif len(w) > 1 and float(w.max()) <= FLOOR:
        why = f"every learned weight went to {float(w.max()):.1g}"
    if why is None:
        return None
    step = f" (--step-size {step_size:g})" if step_size is not None else ""
    return Diagnostic("PSL719", f"learning diverged: {why}; nothing was written", path=model.source.name,
                      help=f"use a smaller step size{step}, or the default (leave --step-size out)")


# Weights on the simplex are floored at 1e-12, so log-ratios between them span at most
# ln(1e12): a mirror-descent step that moves a log-ratio by more lands on a corner.
SIMPLEX_FLOOR = 1e-12
LOG_RANGE = math.log(1.0 / SIMPLEX_FLOOR)


def step_size_refusal(model, cfg) -> Diagnostic | None:
    """PSL723 before learning when ``cfg.step_size`` (resolved) is one no step of the
    method can take meaningfully (see the code's entry), else ``None``."""
    eta, m = float(cfg.step_size), cfg.method
    if not math.isfinite(eta):
        why = "it is not a finite number"
    elif m in ("mle", "mple") and eta > MAX_WEIGHT:
        why = f"a unit gradient would move a weight by {eta:.3g}, past the largest usable weight ({MAX_WEIGHT:.0e})"
    elif m.startswith("bilevel") and eta > LOG_RANGE:
        why = (f"the first step moves the weights' log-ratios by {eta:.3g}, more than the {LOG_RANGE:.1f} "
               f"the simplex's floor ({SIMPLEX_FLOOR:.0e}) allows: every weight but one would go to the floor")
    else:
        return None
    return _too_large(model, eta, why)


def saturating_step(model, eta: float, grad: np.ndarray, step: int) -> Diagnostic | None:
    """PSL723 when a mirror-descent step ``eta`` at ``grad`` moves a log-ratio of two
    weights by more than :data:`LOG_RANGE` (the step lands on a corner), else ``None``."""
    g = np.asarray(grad, dtype=np.float64)
    if not len(g) or not np.isfinite(g).all():
        return None
    move = float(eta) * float(g.max() - g.min())
    if not move > LOG_RANGE:
        return None
    return _too_large(model, eta, f"step {step + 1} would move the weights' log-ratios by {move:.3g}, more "
                      f"than the {LOG_RANGE:.1f} the simplex's floor ({SIMPLEX_FLOOR:.0e}) allows")


def _too_large(model, eta: float, why: str) -> Diagnostic:
    return Diagnostic("PSL723", f"step size {eta:g} is too large: {why}; nothing was learned",
                      path=model.source.name,
                      help="use a smaller --step-size (LearnConfig.step_size), or leave it out for the method's default")
