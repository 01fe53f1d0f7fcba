"""The same layer through cvxpylayers (for comparisons and tests; needs ``cvxpylayers``).

:func:`cvxpy_layer` writes the program of a :class:`~pslc.torch.MAPLayer` as a cvxpy problem
whose parameter is the input predicate's values (DPP: the constants are affine in it) and
wraps it in ``cvxpylayers.torch.CvxpyLayer``; the weights are fixed at the layer's.
"""

from __future__ import annotations

import numpy as np

from pslc.ground.program import EQ
from pslc.torch.program import PROX_ANCHOR


def cvxpy_layer(layer):
    """``(CvxpyLayer, problem)``: ``cvx(values, solver_args=...)`` gives ``(x,)`` with ``x``
    ``[B, n_targets]`` (diffcp; ``solver_args={"solve_method": "Clarabel"}`` picks Clarabel)."""
    try:
        import cvxpy as cp
        from cvxpylayers.torch import CvxpyLayer
    except ImportError as exc:  # pragma: no cover
        raise ImportError("the comparison needs cvxpylayers: pip install cvxpylayers "
                          "(the dev extra has it)") from exc
    prog = layer.program
    w = np.nan_to_num(layer.rule_weights)[prog.pot_rule]
    n = prog.n_targets
    x = cp.Variable(n)
    v = cp.Parameter(prog.n_inputs)
    A, P, c = prog.pots.A, prog.pot_param, prog.pots.c
    terms = []
    sq, hinge = prog.pots.power == 2, prog.pots.hinge
    for mask, square, pos in ((sq & hinge, True, True), (~sq & hinge, False, True),
                              (sq & ~hinge, True, False), (~sq & ~hinge, False, False)):
        rows = np.flatnonzero(mask & (w > 0))
        if not len(rows):
            continue
        z = A[rows] @ x + P[rows] @ v + c[rows]
        d = cp.pos(z) if pos else z
        terms.append(w[rows] @ (cp.square(d) if square else d))
    if layer.prox > 0:
        terms.append(layer.prox / 2.0 * cp.sum_squares(x - PROX_ANCHOR))
    cons = [x >= 0, x <= 1]
    G, Q, b = prog.cons.C, prog.con_param, prog.cons.b
    for sense, op in ((EQ, "eq"), (1, "le")):
        rows = np.flatnonzero(prog.cons.sense == sense)
        if len(rows):
            lhs, rhs = G[rows] @ x, b[rows] - Q[rows] @ v
            cons.append(lhs == rhs if op == "eq" else lhs <= rhs)
    problem = cp.Problem(cp.Minimize(cp.sum(terms) if terms else 0), cons)
    assert problem.is_dpp()
    return CvxpyLayer(problem, parameters=[v], variables=[x]), problem
