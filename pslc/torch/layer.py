"""The exact MAP layer: forward is pslc's solve, backward the implicit KKT gradient."""

from __future__ import annotations

import numpy as np
import torch

from pslc.backend.clarabel_backend import SolverConfig
from pslc.backend.conic import classify
from pslc.diagnostics import Diagnostic
from pslc.errors import DataError
from pslc.learn.implicit import (
    ACTIVE_TOL,
    KKT,
    Constraints,
    Potentials,
    linear_state_from_duals,
    polished,
)
from pslc.torch.program import ParametricProgram


def _bad(message: str, help: str) -> DataError:
    return DataError(Diagnostic("PSL732", message, help=help))


class MAPLayer(torch.nn.Module):
    """MAP values of a compiled program's targets as a function of one closed predicate.

    ``MAPLayer(compiled, "PRIOR")`` grounds once; ``layer(values)`` maps a tensor of
    the predicate's values (``[n_inputs]`` or ``[B, n_inputs]``, in the order of
    :attr:`inputs`) to the MAP values of the targets (``[n_targets]`` or ``[B, n_targets]``,
    in the order of :attr:`targets`). ``layer(values, weights)`` also takes the weighted
    rules' weights (``[n_weights]``, in the order of :attr:`weighted_rules`), shared by the
    batch; without it the compiled weights are used.

    Args:
        compiled: a :class:`pslc.pipeline.Compiled` (``pslc.compile(model, data)``).
        input: the closed predicate whose observed atoms become the input.
        prox: ``ρ ≥ 0``; with ``ρ > 0`` the forward solves ``MAP + ρ/2 ‖x - ½‖²``, which
            has one minimiser and a bounded gradient (see docs/torch.md).
        solver: the :class:`SolverConfig` (default: the command line's, one process; with
            ``ρ > 0`` without the canonical optimum's second solve, since the minimiser is
            unique already — it was 45 % of the forward and backward at 16 × 30).
        polish: refine the solver's point by one Newton step on its active set.
    """

    def __init__(self, compiled, input: str = "PRIOR", *, prox: float = 0.0,
                 solver: SolverConfig | None = None, polish: bool = True, tol: float = ACTIVE_TOL):
        super().__init__()
        if not (prox >= 0 and np.isfinite(prox)):
            raise _bad(f"prox must be a finite number >= 0, got {prox!r}", "use 0 (off) or a small ρ like 1e-3")
        self.program = ParametricProgram.build(compiled, input)
        self.prox, self.polish, self.tol = float(prox), bool(polish), float(tol)
        self.solver = solver or SolverConfig(threads=1, canonical=not prox > 0)
        w = np.asarray(compiled.weights, dtype=np.float64)
        self.weighted_rules = np.flatnonzero(~np.isnan(w))
        self.rule_weights = w
        self.register_buffer("weights", torch.as_tensor(w[self.weighted_rules].copy()))
        self.register_buffer("default_input", torch.as_tensor(self.program.values.copy()))
        prog = self.program.base
        consts = prog.database.constants
        self.targets = [(name, tuple(consts[j] for j in row))
                        for k, name in enumerate(prog.atoms.names) for row in prog.atoms.args[k]]
        self.inputs = [(self.program.name, row) for row in self.program.inputs]
        self.last_stats: dict = {}

    @property
    def n_inputs(self) -> int:
        return self.program.n_inputs

    @property
    def n_targets(self) -> int:
        return self.program.n_targets

    def forward(self, values: torch.Tensor, weights: torch.Tensor | None = None) -> torch.Tensor:
        if values.shape[-1:] != (self.n_inputs,) or values.dim() not in (1, 2) or values.numel() == 0:
            raise _bad(f"expected values of shape [{self.n_inputs}] or [B, {self.n_inputs}], "
                       f"got {list(values.shape)}", "one value per entry of layer.inputs")
        if weights is None:
            weights = self.weights
        elif weights.shape != (len(self.weighted_rules),):
            raise _bad(f"expected {len(self.weighted_rules)} weights, got {list(weights.shape)}",
                       "one weight per entry of layer.weighted_rules")
        return _MAP.apply(values, weights.to(values.dtype), self)

    # -- the numpy side ---------------------------------------------------------------------
    def solve(self, values: np.ndarray, weights: np.ndarray) -> KKT:
        """Solve the batch ``values`` ``[B, n_inputs]``; the MAP state and its KKT system."""
        if not np.all(np.isfinite(values)):
            raise _bad("the layer's input has NaN or infinite values", "check the network's outputs")
        if not np.all(np.isfinite(weights)) or np.any(weights < 0):
            raise _bad("rule weights must be finite and >= 0", "clamp learned weights at 0")
        from pslc.pipeline import Compiled

        w = self.rule_weights.copy()
        w[self.weighted_rules] = weights
        stacked = self.program.stacked(values, w, self.prox)
        inv = classify(stacked)
        sol = Compiled(stacked, inv, stacked.weights, self.solver).solve()
        wr = np.nan_to_num(stacked.weights)[stacked.pot_rule]
        pots = Potentials(stacked.pot_matrix, stacked.pot_constant, stacked.pot_power, stacked.pot_hinge, wr)
        cons = Constraints(stacked.con_matrix, stacked.con_rhs, stacked.con_sense)
        state = linear_state_from_duals(pots, inv.hinge_potentials, sol.hinge_duals)
        if self.polish:
            kkt = polished(pots, cons, sol.values, tol=self.tol, linear_state=state)
        else:
            kkt = KKT(pots, cons, sol.values, tol=self.tol, linear_state=state)
        polished_ok = not kkt.polish_failure
        self.last_stats = {"iterations": sol.iterations, "polished": polished_ok, "polish": kkt.polish_failure or "ok", "free": kkt.n_free,
                           "active_rows": kkt.n_rows, "solve_s": sol.solve_time}
        return kkt

    def gradients(self, kkt: KKT, grad_out: np.ndarray, batch: int) -> tuple[np.ndarray, np.ndarray]:
        """``(dℓ/dvalues [B, n_inputs], dℓ/dweights [n_weights])`` from ``dℓ/dx`` ``[B, n_targets]``."""
        prog = self.program
        u = kkt.adjoint(grad_out.reshape(-1))
        m, mc = len(prog.pots.c), len(prog.cons.b)
        dc = kkt.grad_constants(u)[:batch * m, 0].reshape(batch, m)
        db = kkt.grad_rhs(u)[:, 0].reshape(batch, mc)
        dv = np.asarray(prog.pot_param.T @ dc.T).T - np.asarray(prog.con_param.T @ db.T).T
        dw_rows = kkt.grad_row_weights(u)[:batch * m, 0]
        dw = np.bincount(np.tile(prog.pot_rule, batch), weights=dw_rows, minlength=len(self.rule_weights))
        return dv, dw[self.weighted_rules]


class _MAP(torch.autograd.Function):
    @staticmethod
    def forward(ctx, values, weights, layer):
        single = values.dim() == 1
        v = values.detach().to("cpu", torch.float64).numpy().reshape(-1, layer.n_inputs)
        w = weights.detach().to("cpu", torch.float64).numpy()
        kkt = layer.solve(v, w)
        ctx.layer, ctx.kkt, ctx.batch, ctx.single = layer, kkt, v.shape[0], single
        x = torch.from_numpy(kkt.x.reshape(v.shape[0], layer.n_targets).copy()).to(values.device, values.dtype)
        return x[0] if single else x

    @staticmethod
    def backward(ctx, grad):
        g = grad.detach().to("cpu", torch.float64).numpy().reshape(ctx.batch, -1)
        dv, dw = ctx.layer.gradients(ctx.kkt, g, ctx.batch)
        gv = torch.from_numpy(dv.reshape(-1) if ctx.single else dv).to(grad.device, grad.dtype)
        gw = torch.from_numpy(dw).to(grad.device, grad.dtype)
        return (gv if ctx.needs_input_grad[0] else None), (gw if ctx.needs_input_grad[1] else None), None
