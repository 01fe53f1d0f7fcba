"""A warm-started MAP solver for weight learning (and the active sets its gradients need).

Learning solves the same ground program for a sequence of nearby weight vectors. The
exact interior-point solve (Clarabel, :mod:`pslc.backend`) starts from scratch each time
and works in the lifted space of one slack per hinge; this solver works on the atoms
only and starts from the previous MAP state, so a learning step usually costs two or
three sparse factorisations.

It applies when the program has the shape the reference's constraint blocker requires
(``ConstraintBlockerTermGenerator``), which covers the paper's model:

* every potential is squared (a squared hinge or a squared linear term) or linear
  without a kink inside the box (a plain linear term, or a hinge that is always or
  never active on ``[0, 1]^n``);
* every hard constraint is a bound on one atom, or a sum ``Σ_{j∈S} x_j (= | ≤) r``
  with equal coefficients over a set ``S``, and no atom is in two sums.

The feasible set is then a product of boxes and capped simplices, whose Euclidean
projection is cheap and exact (one shift per block, from its sorted breakpoints). The
method is a projected Newton method (Bertsekas 1982) on each connected component of
the atoms (the energy is a sum over them, so each takes its own steps):

1. The face: atoms on a bound that both a short (``1/max curvature``) and a unit
   projected-gradient step keep on it are fixed; a sum that stays tight stays an
   equality.
2. The Newton direction on the face solves the KKT system of the piecewise quadratic
   model (the active hinges' curvature), ``[H_FF + δ, E_Fᵀ; E_F, 0]``, with
   ``scipy.sparse`` (``δ``: a 1e-10 relative ridge for flat directions). Free atoms
   whose step crosses a bound are moved onto it and the rest re-solved.
3. An exact line search: along a line the energy is piecewise quadratic, so a bracketed
   Newton iteration on its piecewise-linear derivative finds the minimiser over the
   feasible segment. If the direction is not a descent direction (by an angle test),
   the plain face Newton step is tried, then the projected-gradient chord
   ``P(x - ∇f) - x`` (which always descends).

A component that meets the tolerance is left alone; later iterations work on the
components still moving only.

It stops when the projected-gradient residual ``‖x - P(x - ∇f)‖∞`` is below ``tol``.
Anything else (linear hinges with a kink, general hard rules) is solved exactly by
Clarabel through :meth:`pslc.pipeline.Compiled.with_weights`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from pslc.ground.program import EQ, GroundProgram


def _dot(a: np.ndarray, b: np.ndarray) -> float:
    """A dot product without BLAS (OpenBLAS threads stall badly on a busy machine)."""
    return float(np.sum(a * b))


@dataclass
class MapResult:
    x: np.ndarray
    objective: float
    iterations: int
    residual: float
    converged: bool
    seconds: float
    method: str = "newton"


@dataclass
class Structure:
    """The blocks of a program: per-atom bounds and disjoint sum constraints."""

    lo: np.ndarray
    hi: np.ndarray
    block: np.ndarray  # int64 [n]: block id or -1
    rhs: np.ndarray  # [n_blocks]
    eq: np.ndarray  # bool [n_blocks]: equality (else <=)
    reason: str = ""

    @property
    def n_blocks(self) -> int:
        return int(self.rhs.shape[0])


@dataclass(frozen=True)
class Unsupported:
    """Why a program's hard constraints do not have the block shape (false as a condition)."""

    reason: str

    def __bool__(self) -> bool:
        return False


def block_structure(prog: GroundProgram) -> Structure | Unsupported:
    """Bounds and disjoint unit-coefficient sums, or :class:`Unsupported` with the reason
    when the hard constraints have another shape."""
    n = prog.n_atoms
    lo = np.zeros(n)
    hi = np.ones(n)
    block = np.full(n, -1, dtype=np.int64)
    rhs_list, eq_list = [], []
    C = prog.con_matrix.tocsr()
    C.sum_duplicates()
    C.eliminate_zeros()
    owner = {}
    for row in range(prog.n_constraints):
        s, e = C.indptr[row], C.indptr[row + 1]
        cols = C.indices[s:e]
        vals = C.data[s:e]
        rhs = float(prog.con_rhs[row])
        sense = int(prog.con_sense[row])
        if len(cols) == 0:
            if (sense == EQ and abs(rhs) > 1e-12) or (sense != EQ and rhs < -1e-12):
                return _unsupported("a hard constraint with no free atom cannot hold")
            continue
        if len(cols) == 1:
            j, a = int(cols[0]), float(vals[0])
            bound = rhs / a
            if sense == EQ:
                lo[j] = max(lo[j], bound)
                hi[j] = min(hi[j], bound)
            elif a > 0:
                hi[j] = min(hi[j], bound)
            else:
                lo[j] = max(lo[j], bound)
            continue
        a0 = vals[0]
        if not np.allclose(vals, a0, rtol=1e-12, atol=0):
            return _unsupported("a hard constraint with unequal coefficients")
        if sense != EQ and a0 < 0:
            return _unsupported("a hard `>=` sum constraint")
        key = tuple(sorted(cols.tolist()))
        if key in owner:  # the same set twice (e.g. a repeated constraint): keep the tighter
            b = owner[key]
            r = rhs / a0
            if eq_list[b] and sense == EQ and abs(rhs_list[b] - r) > 1e-9:
                return _unsupported("two sum constraints over the same atoms disagree")
            if sense == EQ:
                rhs_list[b], eq_list[b] = r, True
            elif not eq_list[b]:
                rhs_list[b] = min(rhs_list[b], r)
            continue
        if (block[cols] >= 0).any():
            return _unsupported("an atom in two sum constraints")
        b = len(rhs_list)
        owner[key] = b
        block[cols] = b
        rhs_list.append(rhs / a0)
        eq_list.append(sense == EQ)
    if (lo > hi + 1e-9).any():
        return _unsupported("contradictory bounds on an atom")
    hi = np.maximum(hi, lo)
    st = Structure(lo, hi, block, np.asarray(rhs_list, dtype=np.float64), np.asarray(eq_list, dtype=bool))
    if st.n_blocks:
        slo = np.bincount(block[block >= 0], weights=lo[block >= 0], minlength=st.n_blocks)
        shi = np.bincount(block[block >= 0], weights=hi[block >= 0], minlength=st.n_blocks)
        if (slo > st.rhs + 1e-9).any() or (st.eq & (shi < st.rhs - 1e-9)).any():
            return _unsupported("a sum constraint that its atoms' bounds cannot meet")
    return st


def _unsupported(reason: str) -> Unsupported:
    return Unsupported(reason)


class Projector:
    """Euclidean projection onto ``{lo ≤ x ≤ hi, Σ_{j∈S_b} x_j (= | ≤) r_b}``.

    Per block, ``x_j = clip(y_j - τ_b, lo_j, hi_j)`` with the shift ``τ_b`` at which the
    sum meets ``r_b``. The sum is piecewise linear and non-increasing in ``τ`` with
    breakpoints ``y_j - hi_j`` and ``y_j - lo_j``; sorting them (all blocks at once, as
    rows of a padded matrix) and accumulating slopes gives ``τ_b`` exactly."""

    def __init__(self, st: Structure):
        self.st = st
        self.inb = np.flatnonzero(st.block >= 0)
        self.bid = st.block[self.inb]
        self.nb = st.n_blocks
        self.lo_b = st.lo[self.inb]
        self.hi_b = st.hi[self.inb]
        if self.nb:
            sizes = np.bincount(self.bid, minlength=self.nb)
            kmax = int(sizes.max())
            order = np.argsort(self.bid, kind="stable")
            starts = np.concatenate([[0], np.cumsum(sizes)[:-1]])
            col = np.arange(len(order)) - starts[self.bid[order]]
            self.slot = np.full((self.nb, kmax), -1, dtype=np.int64)  # position in inb, or -1
            self.slot[self.bid[order], col] = order
            self.pad = self.slot < 0
            self.safe = np.where(self.pad, 0, self.slot)
            self.sum_hi = np.bincount(self.bid, weights=self.hi_b, minlength=self.nb)

    def __call__(self, y: np.ndarray) -> np.ndarray:
        st = self.st
        x = np.clip(y, st.lo, st.hi)
        if not self.nb:
            return x
        inb, bid, nb = self.inb, self.bid, self.nb
        yb = y[inb]
        s = np.bincount(bid, weights=x[inb], minlength=nb)
        need = st.eq | (s > st.rhs + 1e-15)
        if not need.any():
            return x
        rows = np.flatnonzero(need)
        tau = self._shifts(yb, rows)
        sel = self.slot[rows]
        ok = sel >= 0
        pos = sel[ok]
        x[inb[pos]] = np.clip(yb[pos] - np.repeat(tau, ok.sum(axis=1)), self.lo_b[pos], self.hi_b[pos])
        return x

    def project_blocks(self, y: np.ndarray, x: np.ndarray, blocks: np.ndarray) -> None:
        """Project the atoms of ``blocks`` of ``y`` into ``x`` (in place); the caller
        clips the atoms outside blocks."""
        if not len(blocks):
            return
        inb = self.inb
        sel = self.slot[blocks]
        ok = sel >= 0
        pos = sel[ok]
        yb = np.zeros(len(inb))
        yb[pos] = y[inb[pos]]
        xb = np.clip(yb[pos], self.lo_b[pos], self.hi_b[pos])
        s = np.bincount(np.repeat(np.arange(len(blocks)), ok.sum(axis=1)), weights=xb, minlength=len(blocks))
        need = self.st.eq[blocks] | (s > self.st.rhs[blocks] + 1e-15)
        x[inb[pos]] = xb
        if need.any():
            rows = blocks[need]
            tau = self._shifts(yb, rows)
            sel = self.slot[rows]
            ok = sel >= 0
            pos = sel[ok]
            x[inb[pos]] = np.clip(yb[pos] - np.repeat(tau, ok.sum(axis=1)), self.lo_b[pos], self.hi_b[pos])

    def _shifts(self, yb: np.ndarray, rows: np.ndarray) -> np.ndarray:
        """The shift ``τ_b`` of each block in ``rows``."""
        st = self.st
        pad = self.pad[rows]
        safe = self.safe[rows]
        Y = yb[safe]
        LO = self.lo_b[safe]
        HI = self.hi_b[safe]
        big = 1e300
        t = np.concatenate([np.where(pad, big, Y - HI), np.where(pad, big, Y - LO)], axis=1)
        dA = np.concatenate([np.where(pad, 0.0, Y - HI), np.where(pad, 0.0, LO - Y)], axis=1)
        dm = np.concatenate([np.where(pad, 0.0, 1.0), np.where(pad, 0.0, -1.0)], axis=1)
        o = np.argsort(t, axis=1, kind="stable")
        t = np.take_along_axis(t, o, axis=1)
        A = self.sum_hi[rows][:, None] + np.cumsum(np.take_along_axis(dA, o, axis=1), axis=1)
        m = np.cumsum(np.take_along_axis(dm, o, axis=1), axis=1)
        S = A - m * np.where(t >= big, 0.0, t)
        r = st.rhs[rows]
        k = np.sum(S > r[:, None], axis=1)  # first breakpoint with S <= r
        ix = np.arange(len(rows))
        last = t.shape[1] - 1
        kp = np.clip(k - 1, 0, last)
        A_prev, m_prev = A[ix, kp], m[ix, kp]
        t_k = t[ix, np.clip(k, 0, last)]
        tau = np.where(m_prev > 0.5, (A_prev - r) / np.maximum(m_prev, 1.0), t_k)
        tau = np.where(k == 0, t[:, 0], tau)
        tau = np.where(t_k >= big, np.where(m_prev > 0.5, tau, t[ix, kp]), tau)
        return tau


class FastMap:
    """Warm-started projected Newton MAP solver for a program with block structure.

    Use :meth:`build` (:class:`Unsupported`, with the reason, when the program has
    another shape)."""

    def __init__(self, prog: GroundProgram, st: Structure):
        self.prog = prog
        self.st = st
        self.proj = Projector(st)
        n = prog.n_atoms
        A = prog.pot_matrix.tocsr()
        c = prog.pot_constant
        pos = np.asarray(A.maximum(0).sum(axis=1)).ravel()
        neg = np.asarray(A.minimum(0).sum(axis=1)).ravel()
        hi = c + pos
        lo = c + neg
        hinge = prog.pot_hinge
        never = hinge & (hi <= 0)
        always = hinge & (lo >= 0)
        sq = prog.pot_power == 2
        kinked_linear = hinge & ~never & ~always & ~sq
        self.ok = not kinked_linear.any()
        keep = ~never
        # squared rows (hinged or not) and linear rows
        self.q_rows = np.flatnonzero(keep & sq)
        self.l_rows = np.flatnonzero(keep & ~sq)
        self.Aq = A[self.q_rows]
        self.AqT = self.Aq.T.tocsr()
        self.cq = c[self.q_rows]
        self.hq = (hinge & ~always)[self.q_rows]
        self.rule_q = prog.pot_rule[self.q_rows]
        self.Al = A[self.l_rows]
        self.cl = c[self.l_rows]
        self.rule_l = prog.pot_rule[self.l_rows]
        self.n = n
        # constraint matrix of the blocks (one row per block)
        inb = np.flatnonzero(st.block >= 0)
        self.E = sp.csr_matrix((np.ones(len(inb)), (st.block[inb], inb)), shape=(st.n_blocks, n))
        self._w = None

    @classmethod
    def build(cls, prog: GroundProgram) -> FastMap | Unsupported:
        st = block_structure(prog)
        if isinstance(st, Unsupported):
            return st
        fm = cls(prog, st)
        if not fm.ok:
            return Unsupported("a linear (not squared) hinge that can be active or not")
        return fm

    # -- components ------------------------------------------------------------------
    def _components(self) -> None:
        """Connected components of the atoms: the objective is a sum over them, so each
        takes its own step length."""
        n_comp, comp = self.prog.blocks()
        self.n_comp = int(n_comp)
        self.comp = comp.astype(np.int64)
        Aq = self.Aq
        first = np.where(np.diff(Aq.indptr) > 0, Aq.indices[np.minimum(Aq.indptr[:-1], max(Aq.nnz - 1, 0))], -1)
        self.comp_q = np.where(first >= 0, self.comp[np.maximum(first, 0)], 0) if self.n else np.zeros(0, np.int64)
        st = self.st
        if st.n_blocks:
            self.block_comp = np.zeros(st.n_blocks, dtype=np.int64)
            inb = np.flatnonzero(st.block >= 0)
            self.block_comp[st.block[inb]] = self.comp[inb]

    # -- objective --------------------------------------------------------------------
    def set_weights(self, w: np.ndarray) -> None:
        w = np.nan_to_num(np.asarray(w, dtype=np.float64))
        self._w = w
        self.wq = w[self.rule_q]
        self.wl = w[self.rule_l]
        self.g_lin = self.Al.T @ self.wl if len(self.l_rows) else np.zeros(self.n)
        self.f_lin0 = _dot(self.wl, self.cl) if len(self.l_rows) else 0.0

    def _zp(self, x: np.ndarray) -> np.ndarray:
        z = self.Aq @ x + self.cq
        return np.where(self.hq, np.maximum(z, 0.0), z)

    def value_grad(self, x: np.ndarray):
        zp = self._zp(x)
        f = _dot(self.wq, zp * zp) + _dot(self.g_lin, x) + self.f_lin0
        g = self.AqT @ (2.0 * self.wq * zp) + self.g_lin
        return f, g, zp

    def value(self, x: np.ndarray) -> float:
        zp = self._zp(x)
        return _dot(self.wq, zp * zp) + _dot(self.g_lin, x) + self.f_lin0

    def hessian(self, zp: np.ndarray, rows_mask: np.ndarray | None = None) -> sp.csr_matrix:
        """``Σ 2 w a aᵀ`` over the active squared rows (those in ``rows_mask``)."""
        act = (zp > 0) | ~self.hq
        if rows_mask is not None:
            act &= rows_mask
        rows = np.flatnonzero(act & (self.wq > 0))
        Aa = self.Aq[rows]
        return (Aa.T @ sp.diags(2.0 * self.wq[rows]) @ Aa).tocsr()

    def residual(self, x: np.ndarray, g: np.ndarray) -> float:
        """``‖x - P(x - ∇f)‖∞``: zero exactly at a minimiser."""
        return float(np.max(np.abs(x - self.proj(x - g)))) if self.n else 0.0

    # -- solve -----------------------------------------------------------------------
    def solve(self, weights: np.ndarray, x0: np.ndarray | None = None, *, tol: float = 1e-9,
              max_iter: int = 100) -> MapResult:
        """Minimise the energy for ``weights``, starting from ``x0`` (the targets'
        initial values, else 0.5, when ``None``).

        Components are independent; once one meets the tolerance it is left alone, and
        every later iteration works on the components still moving only."""
        t0 = time.perf_counter()
        self.set_weights(weights)
        if not hasattr(self, "comp"):
            self._components()
        st = self.st
        P = self.proj
        comp, nc = self.comp, self.n_comp
        if x0 is None:
            init = self.prog.atoms.initial
            x0 = np.where(np.isfinite(init), init, 0.5) if init is not None and len(init) == self.n \
                else np.full(self.n, 0.5)
        x = P(np.asarray(x0, dtype=np.float64))
        _, g, zp = self.value_grad(x)
        live = np.ones(nc, dtype=bool)  # components not yet converged
        rc = np.zeros(nc)
        it = 0
        method = "newton"
        has_blocks = st.n_blocks > 0
        for it in range(1, max_iter + 1):
            atoms = np.flatnonzero(live[comp])
            rows = np.flatnonzero(live[self.comp_q])
            blocks = np.flatnonzero(live[self.block_comp]) if has_blocks else np.zeros(0, np.int64)
            # residual ||x - P(x - g)|| on the live components
            pgx = self._project_subset(x - g, x, atoms, blocks)
            rc_live = np.zeros(nc)
            np.maximum.at(rc_live, comp[atoms], np.abs(x[atoms] - pgx[atoms]))
            rc[live] = rc_live[live]
            done = live & (rc <= tol)
            live &= ~done
            if not live.any():
                it -= 1
                break
            if done.any():
                atoms = np.flatnonzero(live[comp])
                rows = np.flatnonzero(live[self.comp_q])
                blocks = np.flatnonzero(live[self.block_comp]) if has_blocks else np.zeros(0, np.int64)
            H = self.hessian(zp, live[self.comp_q])
            diagH = H.diagonal()
            scale = float(np.max(diagH)) if diagH.size and np.max(diagH) > 0 else 1.0
            s = 1.0 / scale
            # the face: atoms on a bound that a short projected-gradient step keeps there
            y = self._project_subset(x - s * g, x, atoms, blocks)
            eps = min(1e-6, float(rc[live].max()))
            # (an atom stays fixed only if neither a short nor a unit step moves it off)
            at_lo = (x - st.lo <= eps) & (y - st.lo <= eps) & (pgx - st.lo <= eps)
            at_hi = (st.hi - x <= eps) & (st.hi - y <= eps) & (st.hi - pgx <= eps)
            fixed = at_lo | at_hi | (st.hi - st.lo <= 1e-12)
            fc = self._per_comp_rows(x, zp, rows, atoms)
            active = live[comp]
            d, d0 = self._newton_direction(H, g, x, y, active, fixed, scale)
            a = self._line_min(x, g, d, live)
            xn, ok = self._step(x, g, fc, d, a, live)
            rest = live & ~ok
            if rest.any() and d0 is not None:  # the plain face Newton step, cut at the first bound
                a = self._line_min(x, g, d0, rest)
                x0n, ok0 = self._step(x, g, fc, d0, a, rest)
                xn = np.where(ok0[comp], x0n, xn)
                ok |= ok0
                rest &= ~ok0
            if rest.any():  # a projected-gradient chord where Newton did not descend
                method = "newton+gradient"
                dg = np.where(rest[comp], pgx - x, 0.0)
                a = self._line_min(x, g, dg, rest, amax_cap=1.0)
                xg, ok2 = self._step(x, g, fc, dg, a, rest)
                xn = np.where(ok2[comp], xg, xn)
                ok |= ok2
                rest &= ~ok2
            live &= ~rest | (rc > 1e3 * tol)  # stalled within rounding of the optimum
            x = xn
            # update the energy terms of the components that moved
            if len(rows):
                z = self.Aq[rows] @ x + self.cq[rows]
                zp[rows] = np.where(self.hq[rows], np.maximum(z, 0.0), z)
            if len(atoms):
                g[atoms] = self.AqT[atoms] @ (2.0 * self.wq * zp) + self.g_lin[atoms]
        f = self.value(x)
        res = float(rc.max()) if nc else 0.0
        return MapResult(x, f, it, res, not live.any() or res <= tol, time.perf_counter() - t0, method)

    def _project_subset(self, y: np.ndarray, x: np.ndarray, atoms: np.ndarray, blocks: np.ndarray) -> np.ndarray:
        """``x`` with the atoms of the live components replaced by the projection of ``y``."""
        out = x.copy()
        if len(atoms):
            out[atoms] = np.clip(y[atoms], self.st.lo[atoms], self.st.hi[atoms])
        if len(blocks):
            self.proj.project_blocks(y, out, blocks)
        return out

    def _per_comp_rows(self, x, zp, rows, atoms) -> np.ndarray:
        nc = self.n_comp
        fc = np.bincount(self.comp_q[rows], weights=self.wq[rows] * zp[rows] * zp[rows], minlength=nc)
        if len(self.l_rows) and len(atoms):
            fc += np.bincount(self.comp[atoms], weights=self.g_lin[atoms] * x[atoms], minlength=nc)
        return fc

    def _line_min(self, x, g, d, comps, amax_cap=np.inf):
        """Exact minimisation of the energy along ``x + α d``, per component in
        ``comps`` (bool [n_comp]), over the feasible ``α ∈ [0, α_max]``.

        Along a line the energy is piecewise quadratic in ``α``; its derivative is
        piecewise linear and non-decreasing, so a bracketed Newton iteration on it
        finds the minimiser exactly after a few steps. Returns ``α`` per component
        (0 where ``d`` is not a descent direction)."""
        comp, nc, st = self.comp, self.n_comp, self.st
        alpha = np.zeros(nc)
        atoms = np.flatnonzero(comps[comp])
        if not len(atoms):
            return alpha
        ca = comp[atoms]
        da, xa = d[atoms], x[atoms]
        slope0 = np.bincount(ca, weights=g[atoms] * da, minlength=nc)
        # a descent direction, and not one (numerically) orthogonal to the gradient
        gn = np.sqrt(np.bincount(ca, weights=g[atoms] ** 2, minlength=nc))
        dn = np.sqrt(np.bincount(ca, weights=da ** 2, minlength=nc))
        desc = comps & (slope0 < -1e-10 * gn * dn)
        if not desc.any():
            return alpha
        # the largest feasible step: bounds, and <= sums that are not tight
        with np.errstate(divide="ignore", invalid="ignore"):
            room = np.where(da > 0, (st.hi[atoms] - xa) / da, np.where(da < 0, (st.lo[atoms] - xa) / da, np.inf))
        room = np.maximum(room, 0.0)
        amax = np.full(nc, amax_cap)
        np.minimum.at(amax, ca, room)
        if st.n_blocks:
            inb = np.flatnonzero((st.block >= 0) & comps[comp])
            if len(inb):
                b = st.block[inb]
                bs = np.bincount(b, weights=x[inb], minlength=st.n_blocks)
                bd = np.bincount(b, weights=d[inb], minlength=st.n_blocks)
                with np.errstate(divide="ignore", invalid="ignore"):
                    lim = np.where(~st.eq & (bd > 1e-15), np.maximum(st.rhs - bs, 0.0) / bd, np.inf)
                np.minimum.at(amax, self.block_comp, lim)
        rows = np.flatnonzero(desc[self.comp_q])
        Aq = self.Aq[rows]
        z = Aq @ x + self.cq[rows]
        sd = Aq @ d
        keep = sd != 0
        rows, z, sd = rows[keep], z[keep], sd[keep]
        w2 = 2.0 * self.wq[rows]
        hq = self.hq[rows]
        crow = self.comp_q[rows]
        clin = np.bincount(ca, weights=self.g_lin[atoms] * da, minlength=nc) if len(self.l_rows) else np.zeros(nc)

        def deriv(a):
            zz = z + sd * a[crow]
            act = ~hq | (zz > 0)
            f1 = np.bincount(crow, weights=np.where(act, w2 * sd * zz, 0.0), minlength=nc) + clin
            f2 = np.bincount(crow, weights=np.where(act, w2 * sd * sd, 0.0), minlength=nc)
            return f1, f2

        lo = np.zeros(nc)
        hi = np.where(desc, amax, 0.0)
        fin = np.isfinite(hi)
        # an unbounded step: grow until the derivative turns non-negative (or give up)
        if not fin.all():
            hi = np.where(fin, hi, 1.0)
            for _ in range(60):
                f1, _ = deriv(hi)
                grow = desc & ~fin & (f1 < 0)
                if not grow.any():
                    break
                hi = np.where(grow, hi * 4.0, hi)
        f1h, _ = deriv(hi)
        at_end = desc & (f1h <= 0)
        a = np.where(desc, np.minimum(1.0, hi), 0.0)
        todo = desc & ~at_end
        for _ in range(60):
            if not todo.any():
                break
            f1, f2 = deriv(a)
            lo = np.where(todo & (f1 < 0), a, lo)
            hi = np.where(todo & (f1 > 0), a, hi)
            done = todo & (np.abs(f1) <= 1e-14 * (1.0 + np.abs(slope0)))
            with np.errstate(divide="ignore", invalid="ignore"):
                newton = a - f1 / f2
            inside = (f2 > 0) & (newton > lo) & (newton < hi)
            nxt = np.where(inside, newton, 0.5 * (lo + hi))
            tight = (hi - lo) <= 1e-15 * np.maximum(hi, 1e-300)
            done |= todo & tight
            a = np.where(todo & ~done, nxt, a)
            todo &= ~done
        alpha = np.where(at_end, hi, np.where(desc, a, 0.0))
        return alpha

    def _step(self, x, g, fc, d, alpha, comps):
        """``x + α d`` on ``comps`` where it lowers the energy; the new point and the
        components that moved."""
        comp, nc = self.comp, self.n_comp
        use = comps & (alpha > 0)
        if not use.any():
            return x, use
        xt = x + np.where(use, alpha, 0.0)[comp] * d
        xt = np.clip(xt, self.st.lo, self.st.hi)
        atoms = np.flatnonzero(use[comp])
        rows = np.flatnonzero(use[self.comp_q])
        z = self.Aq[rows] @ xt + self.cq[rows]
        zp = np.where(self.hq[rows], np.maximum(z, 0.0), z)
        ft = np.bincount(self.comp_q[rows], weights=self.wq[rows] * zp * zp, minlength=nc)
        if len(self.l_rows):
            ft += np.bincount(comp[atoms], weights=self.g_lin[atoms] * xt[atoms], minlength=nc)
        good = use & (ft <= fc + 1e-12 * np.abs(fc))
        xn = np.where(good[comp], xt, x)
        return xn, good

    def _newton_direction(self, H, g, x, y, active, fixed, scale, rounds: int = 4):
        """Newton direction on the face; free atoms whose step crosses a bound are
        moved onto it and the rest re-solved (up to ``rounds`` times), so that the
        step rarely needs the projection (which would bend it). Returns that direction
        and the first round's (the plain face Newton step), or ``None`` when equal."""
        st = self.st
        n = self.n
        d = np.zeros(n)
        fixed = fixed.copy()
        delta = 1e-10 * H.diagonal() + 1e-12 * scale  # a tiny ridge for the flat directions
        tight = None
        if st.n_blocks:
            tight = st.eq | ((self.E @ x >= st.rhs - 1e-9) & (self.E @ y >= st.rhs - 1e-9))
        Hc = H.tocsr()
        first = None
        for _ in range(rounds):
            free = np.flatnonzero(active & ~fixed)
            nf = len(free)
            if not nf:
                break
            d[free] = 0.0
            rhs_x = -g[free] - (Hc[free] @ d if d.any() else 0.0)
            Hff = Hc[free][:, free]
            K11 = Hff + sp.diags(delta[free], format="csr")
            blocks = st.block[free]
            inb = blocks >= 0
            if tight is not None:
                inb &= tight[np.maximum(blocks, 0)]
            if inb.any():
                used, rows = np.unique(blocks[inb], return_inverse=True)
                Ef = sp.csr_matrix((np.ones(int(inb.sum())), (rows, np.flatnonzero(inb))), shape=(len(used), nf))
                moved = np.bincount(np.maximum(st.block, 0), weights=np.where(st.block >= 0, d, 0.0),
                                    minlength=st.n_blocks)
                K = sp.bmat([[K11, Ef.T], [Ef, None]], format="csc")
                rhs = np.concatenate([rhs_x, -moved[used]])
            else:
                K = K11.tocsc()
                rhs = rhs_x
            try:
                sol = spla.spsolve(K, rhs)
            except Exception:  # noqa: BLE001 - singular: a gradient step instead
                sol = None
            if sol is None or not np.all(np.isfinite(sol)):
                d[free] = -g[free] / scale
                break
            d[free] = sol[:nf]
            if first is None:
                first = d.copy()
            xn = x[free] + d[free]
            over = xn > st.hi[free] + 1e-12
            under = xn < st.lo[free] - 1e-12
            cross = over | under
            if not cross.any():
                break
            j = free[cross]
            d[j] = np.clip(xn[cross], st.lo[j], st.hi[j]) - x[j]
            fixed[j] = True
        if first is not None and np.array_equal(first, d):
            first = None
        return d, first
