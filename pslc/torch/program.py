"""A ground program as an affine function of one closed predicate's values (no torch here).

The program of a :class:`~pslc.pipeline.Compiled` folds every observed atom into the
constants. To vary one closed predicate ``X`` (the network's ``PRIOR``), its observed
atoms are grounded **once** as if they were targets, then their columns are moved out of
the matrices:

    potential i:   a_i·x + c_i + p_i·v        constraint j:   g_j·x (= | ≤) b_j - q_j·v

where ``v`` are ``X``'s values (one per observed row, in the order of
:attr:`ParametricProgram.inputs`). Ground rules that the grounder drops because an
observed body atom is 0 (or a negated one 1) are kept, so the program is right for every
``v``, not only for the data's. At construction the parametrised program at the data's
values is checked against the original grounding (objective differences and constraint
violations at seeded random points), so nothing the grounder does differently for targets
goes unnoticed (PSL731).

A batch of ``B`` value vectors is one program of ``B`` independent copies (block-diagonal
matrices), solved by :func:`pslc.backend.solve.solve_program` exactly as ``pslc infer``
solves a program: independent blocks, hinge screening. An optional proximal term
``ρ/2 ‖x - ½‖²`` (a squared linear potential per target atom, weight ``ρ/2``) makes the MAP
state unique.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import scipy.sparse as sp

from pslc.data.database import AtomRows, ObjectDatabase, PredicateData
from pslc.diagnostics import Diagnostic
from pslc.errors import DataError
from pslc.ground.grounder import GroundConfig, ground
from pslc.ground.program import AtomTable, GroundProgram
from pslc.learn.implicit import Constraints, Potentials

PROX_ANCHOR = 0.5


def _error(code: str, message: str, help: str) -> DataError:
    return DataError(Diagnostic(code, message, help=help))


def _open_copy(db: ObjectDatabase, name: str) -> ObjectDatabase:
    """``db`` with the observed rows of ``name`` turned into targets (nothing else copied)."""
    pd = db.predicates[name]
    preds = dict(db.predicates)
    obs = pd.observed
    preds[name] = PredicateData(name, pd.arity, AtomRows.empty(pd.arity),
                                AtomRows(obs.args, np.full(len(obs), np.nan), obs.path, obs.lines),
                                AtomRows.empty(pd.arity))
    out = ObjectDatabase(db.constants, db.index, preds)
    return out


@dataclass
class ParametricProgram:
    """The program of ``compiled`` as a function of predicate ``name``'s values."""

    base: GroundProgram  # the original program (targets, rules, model)
    name: str
    pots: Potentials  # rows with at least one target atom; w = 0 (weights come per call)
    pot_rule: np.ndarray
    pot_param: sp.csr_matrix  # p_i
    cons: Constraints
    con_rule: np.ndarray
    con_param: sp.csr_matrix  # q_j
    inputs: list[tuple[str, ...]]  # X's rows, in input order
    values: np.ndarray  # X's observed values in the data
    bindings: tuple  # (pot_binding, con_binding, bindings) of the rows, for messages

    @property
    def n_targets(self) -> int:
        return self.base.n_atoms

    @property
    def n_inputs(self) -> int:
        return len(self.inputs)

    @classmethod
    def build(cls, compiled, name: str, *, check: bool = True) -> ParametricProgram:
        prog: GroundProgram = compiled.program
        db, model = prog.database, prog.model
        key = name.upper()
        if key not in {p.name for p in model.predicates}:
            raise _error("PSL730", f"the model has no predicate `{name}`",
                         "name a predicate that the rules use: "
                         + ", ".join(sorted(p.name for p in model.predicates)))
        pd = db.predicates.get(key)
        if pd is None or not len(pd.observed) or len(pd.targets):
            state = "has targets (it is open)" if pd is not None and len(pd.targets) else "has no observed atoms"
            raise _error("PSL730", f"`{key}` {state}: the layer's input must be a closed predicate "
                         "with observed atoms in the data", "list the input's atoms as observations "
                         "(their values are the default input)")
        rows = pd.observed.args
        if len(np.unique(rows, axis=0)) != len(rows):
            raise _error("PSL730", f"`{key}` has duplicate observed atoms",
                         "give each atom of the input predicate once")
        full = ground(model, _open_copy(db, key), GroundConfig(missing_targets="drop"))
        sl = full.atoms.block(key)
        cols = np.arange(full.n_atoms)
        is_in = (cols >= sl.start) & (cols < sl.stop)
        out_cols, in_cols = np.flatnonzero(~is_in), np.flatnonzero(is_in)
        _check_atoms(prog, full, out_cols)
        # input order: the data's row order (the grounder sorted the targets)
        grounded_rows = full.atoms.args[full.atoms.names.index(key)]
        order = _match_rows(rows, grounded_rows, len(db.constants))
        in_cols = in_cols[order]
        P = full.pot_matrix.tocsc()
        A, Pp = P[:, out_cols].tocsr(), P[:, in_cols].tocsr()
        keep = np.flatnonzero(np.diff(A.indptr) > 0)
        C = full.con_matrix.tocsc()
        G, Q = C[:, out_cols].tocsr(), C[:, in_cols].tocsr()
        keep_c = np.flatnonzero(np.diff(G.indptr) > 0)
        pots = Potentials(A[keep], full.pot_constant[keep], full.pot_power[keep], full.pot_hinge[keep],
                          np.zeros(len(keep)))
        cons = Constraints(G[keep_c], full.con_rhs[keep_c], full.con_sense[keep_c])
        consts = db.constants
        inputs = [tuple(consts[j] for j in r) for r in rows]
        out = cls(prog, key, pots, full.pot_rule[keep], Pp[keep], cons, full.con_rule[keep_c], Q[keep_c],
                  inputs, pd.observed.values.astype(np.float64),
                  (full.pot_binding[keep], full.con_binding[keep_c], full.bindings))
        if check:
            out.check_against(compiled)
        return out

    # -- one or several value vectors -----------------------------------------------------
    def stacked(self, values: np.ndarray, weights: np.ndarray, prox: float = 0.0) -> GroundProgram:
        """The block-diagonal program of ``B`` copies for ``values`` ``[B, n_inputs]``; rule
        ``weights`` (NaN for hard rules). The proximal rows get the extra rule index
        ``len(weights)``; solve it with ``stacked_weights``."""
        B = values.shape[0]
        n = self.n_targets
        eye = sp.identity(B, format="csr")
        A = sp.kron(eye, self.pots.A, format="csr")
        c = (self.pots.c[None, :] + (self.pot_param @ values.T).T).ravel()
        power, hinge = np.tile(self.pots.power, B), np.tile(self.pots.hinge, B)
        rule = np.tile(self.pot_rule, B)
        pot_b, con_b, bindings = self.bindings
        binding = np.tile(pot_b, B)
        if prox > 0:
            A = sp.vstack([A, sp.identity(B * n, format="csr")], format="csr")
            c = np.concatenate([c, np.full(B * n, -PROX_ANCHOR)])
            power = np.concatenate([power, np.full(B * n, 2, dtype=power.dtype)])
            hinge = np.concatenate([hinge, np.zeros(B * n, dtype=bool)])
            rule = np.concatenate([rule, np.full(B * n, len(weights), dtype=rule.dtype)])
            binding = np.concatenate([binding, np.zeros(B * n, dtype=binding.dtype)])
        C = sp.kron(eye, self.cons.C, format="csr")
        b = (self.cons.b[None, :] - (self.con_param @ values.T).T).ravel()
        base = self.base
        atoms = AtomTable(["BATCH"], [np.zeros((B * n, 0), dtype=np.int32)], np.array([0, B * n], dtype=np.int64))
        return replace(base, atoms=atoms, pot_matrix=A, pot_constant=c, pot_rule=rule.astype(np.int32),
                       pot_power=power.astype(np.int8), pot_hinge=hinge, pot_binding=binding,
                       con_matrix=C, con_rhs=b, con_sense=np.tile(self.cons.sense, B),
                       con_rule=np.tile(self.con_rule, B), con_binding=np.tile(con_b, B), bindings=bindings,
                       weights=np.append(weights, prox / 2.0), timings={})

    def check_against(self, compiled, points: int = 3, seed: int = 0) -> None:
        """The parametrised program at the data's values equals the grounding (PSL731)."""
        prog = compiled.program
        w = np.nan_to_num(compiled.weights)
        pots = replace(self.pots, c=self.pots.c + self.pot_param @ self.values, w=w[self.pot_rule])
        b = self.cons.b - self.con_param @ self.values
        rng = np.random.default_rng(seed)
        xs = rng.random((points + 1, self.n_targets))
        mine = np.array([pots.objective(x) for x in xs])
        theirs = np.array([prog.objective(x, w) for x in xs])
        dm, dt = mine[1:] - mine[0], theirs[1:] - theirs[0]
        ok = np.allclose(dm, dt, rtol=1e-9, atol=1e-9 * max(1.0, float(np.abs(theirs).max())))
        for x in xs:
            if not ok:
                break
            res = self.cons.C @ x - b
            v_mine = np.sort(np.where(self.cons.sense == 0, np.abs(res), np.maximum(res, 0.0)))
            v_theirs = np.sort(prog.constraint_violation(x))
            nz_m, nz_t = v_mine[v_mine > 1e-12], v_theirs[v_theirs > 1e-12]
            ok = len(nz_m) == len(nz_t) and np.allclose(nz_m, nz_t, rtol=1e-9, atol=1e-12)
        if not ok:
            raise _error("PSL731", f"with `{self.name}` as the layer's input the program differs from "
                         "the data's grounding", f"a rule uses atoms of `{self.name}` that the data "
                         "does not list (closed-world 0); list them as observations with value 0")


def _check_atoms(prog: GroundProgram, full: GroundProgram, out_cols: np.ndarray) -> None:
    names = [n for n in full.atoms.names]
    ok = len(out_cols) == prog.n_atoms and prog.atoms.names == names
    if ok:
        for k, name in enumerate(names):
            if len(prog.atoms.args[k]) and not np.array_equal(prog.atoms.args[k], full.atoms.args[k]):
                ok = False
    if not ok:  # pragma: no cover - the grounder lists targets the same way for both
        raise _error("PSL731", "the layer's program lists other target atoms than the grounding",
                     "report this as a bug")


def _match_rows(wanted: np.ndarray, have: np.ndarray, radix: int) -> np.ndarray:
    """Positions in ``have`` of each row of ``wanted`` (both int id matrices, rows unique)."""
    def key(rows):
        k = np.zeros(len(rows), dtype=object)
        for j in range(rows.shape[1]):
            k = k * radix + rows[:, j].astype(object)
        return k

    kh, kw = key(have), key(wanted)
    order = np.argsort(kh)
    pos = np.searchsorted(kh[order], kw)
    return order[pos]
