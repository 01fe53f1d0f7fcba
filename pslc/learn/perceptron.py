"""The structured perceptron (the reference 3.x default, ``StructuredPerceptron``).

Loss ``L(w) = Σ_r w_r (Φ_r(latent) - Φ_r(MAP))`` plus the regulariser
``Σ l2·w² - λ_log·log w + λ_ent·w·log w``; gradient ``Φ(latent) - Φ(MAP)`` plus the
regulariser's, clipped to L2 norm ``max_gradient``. Weights live on the unit simplex
and move by mirror descent (normalised exponentiated gradient)::

    w_j ← w_j · exp(-η_t g_j) / Σ_k w_k · exp(-η_t g_k),   η_t = η / (t + 1)

It stops when the weights move by less than ``tolerance`` (L2), the reference's
``gradientdescent.movementbreak``. The learned weights are on the simplex, as the
reference writes them (MAP inference does not depend on the weights' scale).
"""

from __future__ import annotations

import time

import numpy as np

from pslc.errors import ConfigError
from pslc.learn.config import LearnConfig
from pslc.learn.mle import learn_result, record_step
from pslc.learn.problem import LearningProblem
from pslc.learn.result import Callback, Iteration, LearnResult
from pslc.learn.sanity import saturating_step

_FLOOR = 1e-12  # weights stay strictly positive (log regulariser)


def simplex(theta: np.ndarray) -> np.ndarray:
    """``theta`` scaled to sum to 1 (uniform when it sums to 0), floored at 1e-12."""
    t = np.maximum(np.asarray(theta, dtype=np.float64), 0.0)
    s = float(t.sum())
    t = t / s if s > 0 else np.full(len(t), 1.0 / max(len(t), 1))
    t = np.maximum(t, _FLOOR)
    return t / t.sum()


def mirror_step(theta: np.ndarray, grad: np.ndarray, eta: float) -> np.ndarray:
    """Normalised exponentiated gradient step (in log space, so it cannot overflow)."""
    z = np.log(np.maximum(theta, _FLOOR)) - eta * grad
    z -= z.max()
    w = np.exp(z)
    w = np.maximum(w / w.sum(), _FLOOR)
    return w / w.sum()


def learn_perceptron(problem: LearningProblem, config: LearnConfig,
                     callback: Callback | None = None) -> LearnResult:
    cfg = config
    t0 = time.perf_counter()
    theta0 = problem.initial_params()
    theta = simplex(theta0)
    scale = np.maximum(problem.param_counts, 1.0) if cfg.scale_gradient else np.ones(problem.n_params)
    history: list[Iteration] = []
    reason, converged, loss = "steps", False, float("nan")
    avg = np.zeros_like(theta)
    for step in range(cfg.steps):
        phi_lat = problem.incompatibility(problem.latent_state(theta))
        phi_map = problem.incompatibility(problem.map_state(theta))
        diff = (phi_lat - phi_map) / scale
        wl = np.maximum(theta, _FLOOR)
        reg = (cfg.l2 * float(np.sum(theta ** 2)) - cfg.log_regularization * float(np.sum(np.log(wl)))
               + cfg.entropy_regularization * float(np.sum(wl * np.log(wl))))
        loss = float(np.sum(theta * diff)) + reg
        grad = (diff + 2.0 * cfg.l2 * theta - cfg.log_regularization / wl
                + cfg.entropy_regularization * (np.log(wl) + 1.0))
        norm = float(np.linalg.norm(grad))
        if norm > cfg.max_gradient:
            grad = grad * (cfg.max_gradient / norm)
        eta = cfg.step_size / (step + 1) if cfg.scale_step else cfg.step_size
        bad = saturating_step(problem.program.model, eta, grad, step)
        if bad is not None:  # the step would land on a corner of the simplex: PSL723
            raise ConfigError(bad)
        new = mirror_step(theta, grad, eta)
        movement = float(np.linalg.norm(new - theta))
        theta = new
        avg += theta
        it = Iteration(step, cfg.steps, loss, theta.copy(), movement / max(float(theta.max()), 1e-12),
                       float(np.linalg.norm(grad)), time.perf_counter() - t0, eta)
        stop = record_step(history, it, callback, movement, cfg.tolerance)
        if stop:
            reason, converged = stop, stop == "converged"
            break
    if cfg.average and history:
        theta = avg / len(history)
    return learn_result(problem, cfg, "perceptron", theta0, theta, history, converged, reason, loss, t0)
