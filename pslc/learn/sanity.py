"""Learned weights that no one should be handed: checked before a rule file is written.

A step size far too large (``--step-size 1e300``) makes the reference-style learners
diverge: weights around 1e299, NaN, or every weight driven to the floor. Such a
result is refused (PSL719) instead of written with exit 0.
"""

from __future__ import annotations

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
