"""Maximum likelihood with the MAP approximation (the reference 2.x ``MaxLikelihoodMPE``),
and the voted-perceptron loop it shares with MPLE.

The log-likelihood of ``P(y) ∝ exp(-Σ_r w_r Φ_r(y))`` has gradient
``∂/∂w_r = E[Φ_r] - Φ_r(truth)``. MaxLikelihoodMPE approximates the expectation by
``Φ_r`` at the MAP state, so each step is::

    w_r ← max(0, w_r + η_t · (Φ_r(MAP) - Φ_r(truth) - l2·w_r - l1) / max(1, n_r))

with ``η_t = η / (t + 1)`` and ``n_r`` the number of groundings of rule ``r``
(``votedperceptron.scalegradient``). With unlabelled targets, ``Φ(truth)`` is taken at
the latent-inference state (labelled targets fixed to their truth, the rest inferred).
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from pslc.learn.config import LearnConfig
from pslc.learn.problem import LearningProblem
from pslc.learn.result import Callback, Iteration, LearnResult


def voted_perceptron(problem: LearningProblem, config: LearnConfig,
                     expected: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray, float]],
                     callback: Callback | None, method: str) -> LearnResult:
    """The reference's ``VotedPerceptron`` loop. ``expected(theta)`` returns
    ``(E[Φ], Φ(truth), loss)`` per parameter at the current weights."""
    cfg = config
    t0 = time.perf_counter()
    theta0 = problem.initial_params()
    theta = theta0.copy()
    scale = np.maximum(problem.param_counts, 1.0) if cfg.scale_gradient else np.ones(problem.n_params)
    avg = np.zeros_like(theta)
    history: list[Iteration] = []
    reason, converged, loss = "steps", False, float("nan")
    for step in range(cfg.steps):
        exp_phi, obs_phi, loss = expected(theta)
        grad = (exp_phi - obs_phi - cfg.l2 * theta - cfg.l1) / scale
        eta = cfg.step_size / (step + 1) if cfg.scale_step else cfg.step_size
        new = np.maximum(theta + eta * grad, 0.0)
        top = max(float(np.max(np.abs(theta))), 1e-12)
        movement = float(np.max(np.abs(new - theta))) / top if len(theta) else 0.0
        theta = new
        avg += theta
        it = Iteration(step, cfg.steps, float(loss), theta.copy(), movement, float(np.linalg.norm(grad)),
                       time.perf_counter() - t0, eta)
        stop = record_step(history, it, callback, movement, cfg.tolerance)
        if stop:
            reason, converged = stop, stop == "converged"
            break
    if cfg.average and history:
        theta = avg / len(history)
    return learn_result(problem, cfg, method, theta0, theta, history, converged, reason, loss, t0)


def record_step(history: list[Iteration], it: Iteration, callback: Callback | None, movement: float,
                tolerance: float) -> str | None:
    """Append a step; the stop reason when the callback asks (``"callback"``) or the weights
    moved by at most ``tolerance`` (``"converged"``), else ``None``."""
    history.append(it)
    if callback is not None and callback(it) is False:
        return "callback"
    return "converged" if movement <= tolerance else None


def learn_result(problem, cfg, method, theta0, theta, history, converged, reason, loss, t0) -> LearnResult:
    return LearnResult(
        method=method, weights=problem.rule_weights(theta), initial_weights=problem.rule_weights(theta0),
        params=theta, initial_params=theta0, history=history, converged=converged, stop_reason=reason,
        loss=float(loss), seconds=time.perf_counter() - t0, stats=problem.stats.as_dict(),
        solver="fast" if problem.fast is not None else f"clarabel ({problem.fast_reason or 'requested'})",
        notes=list(problem.notes), discard_ratio=cfg.discard_ratio)


def learn_mle(problem: LearningProblem, config: LearnConfig, callback: Callback | None = None) -> LearnResult:
    """MaxLikelihoodMPE: voted-perceptron steps with ``E[Φ] ≈ Φ(MAP)``."""
    state = {"obs": None}
    latent = not problem.labelled.all()

    def expected(theta):
        x = problem.map_state(theta)
        phi_map = problem.incompatibility(x)
        if latent or state["obs"] is None:
            state["obs"] = problem.incompatibility(problem.latent_state(theta))
        obs = state["obs"]
        gap = float(np.sum(theta * (obs - phi_map)))
        return phi_map, obs, gap

    return voted_perceptron(problem, config, expected, callback, "mle")
