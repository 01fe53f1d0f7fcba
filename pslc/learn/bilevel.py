"""Bilevel learning: minimise a supervised loss of the MAP state, with exact gradients
by implicit differentiation of the MAP problem's optimality conditions.

Outer problem: ``min_w ℓ(x*(w), y)`` over the labelled targets, with
``ℓ = mean (x - y)²`` (``bilevel-mse``) or the mean binary cross-entropy
(``bilevel-bce``; predictions clipped to ``[ε, 1-ε]``). Inner problem: the MAP state
``x*(w) = argmin Σ_r w_r Φ_r(x)`` over the hard constraints and ``[0, 1]``.

**Gradient.** At ``x*`` take the active set: squared potentials with a positive
distance (their curvature ``2 w a aᵀ``), linear hinges sitting on their kink (held as
equalities), atoms on a bound (held fixed), equality constraints and tight ``≤``
constraints. On the free atoms ``F`` the KKT conditions
``∇_F f(x; w) + C_Aᵀ λ = 0``, ``C_A x_F = c`` hold; differentiating in ``w_r``::

    [H_FF  C_Aᵀ] [dx/dw_r]   [-∂∇_F f/∂w_r]          ∂∇f/∂w_r = Σ_{i∈r} p φ_i^{p-1} a_i
    [C_A    0  ] [dλ/dw_r] = [      0      ]

so ``dℓ/dw = -Gᵀ u`` with one adjoint solve ``K u = [∂ℓ/∂x_F; 0]`` (``scipy.sparse``;
a tiny ridge ``δ`` on both blocks keeps ``K`` regular along flat directions and
redundant constraints). Since the MAP state does not depend on the weights' scale,
``w · ∇ℓ = 0``: a check the tests use.

**Outer steps.** Mirror descent on the unit simplex (the MAP state is scale-free, so
this loses nothing) with Armijo backtracking: a step is taken only if the loss falls,
so the loss never increases; the step doubles after a success and halves on a
failure. It stops after ``steps`` steps, when no step lowers the loss, or when the
relative improvement over ``patience`` steps is below ``tolerance``.
"""

from __future__ import annotations

import time

import numpy as np

from pslc.learn.config import LearnConfig
from pslc.learn.implicit import KKT, Constraints, Potentials
from pslc.learn.mle import learn_result
from pslc.learn.perceptron import mirror_step, simplex
from pslc.learn.problem import ACTIVE_TOL, LearningProblem
from pslc.learn.result import Callback, Iteration, LearnResult


# -- losses ------------------------------------------------------------------------------
def supervised_loss(x: np.ndarray, y: np.ndarray, mask: np.ndarray, kind: str,
                    eps: float = 1e-4) -> tuple[float, np.ndarray]:
    """``(loss, ∂loss/∂x)`` over the atoms in ``mask``: ``mse`` or ``bce``."""
    n = max(int(mask.sum()), 1)
    grad = np.zeros_like(x)
    xm, ym = x[mask], y[mask]
    if kind == "mse":
        r = xm - ym
        grad[mask] = 2.0 * r / n
        return float(np.sum(r * r)) / n, grad
    xc = np.clip(xm, eps, 1.0 - eps)
    loss = -float(np.sum(ym * np.log(xc) + (1.0 - ym) * np.log(1.0 - xc))) / n
    inside = (xm > eps) & (xm < 1.0 - eps)
    grad[mask] = np.where(inside, (xc - ym) / (xc * (1.0 - xc)), 0.0) / n
    return loss, grad


# -- implicit differentiation -------------------------------------------------------------
def map_gradient(prog, weights: np.ndarray, x: np.ndarray, dloss_dx: np.ndarray, *,
                 tol: float = ACTIVE_TOL, ridge: float = 1e-9) -> np.ndarray:
    """``dℓ/dw`` per rule at the MAP state ``x`` of ``prog`` with rule ``weights``
    (hard rules NaN), given ``∂ℓ/∂x``; 0 for hard rules (:mod:`pslc.learn.implicit`)."""
    w = np.nan_to_num(np.asarray(weights, dtype=np.float64))
    pots = Potentials(prog.pot_matrix.tocsr(), prog.pot_constant, prog.pot_power, prog.pot_hinge,
                      w[prog.pot_rule])
    cons = Constraints(prog.con_matrix.tocsr(), prog.con_rhs, prog.con_sense)
    kkt = KKT(pots, cons, x, tol=tol, ridge=ridge)
    row = kkt.grad_row_weights(kkt.adjoint(dloss_dx))[:, 0]
    g = np.bincount(prog.pot_rule, weights=row, minlength=len(w))
    g[np.isnan(np.asarray(weights, dtype=np.float64))] = 0.0
    return g


# -- the learner ---------------------------------------------------------------------------
def learn_bilevel(problem: LearningProblem, config: LearnConfig, callback: Callback | None = None,
                  kind: str = "mse") -> LearnResult:
    cfg = config
    t0 = time.perf_counter()
    prog = problem.program
    y = np.where(problem.labelled, problem.truth, 0.0)
    mask = problem.labelled
    theta0 = problem.initial_params()
    theta = simplex(theta0)
    T = problem.T

    def evaluate(th):
        x = problem.map_state(th)
        loss, dldx = supervised_loss(x, y, mask, kind, cfg.bce_epsilon)
        loss += 0.5 * cfg.l2 * float(np.sum(th * th)) + cfg.l1 * float(np.sum(th))
        return x, loss, dldx

    def gradient(th, x, dldx):
        g_rule = map_gradient(prog, problem.rule_weights(th), x, dldx)
        return np.asarray(T.T @ g_rule).ravel() + cfg.l2 * th + cfg.l1

    x, loss, dldx = evaluate(theta)
    g = gradient(theta, x, dldx)
    gmax = float(np.max(np.abs(g))) if len(g) else 0.0
    eta = cfg.step_size / max(gmax, 1e-12)
    history: list[Iteration] = []
    reason, converged = "steps", False
    recent = [loss]
    for step in range(cfg.steps):
        accepted = False
        for _ in range(cfg.backtracks):
            cand = mirror_step(theta, g, eta)
            xc, lc, dc = evaluate(cand)
            if lc <= loss + 1e-4 * float(np.sum(g * (cand - theta))) and lc <= loss:
                accepted = True
                break
            eta *= 0.5
        if not accepted:
            problem.map_state(theta)  # keep the warm start at the accepted point
            reason, converged = "no-descent", True
            break
        movement = float(np.max(np.abs(cand - theta))) / max(float(theta.max()), 1e-12)
        theta, x, loss, dldx = cand, xc, lc, dc
        g = gradient(theta, x, dldx)
        it = Iteration(step, cfg.steps, loss, theta.copy(), movement, float(np.linalg.norm(g)),
                       time.perf_counter() - t0, eta)
        history.append(it)
        eta *= 2.0
        recent.append(loss)
        if callback is not None and callback(it) is False:
            reason = "callback"
            break
        if len(recent) > cfg.patience:
            old = recent[-1 - cfg.patience]
            if old - loss <= cfg.tolerance * max(abs(old), 1e-12):
                reason, converged = "converged", True
                break
    return learn_result(problem, cfg, f"bilevel-{kind}", theta0, theta, history, converged, reason, loss, t0)
