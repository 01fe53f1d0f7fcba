"""Exports of a compiled program: a cvxpy problem, and the conic data with an atom index.

cvxpy is imported only by :func:`to_cvxpy`.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import scipy.sparse as sp

from pslc.backend.conic import ConicProgram, InverseData
from pslc.ground.program import EQ, GroundProgram
from pslc.outputs import atomic_file, write_atomic

REQUIRED_MODULES = ("cvxpy",)


def to_cvxpy(prog: GroundProgram, weights: np.ndarray | None = None):
    """The MAP problem as a ``cvxpy.Problem`` over ``x`` (the target atoms).

    Returns:
        (problem, x): solve with ``problem.solve()``; ``problem.value`` is the
        objective Σ w·φ^p, ``x.value`` the atom values in atom-table order.
    """
    import cvxpy as cp

    w = prog.weights if weights is None else np.asarray(weights, dtype=np.float64)
    n = prog.n_atoms
    x = cp.Variable(n, name="x")
    terms = []
    wr = np.nan_to_num(w[prog.pot_rule])
    for hinge in (True, False):
        for power in (1, 2):
            rows = np.flatnonzero((prog.pot_hinge == hinge) & (prog.pot_power == power))
            if not len(rows):
                continue
            expr = prog.pot_matrix[rows] @ x + prog.pot_constant[rows]
            if hinge:
                expr = cp.pos(expr)
            terms.append(wr[rows] @ (cp.square(expr) if power == 2 else expr))
    cons = [x >= 0, x <= 1]
    eq = np.flatnonzero(prog.con_sense == EQ)
    le = np.flatnonzero(prog.con_sense != EQ)
    if len(eq):
        cons.append(prog.con_matrix[eq] @ x == prog.con_rhs[eq])
    if len(le):
        cons.append(prog.con_matrix[le] @ x <= prog.con_rhs[le])
    objective = cp.Minimize(cp.sum(cp.hstack(terms)) if terms else 0)
    return cp.Problem(objective, cons), x


def atom_index(prog: GroundProgram) -> list[dict]:
    """One entry per variable column of the conic program that is an atom."""
    out = []
    consts = prog.database.constants
    for k, name in enumerate(prog.atoms.names):
        off = int(prog.atoms.offsets[k])
        for i, row in enumerate(prog.atoms.args[k]):
            out.append({"column": off + i, "predicate": name, "args": [consts[j] for j in row]})
    return out


def conic_arrays(prog: GroundProgram, cp_: ConicProgram, inv: InverseData) -> dict[str, np.ndarray]:
    """Arrays of the conic program and its inverse data (for ``np.savez``)."""
    P, A = sp.csc_matrix(cp_.P), sp.csc_matrix(cp_.A)
    names = np.asarray(prog.atoms.names)
    pred_of_atom = np.repeat(np.arange(len(names)), np.diff(prog.atoms.offsets))
    args = [prog.atoms.args[k] for k in range(len(names))]
    width = max((a.shape[1] for a in args), default=0)
    atom_args = np.full((prog.n_atoms, width), -1, dtype=np.int32)
    for k, a in enumerate(args):
        atom_args[prog.atoms.offsets[k]:prog.atoms.offsets[k + 1], :a.shape[1]] = a
    return {
        "P_data": P.data, "P_indices": P.indices, "P_indptr": P.indptr, "P_shape": np.array(P.shape),
        "q": cp_.q, "A_data": A.data, "A_indices": A.indices, "A_indptr": A.indptr,
        "A_shape": np.array(A.shape), "b": cp_.b, "zero_cone": np.array(cp_.n_zero),
        "nonneg_cone": np.array(cp_.n_nonneg), "objective_offset": np.array(cp_.objective_offset),
        "n_atoms": np.array(prog.n_atoms), "atom_predicate": pred_of_atom.astype(np.int32),
        "atom_args": atom_args, "predicate_names": names, "constants": np.asarray(prog.database.constants),
        "slack_of_potential": inv.slack_of_potential, "potential_rule": prog.pot_rule,
        "constraint_rule": prog.con_rule, "weights": prog.weights,
    }


def write_npz(path: Path, prog: GroundProgram, cp_: ConicProgram, inv: InverseData) -> None:
    """``path`` exactly (no ``.npz`` appended), replaced in one step (:func:`pslc.outputs.atomic_file`)."""
    with atomic_file(path, what="compiled program") as fh:
        np.savez_compressed(fh, **conic_arrays(prog, cp_, inv))


def write_json(path: Path, prog: GroundProgram, cp_: ConicProgram, inv: InverseData) -> None:
    P, A = sp.coo_matrix(cp_.P), sp.coo_matrix(cp_.A)
    doc = {
        "form": "minimize 1/2 z'Pz + q'z subject to Az + s = b, s in {0}^zero_cone x R+^nonneg_cone",
        "n_vars": cp_.n_vars, "n_atoms": prog.n_atoms,
        "P": {"shape": list(P.shape), "row": P.row.tolist(), "col": P.col.tolist(), "data": P.data.tolist()},
        "q": cp_.q.tolist(),
        "A": {"shape": list(A.shape), "row": A.row.tolist(), "col": A.col.tolist(), "data": A.data.tolist()},
        "b": cp_.b.tolist(), "zero_cone": cp_.n_zero, "nonneg_cone": cp_.n_nonneg,
        "objective_offset": cp_.objective_offset,
        "atoms": atom_index(prog),
        "rules": [{"index": r.index, "line": prog.model.rule_line(r), "weight": r.weight}
                  for r in prog.model.rules],
        "potential_rule": prog.pot_rule.tolist(), "constraint_rule": prog.con_rule.tolist(),
    }
    write_atomic(path, json.dumps(doc), what="compiled program")


CVXPY_SCRIPT = '''"""Rebuild the MAP problem exported by `pslc compile --to cvxpy` and solve it."""
from pathlib import Path

import numpy as np
import scipy.sparse as sp
import cvxpy as cp

# the data file lies beside this script, wherever it is run from
d = np.load(Path(__file__).resolve().with_name({npz!r}), allow_pickle=False)
P = sp.csc_matrix((d["P_data"], d["P_indices"], d["P_indptr"]), shape=tuple(d["P_shape"]))
A = sp.csc_matrix((d["A_data"], d["A_indices"], d["A_indptr"]), shape=tuple(d["A_shape"]))
P = P + sp.triu(P, 1).T  # the file stores the upper triangle
z = cp.Variable(P.shape[0])
k = int(d["zero_cone"])
cons = []
if k:
    cons.append(A[:k] @ z == d["b"][:k])
cons.append(A[k:] @ z <= d["b"][k:])
problem = cp.Problem(cp.Minimize(0.5 * cp.quad_form(z, cp.psd_wrap(P)) + d["q"] @ z), cons)

if __name__ == "__main__":
    problem.solve()
    print("objective", problem.value + float(d["objective_offset"]))
'''


def write_cvxpy(path: Path, prog: GroundProgram, cp_: ConicProgram, inv: InverseData) -> Path:
    """Write ``path`` (a Python script) and ``path.npz`` beside it; returns the npz path."""
    npz = path.with_suffix(".npz")
    write_npz(npz, prog, cp_, inv)
    write_atomic(path, CVXPY_SCRIPT.format(npz=npz.name), what="cvxpy script")
    return npz
