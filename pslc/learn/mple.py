"""Maximum pseudo-likelihood (the reference 2.x ``MaxPseudoLikelihood``), with the
conditional expectations integrated deterministically instead of sampled.

The pseudo-likelihood is a product of 1-D conditionals of the HL-MRF, each along one
*unit* direction ``v`` through the truth ``y``: ``p(t | rest) ∝ exp(-E(y + t v))`` over
the interval of ``t`` that keeps ``y + t v`` feasible. Its gradient is that of the
likelihood with ``E[Φ]`` taken under these conditionals, so MPLE runs the same
voted-perceptron steps as MLE (:func:`pslc.learn.mle.voted_perceptron`).

**Units.** An atom in no hard constraint gives the unit ``v = e_j`` over
``[lo_j, hi_j]``. An atom in a sum constraint ``Σ_{j∈S} x_j = r`` cannot move alone (its
conditional is a point), which is why the reference's ``ConstraintBlocker`` samples the
whole block uniformly over its simplex. Here a block gives instead one unit per edge of
its simplex, ``v = e_j - e_k`` (moving mass between two atoms, the rest fixed): each is
an exact 1-D conditional of the model, so their product is a composite (pairwise)
pseudo-likelihood of the block. A block of more than 8 atoms uses only the edges
through its atom of largest truth. A ``≤`` block also gives each atom's own unit, up to
the block's slack. Edges of zero width (both atoms at bounds that stop the move, e.g.
two classes that are both 0 in a one-hot truth) carry no information and are dropped.
``mple_blocks="sampled"`` uses the reference's scheme instead (uniform samples on each
block's simplex, ``max(10·|block|, 150)`` of them, redrawn each step from ``seed``).

**Integration.** Along a unit the energy is piecewise quadratic in ``t``: every
potential touching the unit is ``w·max(0, z + s t)^p``, so the breakpoints
``t = -z/s`` cut the interval into pieces on which ``E(t) = α t² + β t + γ``. Each
piece is integrated by 24-point Gauss–Legendre quadrature restricted to where
``E ≤ min E + 36`` (outside, ``exp(-E)`` is below ``2e-16`` of the peak); the
integrand there is an entire function whose exponent varies by at most 36, for which
this rule is accurate to ~1e-13 relative (a test checks 1e-10 against adaptive
quadrature). This gives each piece's mass and first two
moments; ``E[Φ_i]`` for a potential is then a sum over the contiguous range of pieces
on which it is active (prefix sums). The breakpoints, pieces and their order depend
only on the truth, so they are built once; a learning step recomputes the
coefficients, the quadrature and the sums. Nothing is random.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from pslc.diagnostics import Diagnostic
from pslc.errors import DataError
from pslc.learn.config import LearnConfig
from pslc.learn.mapsolve import Unsupported, block_structure
from pslc.learn.mle import voted_perceptron
from pslc.learn.problem import LearningProblem
from pslc.learn.result import Callback, LearnResult

N_NODES = 24
SUPPORT = 36.0  # integrate where E <= min E + SUPPORT (exp(-36) = 2e-16)
_NODES, _WEIGHTS = np.polynomial.legendre.leggauss(N_NODES)


def _units(st, x0: np.ndarray, labelled: np.ndarray, max_full: int = 8):
    """Unit directions (as (atom_plus, atom_minus) pairs, minus = -1 for a single
    atom) with their intervals [L, U]."""
    plus, minus, L, U = [], [], [], []
    lo, hi = st.lo, st.hi
    single = np.flatnonzero((st.block < 0) & labelled & (hi - lo > 1e-12))
    plus.append(single)
    minus.append(np.full(len(single), -1))
    L.append(lo[single] - x0[single])
    U.append(hi[single] - x0[single])
    if st.n_blocks:
        inb = np.flatnonzero(st.block >= 0)
        order = inb[np.argsort(st.block[inb], kind="stable")]
        bid = st.block[order]
        cuts = np.flatnonzero(np.diff(bid)) + 1
        groups = np.split(order, cuts)
        pj, pk = [], []
        le_atoms = []
        for gr in groups:
            gr = gr[labelled[gr]]
            if len(gr) == 0:
                continue
            b = int(st.block[gr[0]])
            if not st.eq[b]:
                le_atoms.append(gr)
            if len(gr) < 2:
                continue
            if len(gr) <= max_full:
                a, c = np.triu_indices(len(gr), 1)
                pj.append(gr[a])
                pk.append(gr[c])
            else:
                top = gr[np.argmax(x0[gr])]
                rest = gr[gr != top]
                pj.append(np.full(len(rest), top))
                pk.append(rest)
        if pj:
            j = np.concatenate(pj)
            k = np.concatenate(pk)
            lo_t = np.maximum(lo[j] - x0[j], x0[k] - hi[k])
            hi_t = np.minimum(hi[j] - x0[j], x0[k] - lo[k])
            plus.append(j)
            minus.append(k)
            L.append(lo_t)
            U.append(hi_t)
        if le_atoms:
            j = np.concatenate(le_atoms)
            bsum = np.bincount(st.block[inb], weights=x0[inb], minlength=st.n_blocks)
            slack = st.rhs[st.block[j]] - bsum[st.block[j]]
            plus.append(j)
            minus.append(np.full(len(j), -1))
            L.append(lo[j] - x0[j])
            U.append(np.minimum(hi[j] - x0[j], np.maximum(slack, 0.0)))
    plus = np.concatenate(plus).astype(np.int64)
    minus = np.concatenate(minus).astype(np.int64)
    L = np.concatenate(L)
    U = np.concatenate(U)
    keep = U - L > 1e-12
    return plus[keep], minus[keep], L[keep], U[keep]


class PseudoLikelihood:
    """The pieces of every unit's conditional, built once for a base point ``x0``."""

    def __init__(self, prog, st, x0: np.ndarray, labelled: np.ndarray, n_rules: int):
        self.n_rules = n_rules
        plus, minus, L, U = _units(st, x0, labelled)
        self.n_units = nu = len(plus)
        n = prog.n_atoms
        rows = np.concatenate([plus, minus[minus >= 0]])
        cols = np.concatenate([np.arange(nu), np.flatnonzero(minus >= 0)])
        vals = np.concatenate([np.ones(nu), -np.ones(int((minus >= 0).sum()))])
        V = sp.csc_matrix((vals, (rows, cols)), shape=(n, nu))
        A = prog.pot_matrix.tocsr()
        z0 = A @ x0 + prog.pot_constant
        S = (A @ V).tocoo()
        m = np.abs(S.data) > 1e-15
        pi, pu, s = S.row[m].astype(np.int64), S.col[m].astype(np.int64), S.data[m]
        z = z0[pi]
        hinge = prog.pot_hinge[pi]
        p2 = prog.pot_power[pi] == 2
        self.pair_rule = prog.pot_rule[pi].astype(np.int64)
        self.pair_unit = pu
        # unweighted coefficients of phi in t: (t^2, t, 1)
        self.phi = np.stack([np.where(p2, s * s, 0.0), np.where(p2, 2 * z * s, s), np.where(p2, z * z, z)], axis=1)
        # observed incompatibility (t = 0)
        zz = np.where(hinge, np.maximum(z, 0.0), z)
        self.phi0 = np.where(p2, zz * zz, zz)
        Lp, Up = L[pu], U[pu]
        with np.errstate(divide="ignore", invalid="ignore"):
            tb = np.where(hinge, -z / s, 0.0)
        pos = s > 0
        always = ~hinge | (pos & (tb <= Lp)) | (~pos & (tb >= Up))
        event = hinge & (tb > Lp) & (tb < Up)
        base = always | (event & ~pos)  # active at the left end of the interval
        self.base = base
        # events sorted by (unit, t)
        ev = np.flatnonzero(event)
        order = np.lexsort((tb[ev], pu[ev]))
        ev = ev[order]
        self.ev = ev
        self.ev_unit = pu[ev]
        self.ev_t = tb[ev]
        self.ev_sign = np.where(pos[ev], 1.0, -1.0)  # +1 activates, -1 deactivates
        n_ev = np.bincount(self.ev_unit, minlength=nu)
        n_pieces = n_ev + 1
        self.piece_start = np.concatenate([[0], np.cumsum(n_pieces)[:-1]]).astype(np.int64)
        self.n_pieces = int(n_pieces.sum())
        self.piece_unit = np.repeat(np.arange(nu), n_pieces)
        ev_start = np.concatenate([[0], np.cumsum(n_ev)[:-1]]).astype(np.int64)
        self.ev_local = np.arange(len(ev)) - ev_start[self.ev_unit]  # event index within its unit
        # piece k of unit u spans [left, right]
        left = L[self.piece_unit].copy()
        right = U[self.piece_unit].copy()
        # piece (local e + 1) starts at event e; piece (local e) ends at event e
        left[self.piece_start[self.ev_unit] + self.ev_local + 1] = self.ev_t
        right[self.piece_start[self.ev_unit] + self.ev_local] = self.ev_t
        self.left, self.right = left, right
        # which piece each event's deactivation/activation refers to
        self.ev_piece = self.piece_start[self.ev_unit] + self.ev_local  # last piece before the event
        # per pair: for events, the local event index; piece ranges for E[Phi]
        self.pair_event = np.full(len(pi), -1, dtype=np.int64)
        self.pair_event[ev] = np.arange(len(ev))
        self.unit_last_piece = self.piece_start + n_pieces - 1
        # what depends on the weights only through sums per (unit, rule): sparse U x R
        nr = n_rules

        def per_unit_rule(mask, vals):
            idx = np.flatnonzero(mask)
            return sp.csr_matrix((vals[idx], (pu[idx], self.pair_rule[idx])), shape=(nu, nr))

        fixed = always & ~event
        self.base_mats = [per_unit_rule(base, self.phi[:, c]) for c in range(3)]
        self.fixed_mats = [per_unit_rule(fixed, self.phi[:, c]) for c in range(3)]
        self.e0_mat = per_unit_rule(np.ones(len(pi), dtype=bool), self.phi0)
        self.observed = np.bincount(self.pair_rule, weights=self.phi0, minlength=nr)
        self.ev_phi = self.phi[ev]
        self.ev_rule = self.pair_rule[ev]
        self.ev_pos = pos[ev]
        self.ev_first = self.piece_start[self.ev_unit] + self.ev_local + 1  # first piece after

    # -- one evaluation ----------------------------------------------------------------
    def expectations(self, w: np.ndarray):
        """``(E[Φ] per rule, Φ(truth) per rule, negative pseudo-log-likelihood per unit)``."""
        nu = self.n_units
        nr = self.n_rules
        if nu == 0:
            z = np.zeros(nr)
            return z, z.copy(), 0.0
        wr = np.nan_to_num(np.asarray(w, dtype=np.float64))
        base = np.stack([m @ wr for m in self.base_mats], axis=1)  # unit x 3
        delta = np.zeros((self.n_pieces, 3))
        if len(self.ev):
            delta[self.ev_first] = self.ev_phi * (wr[self.ev_rule] * np.where(self.ev_pos, 1.0, -1.0))[:, None]
        coef = np.cumsum(delta, axis=0)
        # subtract the cumulative sum carried over from earlier units
        start_cum = coef[self.piece_start] - delta[self.piece_start]
        coef = coef - start_cum[self.piece_unit] + base[self.piece_unit]
        al, be, ga = coef[:, 0], coef[:, 1], coef[:, 2]
        al = np.maximum(al, 0.0)
        a, b = self.left, self.right
        # minimum of the energy on each piece
        with np.errstate(divide="ignore", invalid="ignore"):
            vert = np.where(al > 0, -be / (2 * al), np.where(be > 0, a, b))
        tm = np.clip(vert, a, b)
        emin = al * tm * tm + be * tm + ga
        umin = np.full(nu, np.inf)
        np.minimum.at(umin, self.piece_unit, emin)
        keep = emin <= umin[self.piece_unit] + SUPPORT
        k = np.flatnonzero(keep & (b > a))
        al_k, be_k, ga_k, a_k, b_k, em_k = al[k], be[k], ga[k], a[k], b[k], emin[k]
        # the effective support: E(t) <= emin + SUPPORT
        lim = em_k + SUPPORT - ga_k
        lo_t, hi_t = a_k.copy(), b_k.copy()
        quad = al_k > 1e-300
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            disc = np.sqrt(np.maximum(be_k * be_k + 4 * al_k * lim, 0.0))
            r1 = (-be_k - disc) / (2 * al_k)
            r2 = (-be_k + disc) / (2 * al_k)
            lin_pos = (~quad) & (be_k > 0)
            lin_neg = (~quad) & (be_k < 0)
            lo_t = np.where(quad, np.maximum(a_k, r1), lo_t)
            hi_t = np.where(quad, np.minimum(b_k, r2), hi_t)
            hi_t = np.where(lin_pos, np.minimum(b_k, lim / np.where(lin_pos, be_k, 1.0)), hi_t)
            lo_t = np.where(lin_neg, np.maximum(a_k, lim / np.where(lin_neg, be_k, 1.0)), lo_t)
        lo_t = np.minimum(lo_t, tm[k])
        hi_t = np.maximum(hi_t, tm[k])
        half = 0.5 * (hi_t - lo_t)
        mid = 0.5 * (hi_t + lo_t)
        t = mid[:, None] + half[:, None] * _NODES[None, :]
        e = al_k[:, None] * t * t + be_k[:, None] * t + ga_k[:, None] - em_k[:, None]
        q = _WEIGHTS[None, :] * np.exp(-np.maximum(e, 0.0))
        sq = q.sum(axis=1)
        with np.errstate(divide="ignore"):
            logmass = np.log(sq * half) - em_k
        m1 = (q * t).sum(axis=1) / sq
        m2 = (q * t * t).sum(axis=1) / sq
        lm = np.full(self.n_pieces, -np.inf)
        lm[k] = logmass
        lmax = np.full(nu, -np.inf)
        np.maximum.at(lmax, self.piece_unit, lm)
        pr = np.exp(lm - lmax[self.piece_unit])
        zsum = np.bincount(self.piece_unit, weights=pr, minlength=nu)
        logz = lmax + np.log(zsum)
        pr = pr / zsum[self.piece_unit]
        M = np.zeros((self.n_pieces, 3))
        M[k, 0] = m2
        M[k, 1] = m1
        M[k, 2] = 1.0
        M *= pr[:, None]
        CM = np.cumsum(M, axis=0)
        start_cm = CM[self.piece_start] - M[self.piece_start]
        CM = CM - start_cm[self.piece_unit]  # prefix sums within each unit
        total = CM[self.unit_last_piece]  # per unit
        # E[Phi]: fixed pairs see the whole interval; an event pair a prefix or a suffix of pieces
        expected = np.zeros(nr)
        for c in range(3):
            expected += self.fixed_mats[c].T @ total[:, c]
        if len(self.ev):
            before = CM[self.ev_first - 1]
            act = np.where(self.ev_pos[:, None], total[self.ev_unit] - before, before)
            expected += np.bincount(self.ev_rule, weights=np.sum(self.ev_phi * act, axis=1), minlength=nr)
        observed = self.observed
        e0 = self.e0_mat @ wr
        nll = float(np.sum(e0 + logz)) / nu
        return expected, observed, nll


class SampledPseudoLikelihood:
    """The reference's scheme: uniform samples on each block (a single atom is a block
    of one), ``max(samples·|block|, 150)`` of them, redrawn on every call."""

    def __init__(self, prog, st, x0, labelled, n_rules, samples: int, seed: int):
        self.prog, self.x0, self.n_rules = prog, x0, n_rules
        self.rng = np.random.default_rng(seed)
        blocks = []
        single = np.flatnonzero((st.block < 0) & labelled & (st.hi - st.lo > 1e-12))
        for j in single:
            blocks.append((np.array([j]), None, st.lo[j], st.hi[j]))
        if st.n_blocks:
            inb = np.flatnonzero(st.block >= 0)
            order = inb[np.argsort(st.block[inb], kind="stable")]
            cuts = np.flatnonzero(np.diff(st.block[order])) + 1
            for gr in np.split(order, cuts):
                if not len(gr) or not labelled[gr].all():
                    continue
                b = int(st.block[gr[0]])
                if (st.lo[gr] != 0).any() or (st.hi[gr] != 1).any() or st.rhs[b] > 1 + 1e-12:
                    raise DataError(Diagnostic(
                        "PSL710", "sampled pseudo-likelihood supports only sum-to-one (or at most one) "
                        "blocks of [0, 1] atoms", help="use mple_blocks='edges'"))
                blocks.append((gr, bool(st.eq[b]), 0.0, float(st.rhs[b])))
        self.blocks = blocks
        self.samples = samples
        A = prog.pot_matrix.tocsc()
        self.A = A
        self.z0 = prog.pot_matrix @ x0 + prog.pot_constant

    def expectations(self, w: np.ndarray):
        prog, A = self.prog, self.A
        nr = self.n_rules
        wr = np.nan_to_num(w)
        expected = np.zeros(nr)
        observed = np.zeros(nr)
        nll = 0.0
        for atoms, eq, lo, hi in self.blocks:
            k = len(atoms)
            ns = max(self.samples * k, 150)
            if eq is None:
                smp = self.rng.uniform(lo, hi, size=(ns, 1))
            elif eq:
                smp = self.rng.dirichlet(np.ones(k), size=ns) * hi
            else:
                smp = self.rng.dirichlet(np.ones(k + 1), size=ns)[:, :k] * hi
            sub = A[:, atoms].tocsr()
            rows = np.flatnonzero(np.diff(sub.indptr) > 0)
            a = sub[rows].toarray()  # potentials x k
            base = self.z0[rows] - a @ self.x0[atoms]
            z = base[None, :] + smp @ a.T  # ns x p
            hinge = prog.pot_hinge[rows]
            zz = np.where(hinge[None, :], np.maximum(z, 0.0), z)
            phi = np.where((prog.pot_power[rows] == 2)[None, :], zz * zz, zz)
            rule = prog.pot_rule[rows]
            en = phi @ wr[rule]
            lw = -en
            lw -= lw.max()
            pw = np.exp(lw)
            pw /= pw.sum()
            ephi = pw @ phi
            expected += np.bincount(rule, weights=ephi, minlength=nr)
            z_obs = self.z0[rows]
            zo = np.where(hinge, np.maximum(z_obs, 0.0), z_obs)
            ph0 = np.where(prog.pot_power[rows] == 2, zo * zo, zo)
            observed += np.bincount(rule, weights=ph0, minlength=nr)
            nll += float(ph0 @ wr[rule]) + float(np.log(np.mean(np.exp(-en + en.min())))) - float(en.min())
        return expected, observed, nll / max(len(self.blocks), 1)


def learn_mple(problem: LearningProblem, config: LearnConfig, callback: Callback | None = None) -> LearnResult:
    """MaxPseudoLikelihood: voted-perceptron steps with ``E[Φ]`` under the
    pseudo-likelihood's conditionals at the truth."""
    prog = problem.program
    st = problem.fast.st if problem.fast is not None else block_structure(prog)
    if isinstance(st, Unsupported):
        raise DataError(Diagnostic(
            "PSL711", f"pseudo-likelihood needs hard constraints of the constraint blocker's shape: "
            f"{st.reason}", source=prog.model.source,
            span=prog.model.rules[0].span if prog.model.rules else None,
            help="every hard constraint must be a bound or a sum over atoms in no other sum "
                 "(the reference's ConstraintBlocker has the same restriction); use --method mle"))
    latent = not problem.labelled.all()
    T = problem.T
    cache = {}

    def build(theta):
        x0 = problem.latent_state(theta) if latent else problem.truth
        if config.mple_blocks == "sampled":
            return SampledPseudoLikelihood(prog, st, x0, problem.labelled, problem.n_rules,
                                           config.mple_samples, config.seed)
        return PseudoLikelihood(prog, st, x0, problem.labelled, problem.n_rules)

    def expected(theta):
        if latent or "pl" not in cache:
            cache["pl"] = build(theta)
        e, o, nll = cache["pl"].expectations(problem.rule_weights(theta))
        return np.asarray(T.T @ e).ravel(), np.asarray(T.T @ o).ravel(), nll

    return voted_perceptron(problem, config, expected, callback, "mple")
