"""What a learner returns, and the per-iteration record its callback receives."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np


@dataclass
class Iteration:
    """One learning step, as passed to the progress callback.

    Attributes:
        step: 0-based step number; ``steps`` the most the learner will take.
        loss: the learner's loss at the weights *before* this step's update (MLE: the
            energy gap ``Σ w (Φ(truth) - Φ(MAP))``; MPLE: the negative pseudo-log-likelihood
            per unit; perceptron: the energy gap plus the regulariser; bilevel: the
            squared error / cross-entropy of the MAP state).
        weights: per-parameter weights after the step.
        movement: the largest weight change of the step relative to the largest weight.
        gradient_norm: L2 norm of the (scaled) gradient.
        seconds: time since learning started.
    """

    step: int
    steps: int
    loss: float
    weights: np.ndarray
    movement: float
    gradient_norm: float
    seconds: float
    step_size: float = 0.0


Callback = Callable[[Iteration], "bool | None"]  # return False to stop


@dataclass
class LearnResult:
    """The outcome of weight learning.

    Attributes:
        method: the learner.
        weights: learned weight per rule (NaN for hard rules), aligned with ``model.rules``.
        initial_weights: the weights the rule file gave.
        params / initial_params: the same per weight token (rules split from one written
            rule share a token).
        history: one :class:`Iteration` per step.
        converged: stopped by the convergence test (else by the step limit or the callback).
        stop_reason: ``"converged"``, ``"steps"``, ``"callback"`` or ``"no-descent"``.
        loss: final loss (the learner's own).
        seconds: learning time (no grounding: the program was compiled once before).
        stats: MAP solves, Newton iterations, Clarabel solves, solver seconds.
        solver: ``"fast"`` (warm-started projected Newton) or ``"clarabel"``, and why.
        notes: warnings (latent targets, ...).
    """

    method: str
    weights: np.ndarray
    initial_weights: np.ndarray
    params: np.ndarray
    initial_params: np.ndarray
    history: list[Iteration] = field(default_factory=list)
    converged: bool = False
    stop_reason: str = "steps"
    loss: float = float("nan")
    seconds: float = 0.0
    stats: dict = field(default_factory=dict)
    solver: str = ""
    notes: list = field(default_factory=list)
    discard_ratio: float = 1e-3

    @property
    def losses(self) -> list[float]:
        return [it.loss for it in self.history]

    def discarded(self) -> np.ndarray:
        """Rules whose learned weight is below ``discard_ratio`` × the largest learned
        weight: "discarded by the data" (hard rules: False)."""
        w = self.weights
        soft = ~np.isnan(w)
        top = float(np.nanmax(w)) if soft.any() else 0.0
        out = np.zeros(len(w), dtype=bool)
        if top > 0:
            out[soft] = w[soft] < self.discard_ratio * top
        return out
