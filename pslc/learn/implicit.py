"""Implicit differentiation of a MAP state: the KKT conditions on its active set.

At a MAP state ``x*`` of ``min Σ_i w_i φ_i(x)^{p_i}`` (``φ_i = max(0, a_i·x + c_i)`` for
hinges, ``a_i·x + c_i`` otherwise) over ``C x (= | ≤) b`` and ``[0, 1]``, the active set is
read off: squared potentials with a positive distance (curvature ``2 w a aᵀ``), linear hinges
on their kink (held as equalities ``a·x = -c``), atoms on a bound (held fixed), equality and
tight ``≤`` constraints. On the free atoms ``F`` the conditions ``∇_F f + C_Aᵀλ = 0``,
``C_A x_F = b_A`` hold; for any parameter ``θ`` of ``f`` or ``b``::

    K [dx_F; dλ] = [-∂∇_F f/∂θ; ∂b_A/∂θ],      K = [H_FF + δI   C_Aᵀ]
                                                    [C_A        -δI ]

``K`` is symmetric, so for a loss ``ℓ(x)`` one adjoint solve ``K u = [∂ℓ/∂x_F; 0]`` gives
``dℓ/dθ = -u_xᵀ ∂∇_F f/∂θ + u_λᵀ ∂b_A/∂θ`` for every parameter at once. The tiny ridge ``δ``
(relative to ``H``'s largest diagonal entry) keeps ``K`` regular along flat directions and
redundant constraints. ``K`` is factorised once (``scipy.sparse.linalg.splu``) and every
adjoint solve (any number of right-hand sides) reuses the factors.

The same system polishes a solver's point: one Newton step on the active set
(:meth:`KKT.polish`) lands on the face's exact minimiser, accepted only when it keeps every
constraint, bound and inactive hinge and does not raise the objective.

Used by the bilevel weight learner (``pslc.learn.bilevel.map_gradient``) and the torch layer
(``pslc.torch``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from pslc.ground.program import EQ

ACTIVE_TOL = 1e-7  # the same as pslc.learn.problem.ACTIVE_TOL


@dataclass
class Potentials:
    """The weighted rows: ``w · φ(a·x + c)^p`` with ``w`` per row."""

    A: sp.csr_matrix
    c: np.ndarray
    power: np.ndarray
    hinge: np.ndarray
    w: np.ndarray

    def distances(self, x: np.ndarray) -> np.ndarray:
        z = self.A @ x + self.c
        return np.where(self.hinge, np.maximum(z, 0.0), z)

    def objective(self, x: np.ndarray) -> float:
        d = self.distances(x)
        return float(self.w @ np.where(self.power == 2, d * d, d))


@dataclass
class Constraints:
    C: sp.csr_matrix
    b: np.ndarray
    sense: np.ndarray

    @classmethod
    def empty(cls, n: int) -> Constraints:
        return cls(sp.csr_matrix((0, n)), np.zeros(0), np.zeros(0, dtype=np.int8))


@dataclass
class Adjoint:
    """The solution of ``K u = [g_F; 0]`` for one or more columns ``g``."""

    x: np.ndarray  # [n, k]: u on the free atoms, 0 on the fixed ones
    con: np.ndarray  # [n_constraints, k]: u on the active constraint rows, else 0
    kink: np.ndarray  # [n_potentials, k]: u on the kink rows, else 0


class KKT:
    """The active set of a MAP state ``x`` and its factorised KKT matrix."""

    def __init__(self, pots: Potentials, cons: Constraints, x: np.ndarray, *,
                 tol: float = ACTIVE_TOL, ridge: float = 1e-9, linear_state: np.ndarray | None = None):
        """``linear_state``: per potential row, the piece a linear hinge is on (-1 off, 0 on
        its kink, 1 on), e.g. from the solver's multipliers; default: read off ``a·x + c``."""
        self.pots, self.cons, self.tol, self.ridge = pots, cons, tol, ridge
        self.n = len(x)
        self.x = np.asarray(x, dtype=np.float64).copy()
        z = pots.A @ self.x + pots.c
        sq = pots.power == 2
        self.curv = sq & (~pots.hinge | (z > tol)) & (pots.w > 0)
        lin_hinge = ~sq & pots.hinge & (pots.w > 0)
        from_z = np.where(np.abs(z) <= tol, 0, np.sign(z)).astype(np.int8)
        linear_state = from_z if linear_state is None else np.where(linear_state == 2, from_z, linear_state)
        self.kink = lin_hinge & (linear_state == 0)
        self.lin = ~sq & (~pots.hinge | (lin_hinge & (linear_state > 0)))  # linear pieces that are on
        self.fixed = (self.x <= tol) | (self.x >= 1.0 - tol)
        self.free = np.flatnonzero(~self.fixed)
        if len(cons.b):
            r = cons.C @ self.x - cons.b
            self.con_active = np.flatnonzero((cons.sense == EQ) | (np.abs(r) <= tol))
        else:
            self.con_active = np.zeros(0, dtype=np.int64)
        self.kink_rows = np.flatnonzero(self.kink)
        Ac = pots.A[np.flatnonzero(self.curv)]
        H = (Ac.T @ sp.diags(2.0 * pots.w[self.curv]) @ Ac).tocsr()
        Call = sp.vstack([cons.C[self.con_active], pots.A[self.kink_rows]], format="csr")
        f = self.free
        Hff = H[f][:, f]
        Cf = Call[:, f].tocsr()
        # rows with no free atom say nothing about the free atoms' motion
        self.keep = np.flatnonzero(np.diff(Cf.indptr) > 0)
        Cf = Cf[self.keep]
        self.scale = max(float(Hff.diagonal().max()) if Hff.shape[0] else 0.0, 1.0)
        d = ridge * self.scale
        k = Cf.shape[0]
        top = Hff + sp.identity(len(f)) * d
        K = sp.bmat([[top, Cf.T], [Cf, -sp.identity(k) * d]], format="csc") if k else top.tocsc()
        self.K0 = (sp.bmat([[Hff, Cf.T], [Cf, None]], format="csr") if k else Hff.tocsr()) if len(f) else None
        self.n_free, self.n_rows = len(f), k
        self.polish_failure = "not tried"
        self.factor = spla.splu(K) if len(f) else None

    # -- solves ----------------------------------------------------------------------
    def _solve(self, rhs: np.ndarray) -> np.ndarray:
        out = self.factor.solve(rhs)
        return out.reshape(rhs.shape)

    def adjoint(self, g: np.ndarray) -> Adjoint:
        """``K u = [g_F; 0]`` for ``g`` of shape ``[n]`` or ``[n, k]`` (columns solved together)."""
        G = g.reshape(self.n, -1)
        k = G.shape[1]
        ux = np.zeros((self.n, k))
        ucon = np.zeros((len(self.cons.b), k))
        ukink = np.zeros((len(self.pots.c), k))
        if self.factor is None:
            return Adjoint(ux, ucon, ukink)
        rhs = np.zeros((self.n_free + self.n_rows, k))
        rhs[:self.n_free] = G[self.free]
        u = self._solve(rhs)
        ux[self.free] = u[:self.n_free]
        lam = np.zeros((len(self.con_active) + len(self.kink_rows), k))
        lam[self.keep] = u[self.n_free:]
        ucon[self.con_active] = lam[:len(self.con_active)]
        ukink[self.kink_rows] = lam[len(self.con_active):]
        return Adjoint(ux, ucon, ukink)

    # -- gradients (each [rows, k] for an adjoint of k columns) ---------------------------
    def grad_constants(self, u: Adjoint) -> np.ndarray:
        """``dℓ/dc_i`` per potential row: ``-2 w_i a_i·u_x`` where curved, ``-u_i`` on a kink."""
        au = self.pots.A @ u.x
        return np.where(self.curv[:, None], -2.0 * self.pots.w[:, None] * au, 0.0) - u.kink

    def grad_rhs(self, u: Adjoint) -> np.ndarray:
        """``dℓ/db_j`` per constraint row (0 for inactive rows)."""
        return u.con

    def grad_row_weights(self, u: Adjoint) -> np.ndarray:
        """``dℓ/dw_i`` per potential row: ``-p φ^{p-1} a_i·u_x`` (0 on kinks and inactive rows)."""
        z = self.pots.A @ self.x + self.pots.c
        coef = np.where(self.curv, 2.0 * np.where(self.pots.hinge, np.maximum(z, 0.0), z), 0.0) + self.lin
        return -coef[:, None] * (self.pots.A @ u.x)

    # -- polishing -----------------------------------------------------------------------
    def gradient(self, x: np.ndarray) -> np.ndarray:
        """``∇f`` of the active pieces (kinks contribute through their multipliers)."""
        p = self.pots
        z = p.A @ x + p.c
        coef = np.where(self.curv, 2.0 * p.w * z, 0.0) + np.where(self.lin, p.w, 0.0)
        return p.A.T @ coef

    def polish(self, feas_tol: float = 1e-9, refine: int = 3, reference: float | None = None) -> bool:
        """One Newton step to the active face's minimiser; keeps it (and returns True)
        when it is feasible, leaves the inactive rows inactive and does not raise the objective."""
        if self.factor is None:
            return False
        x = self.x.copy()
        x[self.fixed] = np.round(x[self.fixed])
        g = self.gradient(x)
        r_con = self.cons.b[self.con_active] - self.cons.C[self.con_active] @ x
        r_kink = -(self.pots.A[self.kink_rows] @ x + self.pots.c[self.kink_rows])
        r = np.concatenate([r_con, r_kink])[self.keep]
        rhs = np.concatenate([-g[self.free], r])
        step = self._solve(rhs)
        for _ in range(refine):  # iterative refinement towards the system without the ridge
            step += self._solve(rhs - self.K0 @ step)
        xn = x.copy()
        xn[self.free] += step[:self.n_free]
        self.candidate = xn
        f_ref = self.pots.objective(self.x) if reference is None else reference
        self.polish_failure = _polish_check(self, xn, feas_tol, f_ref)
        if self.polish_failure:
            return False
        xn = np.clip(xn, 0.0, 1.0)
        self.x = xn
        return True


def _polish_check(kkt: KKT, xn: np.ndarray, feas_tol: float, f_ref: float) -> str:
    """Why the polished point ``xn`` is not accepted ("" when it is)."""
    if not np.all(np.isfinite(xn)) or xn.min() < -feas_tol or xn.max() > 1.0 + feas_tol:
        return "bounds"
    xn = np.clip(xn, 0.0, 1.0)
    p, c = kkt.pots, kkt.cons
    z0, z = p.A @ kkt.x + p.c, p.A @ xn + p.c
    slack = feas_tol * (1.0 + np.abs(p.c))
    on = p.hinge & (p.w > 0) & ~kkt.kink
    sq = p.power == 2
    above = on & (kkt.curv | kkt.lin)  # active pieces: must stay active
    edge = on & sq & ~above & (np.abs(z0) <= kkt.tol)  # squared hinges at 0 (C¹ there): may not rise past tol
    below = on & ~above & ~edge  # inactive: must stay inactive
    if np.any(z[below] > slack[below]) or np.any(z[edge] > kkt.tol) or np.any(z[above] < -slack[above]):
        return "inactive-hinge"
    if len(c.b):
        res = c.C @ xn - c.b
        viol = np.where(c.sense == EQ, np.abs(res), np.maximum(res, 0.0))
        if np.any(viol > feas_tol * (1.0 + np.abs(c.b))):
            return "constraint"
    f_new = p.objective(xn)
    if f_new > f_ref + 1e-9 * max(abs(f_ref), 1.0):
        return "objective"
    return ""


def polished(pots: Potentials, cons: Constraints, x: np.ndarray, *, tol: float = ACTIVE_TOL,
             ridge: float = 1e-9, rounds: int = 6, linear_state: np.ndarray | None = None) -> KKT:
    """The KKT system at a solver's point ``x``, polished: Newton steps on the active set,
    where a step that crosses an inactive hinge or a bound starts the next round from the
    (clipped) step's point, whose active set includes them. Returns the first accepted
    system, or the unpolished one at ``x`` (``polish_failure`` says why)."""
    first = KKT(pots, cons, x, tol=tol, ridge=ridge, linear_state=linear_state)
    f_ref = pots.objective(first.x)
    kkt, why = first, "not tried"
    for _ in range(rounds):
        if kkt.polish(reference=f_ref):
            return kkt
        why = kkt.polish_failure
        if why not in ("inactive-hinge", "bounds") or not np.all(np.isfinite(kkt.candidate)):
            break
        kkt = KKT(pots, cons, np.clip(kkt.candidate, 0.0, 1.0), tol=tol, ridge=ridge)
    first.polish_failure = why
    return first


def linear_state_from_duals(pots: Potentials, hinge_rows: np.ndarray, duals: np.ndarray,
                            rel: float = 1e-6) -> np.ndarray:
    """The piece each linear hinge is on from the multipliers ``μ`` of ``t ≥ a·x + c``
    (``duals``, for the potential rows ``hinge_rows``): ``μ = w`` on, ``0`` off, between on
    the kink. Rows without a multiplier (no slack) are read off ``a·x + c`` later (state 2)."""
    state = np.full(len(pots.c), 2, dtype=np.int8)
    w = pots.w[hinge_rows]
    frac = np.where(w > 0, duals / np.where(w > 0, w, 1.0), 0.0)
    state[hinge_rows] = np.where(frac >= 1.0 - rel, 1, np.where(frac <= rel, -1, 0))
    return state
