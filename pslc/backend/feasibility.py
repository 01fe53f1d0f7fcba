"""Feasibility of the ground hard constraints, decided with an LP, and minimal conflicts.

The system is every ground hard constraint (``con_matrix x (= | <=) con_rhs``) and the
box ``0 <= x <= 1`` of the atoms they touch. Clarabel decides it with a zero objective;
when it is infeasible, its certificate ``y`` (``Aᵀy = 0``, ``bᵀy < 0``) names the rows
involved. Each part of the certificate on its own connected block is a certificate too,
so one solve can show several independent conflicts. Each is shrunk by a deletion
filter (in chunks, each step a tiny LP) to a *minimal* conflicting subset: removing any
one of its rows makes the rest feasible. The final certificate over that subset is kept:
its multipliers are the proof (their weighted sum of the rows reads ``0 <= -1``).

Rows of the system ("items") are numbered: ``[0, m)`` constraint rows, ``[m, m + n)``
the bound ``x_v >= 0`` of atom ``v = item - m``, ``[m + n, m + 2n)`` the bound ``x_v <= 1``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from pslc.ground.text import (
    binding_text,
    constraint_text,
    ground_rule_text,
    linear_text,
    num,
    rule_binding,
    var_atom,
)
from pslc.diagnostics import Diagnostic, Label
from pslc.ground.program import EQ, GroundProgram

FEASIBLE, INFEASIBLE, UNKNOWN = "feasible", "infeasible", "unknown"


@dataclass
class ConflictRow:
    """One row of a minimal conflict: a ground hard constraint or a bound of the box."""

    kind: str  # "constraint", "lower" (x >= 0) or "upper" (x <= 1)
    multiplier: float  # the certificate's multiplier (normalised: the sum reads 0 <= -1)
    text: str  # the linear constraint, with atom names
    row: int | None = None  # constraint row of the ground program
    rule: int | None = None  # rule index
    line: int | None = None
    binding: dict[str, str] = field(default_factory=dict)
    ground: str = ""  # the ground rule
    le_text: str = ""  # the row as the LP has it (``<=`` or ``=``), for the proof

    def to_dict(self) -> dict:
        return {"kind": self.kind, "rule": self.rule, "line": self.line, "binding": self.binding,
                "ground_rule": self.ground, "constraint": self.text, "multiplier": self.multiplier,
                "row": self.row}


@dataclass
class Conflict:
    """A minimal set of ground constraints (and bounds) that cannot hold together."""

    rows: list[ConflictRow]

    @property
    def rules(self) -> list[int]:
        return sorted({r.rule for r in self.rows if r.rule is not None})

    def to_dict(self) -> dict:
        return {"rules": self.rules, "lines": sorted({r.line for r in self.rows if r.line is not None}),
                "rows": [r.to_dict() for r in self.rows]}


@dataclass
class Feasibility:
    """Whether the hard constraints hold together, and if not, minimal conflicts."""

    status: str  # FEASIBLE, INFEASIBLE or UNKNOWN
    n_constraints: int
    n_atoms: int  # atoms that some constraint touches
    max_violation: float | None = None  # of the LP's point, when feasible
    conflicts: list[Conflict] = field(default_factory=list)
    more: bool = False  # more conflicts exist than were extracted
    lp_solves: int = 0
    message: str = ""

    @property
    def feasible(self) -> bool:
        return self.status == FEASIBLE

    def to_dict(self) -> dict:
        return {"status": self.status, "constraints": self.n_constraints, "atoms": self.n_atoms,
                "max_violation": self.max_violation, "conflicts": [c.to_dict() for c in self.conflicts],
                "more_conflicts": self.more, "lp_solves": self.lp_solves, "message": self.message}


# ------------------------------------------------------------------------ LP ----
class _System:
    """Builds and solves the LP of a set of items."""

    def __init__(self, prog: GroundProgram, tol: float = 1e-9):
        self.prog = prog
        self.m = prog.n_constraints
        self.n = prog.n_atoms
        self.A = prog.con_matrix.tocsr()
        self.sense = prog.con_sense
        self.rhs = prog.con_rhs
        self.tol = tol
        self.solves = 0

    def columns(self, items: np.ndarray) -> np.ndarray:
        """Atoms touched by the items."""
        m, n = self.m, self.n
        rows = items[items < m]
        box = items[items >= m]
        cols = [self.A[rows].indices] if len(rows) else []
        cols.append((box - m) % n)
        return np.unique(np.concatenate(cols)).astype(np.int64)

    def matrix(self, items: np.ndarray):
        """(A, b, n_zero, order, cols): rows of ``items`` (equalities first), over their atoms."""
        m, n = self.m, self.n
        cols = self.columns(items)
        newcol = np.full(n, -1, np.int64)
        newcol[cols] = np.arange(len(cols))
        cons = items[items < m]
        eq = cons[self.sense[cons] == EQ]
        le = cons[self.sense[cons] != EQ]
        lo = items[(items >= m) & (items < m + n)] - m
        up = items[items >= m + n] - m - n
        order = np.concatenate([eq, le, lo + m, up + m + n]).astype(np.int64)
        k = len(cols)
        parts = []
        if len(eq) or len(le):
            sub = self.A[np.concatenate([eq, le])].tocoo()
            parts.append(sp.csr_matrix((sub.data, (sub.row, newcol[sub.col])), shape=(len(eq) + len(le), k)))
        if len(lo):
            parts.append(sp.csr_matrix((-np.ones(len(lo)), (np.arange(len(lo)), newcol[lo])), shape=(len(lo), k)))
        if len(up):
            parts.append(sp.csr_matrix((np.ones(len(up)), (np.arange(len(up)), newcol[up])), shape=(len(up), k)))
        A = sp.vstack(parts, format="csc") if parts else sp.csc_matrix((0, k))
        b = np.concatenate([self.rhs[eq], self.rhs[le], np.zeros(len(lo)), np.ones(len(up))])
        return A, b, len(eq), order, cols

    def solve(self, items: np.ndarray) -> tuple[str, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(status, y aligned with ``order``, order, x, cols)."""
        import clarabel

        self.solves += 1
        A, b, n_zero, order, cols = self.matrix(np.asarray(items, dtype=np.int64))
        k = A.shape[1]
        if A.shape[0] == 0:
            return FEASIBLE, np.zeros(0), order, np.zeros(k), cols
        settings = clarabel.DefaultSettings()
        settings.verbose = False
        settings.tol_feas = self.tol
        settings.tol_gap_abs = self.tol
        settings.tol_gap_rel = self.tol
        settings.tol_infeas_abs = self.tol
        settings.tol_infeas_rel = self.tol
        settings.max_iter = 400
        cones = []
        if n_zero:
            cones.append(clarabel.ZeroConeT(n_zero))
        if A.shape[0] - n_zero:
            cones.append(clarabel.NonnegativeConeT(A.shape[0] - n_zero))
        P = sp.csc_matrix((k, k))
        sol = clarabel.DefaultSolver(P, np.zeros(k), A, b, cones, settings).solve()
        raw = str(sol.status).split(".")[-1]
        x, y = np.asarray(sol.x), np.asarray(sol.z)
        if raw in ("Solved", "AlmostSolved"):
            viol = A @ x - b
            viol[:n_zero] = np.abs(viol[:n_zero])
            if viol.max(initial=0.0) <= 1e-6:
                return FEASIBLE, y, order, x, cols
        if raw in ("PrimalInfeasible", "AlmostPrimalInfeasible") and self._certificate_ok(A, b, n_zero, y):
            return INFEASIBLE, y, order, x, cols
        return self._fallback(A, b, n_zero, order, cols)

    @staticmethod
    def _certificate_ok(A, b, n_zero, y) -> bool:
        if not len(y):
            return False
        yy = y.copy()
        yy[n_zero:] = np.maximum(yy[n_zero:], 0.0)
        gap = float(b @ yy)
        if gap >= 0:
            return False
        res = np.abs(A.T @ yy).max(initial=0.0)
        return res <= 1e-6 * abs(gap)

    def _fallback(self, A, b, n_zero, order, cols):
        """HiGHS decides what Clarabel could not (no certificate then: y from a phase-1 LP)."""
        from scipy.optimize import linprog

        k = A.shape[1]
        A = A.tocsr()
        res = linprog(np.zeros(k), A_ub=A[n_zero:] if A.shape[0] > n_zero else None,
                      b_ub=b[n_zero:] if A.shape[0] > n_zero else None,
                      A_eq=A[:n_zero] if n_zero else None, b_eq=b[:n_zero] if n_zero else None,
                      bounds=(None, None), method="highs")
        if res.status == 0:
            return FEASIBLE, np.zeros(A.shape[0]), order, res.x, cols
        if res.status == 2:
            return INFEASIBLE, self._phase_one_dual(A, b, n_zero), order, np.zeros(k), cols
        return UNKNOWN, np.zeros(A.shape[0]), order, np.zeros(k), cols

    @staticmethod
    def _phase_one_dual(A, b, n_zero) -> np.ndarray:
        """A Farkas certificate from the LP  min bᵀy  s.t.  Aᵀy = 0, y_nonneg >= 0, bᵀy >= -1."""
        from scipy.optimize import linprog

        r = A.shape[0]
        bounds = [(None, None)] * n_zero + [(0, None)] * (r - n_zero)
        res = linprog(b, A_eq=A.T, b_eq=np.zeros(A.shape[1]), A_ub=-b[None, :], b_ub=[1.0],
                      bounds=bounds, method="highs")
        return res.x if res.status == 0 else np.ones(r)


def _support(y: np.ndarray, order: np.ndarray, n_zero: int) -> tuple[np.ndarray, np.ndarray]:
    yy = y.copy()
    yy[n_zero:] = np.maximum(yy[n_zero:], 0.0)
    scale = np.abs(yy).max(initial=0.0)
    keep = np.abs(yy) > 1e-7 * scale if scale > 0 else np.ones(len(yy), bool)
    return order[keep], yy[keep]


def _components(system: _System, items: np.ndarray) -> list[np.ndarray]:
    """Split items into groups that share no atom."""
    from scipy.sparse.csgraph import connected_components

    m, n = system.m, system.n
    if len(items) <= 1:
        return [items]
    A = system.A
    r_list, c_list = [], []
    for i, it in enumerate(items):
        if it < m:
            cols = A.indices[A.indptr[it]:A.indptr[it + 1]]
        else:
            cols = np.array([(it - m) % n])
        r_list.append(np.full(len(cols), i))
        c_list.append(cols)
    rr, cc = np.concatenate(r_list), np.concatenate(c_list)
    inc = sp.csr_matrix((np.ones(len(rr)), (rr, cc)), shape=(len(items), n))
    k, lab = connected_components(inc @ inc.T, directed=False)
    return [items[lab == j] for j in range(k)]


def _block_rows(system: _System, items: np.ndarray) -> np.ndarray:
    """Every constraint row (and both bounds of every atom) connected to the items' atoms."""
    from scipy.sparse.csgraph import connected_components

    m, n = system.m, system.n
    A = system.A
    if m == 0:
        return items
    pattern = sp.csr_matrix((np.ones_like(A.data), A.indices, A.indptr), shape=A.shape)
    _, lab = connected_components(pattern.T @ pattern, directed=False)
    cols = system.columns(items)
    comps = np.unique(lab[cols])
    in_block = np.isin(lab, comps)
    row_comp = np.full(m, -1)
    nnz = np.diff(A.indptr) > 0
    row_comp[nnz] = lab[A.indices[A.indptr[:-1][nnz]]]
    rows = np.flatnonzero(np.isin(row_comp, comps))
    vars_ = np.flatnonzero(in_block)
    return np.concatenate([vars_ + m, vars_ + m + n, rows]).astype(np.int64)


def _deletion_filter(system: _System, items: list[int]) -> list[int]:
    """Shrink an infeasible item list to a minimal infeasible one (chunked deletion filter)."""
    keep = list(items)
    i = 0
    chunk = max(1, len(keep) // 2)
    while i < len(keep):
        chunk = min(chunk, len(keep) - i)
        trial = keep[:i] + keep[i + chunk:]
        status = system.solve(np.asarray(trial, dtype=np.int64))[0] if trial else FEASIBLE
        if status == INFEASIBLE:
            keep = trial
        elif chunk > 1:
            chunk = max(1, chunk // 2)
        else:
            i += 1
            chunk = max(1, (len(keep) - i) // 2)
    return keep


def _order_for_deletion(items: np.ndarray, weights: np.ndarray, m: int) -> list[int]:
    """Bounds first, then rows by increasing certificate weight: what goes first is dropped first."""
    box = items >= m
    idx = np.lexsort((np.abs(weights), ~box))
    return [int(items[j]) for j in idx]


def _rows_of(system: _System, items: np.ndarray, y: np.ndarray) -> list[ConflictRow]:
    prog = system.prog
    model = prog.model
    m, n = system.m, system.n
    out = []
    for it, mult in zip(items, y):
        it = int(it)
        if it < m:
            r = int(prog.con_rule[it])
            rule = model.rules[r]
            b = rule_binding(prog, r, int(prog.con_binding[it]))
            out.append(ConflictRow("constraint", float(mult), constraint_text(prog, it), it, r,
                                   model.rule_line(rule), b, ground_rule_text(rule, b),
                                   constraint_text(prog, it, raw=True)))
        elif it < m + n:
            v = it - m
            out.append(ConflictRow("lower", float(mult), linear_text(prog, [1.0], [v], ">=", 0.0),
                                   le_text=linear_text(prog, [-1.0], [v], "<=", 0.0, raw=True)))
        else:
            v = it - m - n
            out.append(ConflictRow("upper", float(mult), linear_text(prog, [1.0], [v], "<=", 1.0),
                                   le_text=linear_text(prog, [1.0], [v], "<=", 1.0, raw=True)))
    out.sort(key=lambda c: (c.kind != "constraint", c.line or 0, c.row or 0, c.text))
    return out


def check_feasibility(prog: GroundProgram, max_conflicts: int = 5) -> Feasibility:
    """Decide whether the hard constraints of ``prog`` hold together (with the box), and
    extract up to ``max_conflicts`` minimal conflicting subsets when they do not."""
    system = _System(prog)
    m, n = system.m, system.n
    if m == 0:
        return Feasibility(FEASIBLE, 0, 0, 0.0)

    def with_box(rows: np.ndarray) -> np.ndarray:
        c = system.columns(rows)
        return np.concatenate([rows, c + m, c + m + n])

    rows = np.arange(m, dtype=np.int64)
    status, y, order, x, xcols = system.solve(with_box(rows))
    result = Feasibility(status, m, len(system.columns(rows)))
    if status == FEASIBLE:
        full = np.zeros(n)
        full[xcols] = x
        viol = prog.constraint_violation(np.clip(full, 0.0, 1.0))
        result.max_violation = float(viol.max(initial=0.0))
    elif status == UNKNOWN:
        result.message = "the LP solvers could not decide feasibility"
    removed = np.zeros(m, dtype=bool)
    while status == INFEASIBLE:
        if len(result.conflicts) >= max_conflicts:
            result.more = True
            break
        support, weights = _support(y, order, _n_zero(system, order))
        groups = []
        for comp in _components(system, support):
            w = weights[np.isin(support, comp)]
            if _item_rhs(system, comp) @ w < 0:
                groups.append((comp, w))
        if not groups:
            groups = [(support, weights)]
        progress = False
        for comp, w in groups:
            if len(result.conflicts) >= max_conflicts:
                break
            if system.solve(comp)[0] != INFEASIBLE:
                comp = _block_rows(system, comp)
                comp = comp[(comp >= m) | ~removed[np.minimum(comp, m - 1)]]
                w = np.zeros(len(comp))
                if system.solve(comp)[0] != INFEASIBLE:
                    continue
            iis = np.asarray(_deletion_filter(system, _order_for_deletion(comp, w, m)), dtype=np.int64)
            result.conflicts.append(_conflict(system, iis))
            removed[iis[iis < m]] = True
            progress = True
        rest = np.flatnonzero(~removed)
        if not progress or not len(rest):
            break
        status, y, order, _, _ = system.solve(with_box(rest))
    result.lp_solves = system.solves
    return result


def _n_zero(system: _System, order: np.ndarray) -> int:
    cons = order[order < system.m]
    return int(np.sum(system.sense[cons] == EQ))


def _conflict(system: _System, iis: np.ndarray) -> Conflict:
    """The conflict of a minimal item set, with its normalised certificate."""
    _, y, order, _, _ = system.solve(iis)
    y = y.copy()
    nz = _n_zero(system, order)
    y[nz:] = np.maximum(y[nz:], 0.0)
    gap = float(_item_rhs(system, order) @ y)
    if gap < 0:
        y = y / -gap
    return Conflict(_rows_of(system, order, y))


def _item_rhs(system: _System, items: np.ndarray) -> np.ndarray:
    m, n = system.m, system.n
    out = np.zeros(len(items))
    cons = items < m
    out[cons] = system.rhs[items[cons]]
    out[items >= m + n] = 1.0
    return out


# ----------------------------------------------------------------- diagnostics ----
def conflict_diagnostic(prog: GroundProgram, conflict: Conflict) -> Diagnostic:
    """PSL308 for one minimal conflict: the rules, their constants, the proof."""
    model = prog.model
    rules = conflict.rules
    cons = [r for r in conflict.rows if r.kind == "constraint"]
    first = model.rules[rules[0]] if rules else (model.rules[0] if model.rules else None)
    lines = [str(model.rule_line(model.rules[r])) for r in rules]
    where = " and ".join(lines) if len(lines) <= 2 else ", ".join(lines[:-1]) + " and " + lines[-1]
    bindings = []
    for c in cons:
        bt = binding_text(c.binding)
        if bt and bt not in bindings:
            bindings.append(bt)
    on = f" for {'; '.join(bindings)}" if bindings else ""
    noun = "rule" if len(rules) == 1 else "rules"
    message = f"hard constraints cannot all hold: {noun} at line{'s' if len(rules) > 1 else ''} {where} conflict{on}"
    if len(rules) == 1:
        message = f"hard constraints cannot all hold: rule at line {where} contradicts itself{on}"
    labels = tuple(Label(model.rules[r].span, f"conflicts with line {lines[0]}") for r in rules[1:])
    notes = []
    for c in conflict.rows:
        if c.kind == "constraint":
            notes.append(f"line {c.line}: {c.ground}  gives  {c.text}")
        else:
            notes.append(f"the box: {c.text}")
    terms = [(c.multiplier, c.le_text) for c in conflict.rows if abs(c.multiplier) > 1e-12]
    if terms:
        proof = " + ".join(f"{num(mult)} × ({text})" for mult, text in terms)
        notes.append(f"proof: {proof} adds up to 0 <= -1")
    notes.append("this set is minimal: without any one of these constraints the rest can hold")
    label = f"{len(cons)} ground constraint{'s' if len(cons) != 1 else ''} of this conflict"
    return Diagnostic("PSL308", message, source=model.source, span=first.span if first else None,
                      label=label if len(rules) == 1 else "", labels=labels, notes=tuple(notes),
                      help="the data makes these hard rules contradict each other: fix the data for "
                           "these constants, or make one of the rules weighted (soft)")


def feasibility_diagnostics(prog: GroundProgram, feas: Feasibility) -> list[Diagnostic]:
    out = [conflict_diagnostic(prog, c) for c in feas.conflicts]
    if feas.more:
        out.append(Diagnostic("PSL309", f"more infeasible groundings exist beyond the {len(feas.conflicts)} "
                                        "conflicts shown", source=prog.model.source,
                              span=prog.model.rules[0].span if prog.model.rules else None,
                              help="fix these and run `pslc audit` again, or raise `--max-conflicts`"))
    if feas.status == UNKNOWN:
        out.append(Diagnostic("PSL309", f"feasibility of the hard constraints not decided: {feas.message}",
                              source=prog.model.source,
                              span=prog.model.rules[0].span if prog.model.rules else None))
    return out


def infeasibility_diagnostics(prog: GroundProgram, max_conflicts: int = 5) -> list[Diagnostic]:
    """The audit's explanation of infeasible hard constraints (PSL308), for ``pslc infer``:
    one diagnostic per minimal conflicting subset. Empty when the constraints are feasible
    (or the LP cannot decide: the caller then keeps its own message)."""
    feas = check_feasibility(prog, max_conflicts)
    if feas.status != INFEASIBLE or not feas.conflicts:
        return []  # the caller keeps its own message (the solver's certificate)
    return feasibility_diagnostics(prog, feas)


__all__ = ["Conflict", "ConflictRow", "Feasibility", "check_feasibility", "conflict_diagnostic",
           "feasibility_diagnostics", "infeasibility_diagnostics", "var_atom"]
