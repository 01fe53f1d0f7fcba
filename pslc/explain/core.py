"""Why did an atom get its value? Every term that touches it, and its pull at the optimum.

The MAP state solves ``min Σ w φ(x)^p  s.t.  hard constraints, 0 <= x <= 1``. At the
optimum the KKT stationarity condition holds for every atom ``i``:

    Σ_rules pull_j + Σ_constraints pull_r + z_lower_i - z_upper_i = 0

where a term's *pull* is minus its (sub)gradient with respect to ``x_i`` (positive: it
raises the atom):

* a potential lowered without a slack (single-literal rules, hinges active everywhere in
  the box): its gradient, ``-w a_i`` (linear) or ``-2 w ℓ a_i`` (squared);
* a hinge with a slack ``t >= ℓ``: ``-y a_i`` with ``y`` the solver's multiplier of that
  row: ``y = 2 w max(0, ℓ)`` for a squared hinge (its gradient), ``y ∈ [0, w]`` for a
  linear one (at the kink ``ℓ = 0`` only the multiplier says how hard it pulls);
* a hinge that no point of the box can activate (left out of the program): 0;
* a hard constraint row ``a·x (= | <=) b``: ``-z a_i`` with ``z`` its multiplier;
* the bounds: ``+z_lower`` (``x >= 0`` holds it up), ``-z_upper`` (``x <= 1`` holds it down).

:func:`stationarity` evaluates the sum for every atom at once; its largest entry is
the solver's dual residual (well under 1e-6).
"""

from __future__ import annotations

import re
from dataclasses import asdict, dataclass, field

import numpy as np

from pslc.ground.text import (
    binding_text,
    constraint_text,
    ground_rule_text,
    num,
    rule_binding,
    rule_source,
    var_atom,
)
from pslc.backend.conic import LINEAR
from pslc.diagnostics import Diagnostic
from pslc.errors import PslcError
from pslc.ground.program import EQ
from pslc.ground.relations import AtomIndex
from pslc.model import ir
from pslc.syntax.unparse import constant_text


class ExplainError(PslcError):
    """The atom to explain is not a target of the ground program."""


@dataclass
class OtherAtom:
    atom: str
    value: float
    kind: str  # "target", "observed" or "missing" (closed world: 0)
    coefficient: float | None = None

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass
class Contribution:
    """One term's pull on the explained atom at the optimum."""

    source: str  # "rule" (a weighted ground rule), "constraint" (hard), "lower bound", "upper bound"
    pull: float  # minus the term's (sub)gradient in this atom: > 0 raises it
    rule: int | None = None
    rule_line: int | None = None
    rule_text: str = ""
    binding: dict[str, str] = field(default_factory=dict)
    ground_rule: str = ""
    weight: float | None = None
    squared: bool = False
    lowering: str = ""  # how the term entered the program
    coefficient: float = 0.0  # of this atom in the term's linear form
    distance: float | None = None  # distance to satisfaction (rules) or violation (constraints)
    multiplier: float = 0.0  # the term's multiplier: dual, or derivative of its penalty
    other_atoms: list[OtherAtom] = field(default_factory=list)
    row: int | None = None

    def to_dict(self) -> dict:
        d = asdict(self)
        d["other_atoms"] = [o.to_dict() for o in self.other_atoms]
        return d


@dataclass
class Explanation:
    atom: str
    predicate: str
    args: tuple[str, ...]
    var: int
    value: float
    truth: float | None
    contributions: list[Contribution]  # sorted by |pull|, largest first
    residual: float  # Σ pulls (0 at an exact optimum)
    rule_pull: float
    constraint_pull: float
    bound_pull: float

    def to_dict(self, top: int | None = None) -> dict:
        cs = self.contributions if top is None else self.contributions[:top]
        return {"atom": self.atom, "predicate": self.predicate, "args": list(self.args), "value": self.value,
                "truth": self.truth, "stationarity_residual": self.residual,
                "pull_totals": {"rules": self.rule_pull, "constraints": self.constraint_pull,
                                "bounds": self.bound_pull},
                "contributions": [c.to_dict() for c in cs],
                "contributions_total": len(self.contributions)}


# ---------------------------------------------------------------- gradients ----
def potential_factors(compiled, sol) -> np.ndarray:
    """Per potential row, d(w φ^p)/dℓ at the optimum: the gradient for potentials lowered without a
    slack, the solver's multiplier of `t >= ℓ` for hinges with one, 0 for hinges left out."""
    prog = compiled.program
    inv = compiled.inverse
    w = np.nan_to_num(sol.weights)[prog.pot_rule]
    lin = prog.pot_matrix @ sol.values + prog.pot_constant
    slack = inv.slack_of_potential
    sq = prog.pot_power == 2
    f = np.zeros(prog.n_potentials)
    linear = slack == LINEAR
    f[linear & ~sq] = w[linear & ~sq]
    f[linear & sq] = 2.0 * w[linear & sq] * lin[linear & sq]
    hp = inv.hinge_potentials
    if len(hp):  # the solver's multipliers of t >= ℓ: y = 2 w t (squared), y in [0, w] (linear)
        f[hp] = np.asarray(sol.hinge_duals, dtype=float)
        shared_among_duplicates(prog, np.asarray(hp), f, w)
    return f


def _sorted_sums(values: np.ndarray, group: np.ndarray, starts: np.ndarray) -> np.ndarray:
    """Per group (``group`` sorted, ``starts`` its first positions), the sum of its values
    added in increasing order: the same bits whatever order the rows came in."""
    order = np.lexsort((values, group))
    return np.add.reduceat(values[order], starts)


def shared_among_duplicates(prog, rows: np.ndarray, f: np.ndarray, w: np.ndarray) -> None:
    """Among exact duplicate hinge rows (the same atoms, coefficients, constant and power:
    identical ground rules, of one rule or of several) any split of their multipliers with
    the same total is optimal, and which row the solver gives which share depends on the
    order of the rows. Give each row of such a group its weight's share of the group's
    total (for squared hinges this is the split ``y = 2 w t`` the gradients give anyway),
    so an explanation is a function of the program. ``f`` is changed in place."""
    m = prog.pot_matrix[rows].tocsr()
    m.sum_duplicates()  # sorted column indices
    lengths = np.diff(m.indptr)
    const = np.ascontiguousarray(prog.pot_constant[rows], dtype=float).view(np.int64)
    power = np.asarray(prog.pot_power[rows], dtype=np.int64)
    for n in np.unique(lengths):
        sel = np.flatnonzero(lengths == n)
        if len(sel) < 2:
            continue
        pos = m.indptr[sel][:, None] + np.arange(n)
        key = np.column_stack([m.indices[pos].astype(np.int64),
                               np.ascontiguousarray(m.data[pos], dtype=float).view(np.int64),
                               const[sel], power[sel]])
        _, inverse, counts = np.unique(key, axis=0, return_inverse=True, return_counts=True)
        inverse = inverse.ravel()
        dup = counts[inverse] > 1
        if not dup.any():
            continue
        sel, inverse = sel[dup], inverse[dup]
        order = np.argsort(inverse, kind="stable")
        sel, inverse = sel[order], inverse[order]
        starts = np.flatnonzero(np.r_[True, inverse[1:] != inverse[:-1]])
        r = rows[sel]
        total = _sorted_sums(f[r], inverse, starts)
        weight = _sorted_sums(w[r], inverse, starts)
        group = np.repeat(np.arange(len(starts)), np.diff(np.r_[starts, len(sel)]))
        with np.errstate(invalid="ignore", divide="ignore"):
            share = np.where(weight[group] > 0, w[r] / weight[group], 1.0 / np.diff(np.r_[starts, len(sel)])[group])
        f[r] = total[group] * share


def stationarity(compiled, sol) -> np.ndarray:
    """Σ of all pulls on every atom (the KKT stationarity residual), float64 [n_atoms]."""
    prog = compiled.program
    pulls = -(prog.pot_matrix.T @ potential_factors(compiled, sol))
    if prog.n_constraints:
        pulls = pulls - prog.con_matrix.T @ sol.constraint_duals
    return pulls + sol.lower_duals - sol.upper_duals


# ----------------------------------------------------------------- lookups ----
_ATOM = re.compile(r"^\s*([A-Za-z_]\w*)\s*\((.*)\)\s*$", re.DOTALL)


def parse_atom(text: str) -> tuple[str, tuple[str, ...]]:
    """``"ISTYPE('o3', 'ped', 'img7')"`` -> ``("ISTYPE", ("o3", "ped", "img7"))``; bare
    (unquoted) arguments are taken as written."""
    m = _ATOM.match(text)
    if not m:
        raise ExplainError(Diagnostic("PSL310", f"`{text}` is not an atom", path="--atom",
                                      help="write the atom as `PRED('c1', 'c2')`, e.g. "
                                           "`ISTYPE('o03', 'ped', 'img0007')`"))
    name, inner = m.group(1), m.group(2)
    args, cur, quote, esc, had = [], [], None, False, False
    for ch in inner:
        if quote:
            if esc:
                cur.append({"n": "\n", "t": "\t", "r": "\r"}.get(ch, ch))
                esc = False
            elif ch == "\\":
                esc = True
            elif ch == quote:
                quote = None
            else:
                cur.append(ch)
        elif ch in "'\"":
            quote, had = ch, True
        elif ch == ",":
            args.append("".join(cur) if had else "".join(cur).strip())
            cur, had = [], False
        elif not ch.isspace() or cur:
            if not (had and ch.isspace()):
                cur.append(ch)
    if cur or had or args:
        args.append("".join(cur) if had else "".join(cur).strip())
    return name.upper(), tuple(args)


def atom_var(prog, name: str, args: tuple[str, ...]) -> int:
    """The free variable of a target atom; :class:`ExplainError` when it is not one."""
    atoms = prog.atoms
    pretty = f"{name}({', '.join(constant_text(a) for a in args)})"
    if name not in atoms.names:
        known = ", ".join(n for n, a in zip(atoms.names, atoms.args) if len(a)) or "none"
        raise ExplainError(Diagnostic("PSL310", f"`{pretty}`: `{name}` has no target atoms", path="--atom",
                                      help=f"predicates with targets: {known}"))
    k = atoms.names.index(name)
    rows = atoms.args[k]
    ids = [prog.database.constant_id(a) for a in args]
    if not len(rows):
        observed = prog.database.predicates.get(name)
        what = "observed data" if observed is not None and len(observed.observed) else "not in the data"
        raise ExplainError(Diagnostic("PSL310", f"`{pretty}`: `{name}` has no target atoms ({what})",
                                      path="--atom", help="only target (open) atoms get a value from inference"))
    if rows.shape[1] != len(args):
        raise ExplainError(Diagnostic("PSL310", f"`{pretty}`: `{name}` takes {rows.shape[1]} arguments",
                                      path="--atom"))
    if None not in ids and len(rows):
        hit = np.flatnonzero((rows == np.asarray(ids)).all(axis=1))
        if len(hit):
            return int(atoms.offsets[k] + hit[0])
    example = var_atom(prog, int(atoms.offsets[k])) if len(rows) else ""
    observed = ""
    pd = prog.database.predicates.get(name)
    if pd is not None and None not in ids and len(pd.observed):
        hit = np.flatnonzero((pd.observed.args == np.asarray(ids)).all(axis=1))
        if len(hit):
            observed = f"; it is observed with value {num(float(pd.observed.values[hit[0]]))}"
    raise ExplainError(Diagnostic("PSL310", f"`{pretty}` is not a target atom{observed}", path="--atom",
                                  help=f"give one of the {len(rows):,} targets of `{name}`, such as `{example}`"
                                  if example else None))


class _Lookup:
    """Ground atoms by constant ids: target (free variable), observed value or missing."""

    def __init__(self, prog):
        self.prog = prog
        self.radix = max(len(prog.database.constants), 1)
        self.cache: dict[int, AtomIndex] = {}

    def index(self, pid: int) -> AtomIndex:
        if pid not in self.cache:
            prog = self.prog
            p = prog.model.predicates[pid]
            k = prog.atoms.names.index(p.name)
            tgt = prog.atoms.args[k]
            var = np.arange(prog.atoms.offsets[k], prog.atoms.offsets[k + 1], dtype=np.int64)
            pd = prog.database.predicates.get(p.name)
            obs_a = pd.observed.args if pd is not None else np.zeros((0, p.arity), np.int32)
            obs_v = pd.observed.values if pd is not None else np.zeros(0)
            self.cache[pid] = AtomIndex(p.arity, self.radix, tgt, var, obs_a, obs_v)
        return self.cache[pid]

    def get(self, pid: int, ids: np.ndarray, values: np.ndarray) -> tuple[str, float, int]:
        kind, var, value = self.index(pid).lookup(np.asarray(ids, dtype=np.int64)[None, :])
        if kind[0] == AtomIndex.FREE:
            return "target", float(values[var[0]]), int(var[0])
        if kind[0] == AtomIndex.OBSERVED:
            return "observed", float(value[0]), -1
        return "missing", 0.0, -1


def _ground_atom_ids(rule: ir.Rule, atom: ir.RAtom, binding_ids: np.ndarray, db) -> np.ndarray | None:
    out = []
    for a in atom.args:
        if a.kind == ir.ArgKind.CONST:
            cid = db.constant_id(a.value)
            if cid is None:
                return None
            out.append(cid)
        elif a.kind == ir.ArgKind.VAR:
            out.append(int(binding_ids[a.var]))
        else:
            return None
    return np.asarray(out)


def _other_atoms_logical(look: _Lookup, rule: ir.LogicalRule, bind_ids, var: int, values) -> list[OtherAtom]:
    prog = look.prog
    db = prog.database
    out = []
    for atom in list(rule.positive) + list(rule.negative):
        if atom.is_special:
            continue
        ids = _ground_atom_ids(rule, atom, bind_ids, db)
        name = prog.model.predicates[atom.predicate].name
        if ids is None:
            continue
        kind, value, v = look.get(atom.predicate, ids, values)
        if v == var:
            continue
        out.append(OtherAtom(f"{name}({', '.join(constant_text(db.constants[int(i)]) for i in ids)})", value, kind))
    return out


def _row_atoms(prog, mat, row: int, var: int, values) -> list[OtherAtom]:
    lo, hi = mat.indptr[row], mat.indptr[row + 1]
    return [OtherAtom(var_atom(prog, int(c)), float(values[int(c)]), "target", float(a))
            for c, a in zip(mat.indices[lo:hi], mat.data[lo:hi]) if int(c) != var]


# ------------------------------------------------------------------ explain ----
_LOWERING = {-2: "never active (left out)", -1: "linear"}


class Context:
    """What explaining several atoms of one solution shares (column-major matrices, lookups)."""

    def __init__(self, compiled, sol):
        prog = compiled.program
        self.compiled, self.sol = compiled, sol
        self.look = _Lookup(prog)
        self.factors = potential_factors(compiled, sol)
        self.pot_csc = prog.pot_matrix.tocsc() if prog.n_potentials else None
        self.con_csc = prog.con_matrix.tocsc() if prog.n_constraints else None
        self.violation = prog.constraint_violation(sol.values) if prog.n_constraints else None


def explain_var(compiled, sol, var: int, *, context: Context | None = None) -> Explanation:
    """Every term touching free atom ``var``, with its pull at the optimum ``sol``."""
    prog = compiled.program
    model = prog.model
    inv = compiled.inverse
    ctx = context or Context(compiled, sol)
    look = ctx.look
    x = sol.values
    weights = np.nan_to_num(sol.weights)
    factors = ctx.factors
    out: list[Contribution] = []
    col = ctx.pot_csc[:, var] if ctx.pot_csc is not None else None
    if col is not None:
        col = col.tocoo()
        pm = prog.pot_matrix
        for j, a in zip(col.row, col.data):
            j = int(j)
            r = int(prog.pot_rule[j])
            rule = model.rules[r]
            brow = int(prog.pot_binding[j])
            b = rule_binding(prog, r, brow)
            s = int(inv.slack_of_potential[j])
            sq = prog.pot_power[j] == 2
            if s >= 0:
                lowering = "squared hinge" if sq else "hinge (multiplier from the solver)"
            elif s == LINEAR:
                lowering = ("squared" if sq else "linear") + (" (a hinge active everywhere)" if prog.pot_hinge[j]
                                                              else "")
            else:
                lowering = _LOWERING[-2]
            if isinstance(rule, ir.LogicalRule):
                others = _other_atoms_logical(look, rule, prog.bindings[r][brow], var, x)
            else:
                others = _row_atoms(prog, pm, j, var, x)
            out.append(Contribution(
                "rule", float(-factors[j] * a), r, model.rule_line(rule), rule_source(model, rule), b,
                ground_rule_text(rule, b), float(weights[r]), bool(sq), lowering, float(a),
                float(sol.distances[j]), float(factors[j]), others, j))
    if prog.n_constraints:
        ccol = ctx.con_csc[:, var].tocoo()
        viol = ctx.violation
        cm = prog.con_matrix
        for rr, a in zip(ccol.row, ccol.data):
            rr = int(rr)
            r = int(prog.con_rule[rr])
            rule = model.rules[r]
            b = rule_binding(prog, r, int(prog.con_binding[rr]))
            z = float(sol.constraint_duals[rr])
            sense = "=" if prog.con_sense[rr] == EQ else "<="
            out.append(Contribution(
                "constraint", float(-z * a), r, model.rule_line(rule), rule_source(model, rule), b,
                constraint_text(prog, rr), None, False, f"hard constraint ({sense})", float(a),
                float(viol[rr]), z, _row_atoms(prog, cm, rr, var, x), rr))
    lo, up = float(sol.lower_duals[var]), float(sol.upper_duals[var])
    out.append(Contribution("lower bound", lo, lowering="x >= 0", coefficient=-1.0, multiplier=lo,
                            distance=max(0.0, -float(x[var]))))
    out.append(Contribution("upper bound", -up, lowering="x <= 1", coefficient=1.0, multiplier=up,
                            distance=max(0.0, float(x[var]) - 1.0)))
    out.sort(key=lambda c: (-abs(c.pull), c.rule_line or 10**9, c.row or 0))
    name, ids = prog.atoms.locate(var)
    consts = prog.database.constants
    args = tuple(consts[int(i)] for i in ids)
    truth = None
    if prog.atoms.truth is not None and len(prog.atoms.truth) > var and not np.isnan(prog.atoms.truth[var]):
        truth = float(prog.atoms.truth[var])
    rule_pull = sum(c.pull for c in out if c.source == "rule")
    con_pull = sum(c.pull for c in out if c.source == "constraint")
    bound_pull = lo - up
    return Explanation(var_atom(prog, var), name, args, var, float(x[var]), truth, out,
                       float(rule_pull + con_pull + bound_pull), float(rule_pull), float(con_pull),
                       float(bound_pull))


def explain(compiled, sol, atom: str | int, *, context: Context | None = None) -> Explanation:
    """Explain one target atom, given as text (``"ISTYPE('o3', 'ped', 'img7')"``) or a variable id."""
    var = atom if isinstance(atom, (int, np.integer)) else atom_var(compiled.program, *parse_atom(atom))
    return explain_var(compiled, sol, int(var), context=context)


def explain_many(compiled, sol, variables) -> list[Explanation]:
    """Explain several atoms of one solution (e.g. every class of one object)."""
    ctx = Context(compiled, sol)
    return [explain_var(compiled, sol, int(v), context=ctx) for v in variables]


def related_atoms(prog, var: int, positions: list[int] | None = None) -> list[int]:
    """The target atoms of the same predicate that differ from ``var`` only in ``positions``
    (default: the arguments with a declared domain, e.g. ISTYPE's class)."""
    name, ids = prog.atoms.locate(var)
    k = prog.atoms.names.index(name)
    rows = prog.atoms.args[k]
    if positions is None:
        pred = prog.model.predicate(name)
        positions = [i for i, d in enumerate(pred.domains) if d is not None] if pred is not None else []
        if not positions:  # the argument with the fewest distinct constants
            distinct = [len(np.unique(rows[:, i])) for i in range(rows.shape[1])]
            positions = [int(np.argmin(distinct))]
    fixed = [i for i in range(rows.shape[1]) if i not in positions]
    mask = (rows[:, fixed] == ids[fixed]).all(axis=1) if fixed else np.ones(len(rows), bool)
    return [int(prog.atoms.offsets[k] + i) for i in np.flatnonzero(mask)]


def object_atoms(prog, constants: list[str], limit: int = 24) -> list[int]:
    """Target atoms whose arguments include every given constant (e.g. one object in one image)."""
    db = prog.database
    ids = [db.constant_id(c) for c in constants]
    if None in ids:
        missing = [c for c, i in zip(constants, ids) if i is None]
        raise ExplainError(Diagnostic("PSL310", f"no atom mentions {', '.join(constant_text(c) for c in missing)}",
                                      path="--object", help="check the object's and the image's names"))
    out = []
    for k, rows in enumerate(prog.atoms.args):
        if not len(rows):
            continue
        mask = np.ones(len(rows), bool)
        for i in ids:
            mask &= (rows == i).any(axis=1)
        out += [int(prog.atoms.offsets[k] + j) for j in np.flatnonzero(mask)]
    if not out:
        raise ExplainError(Diagnostic("PSL310", f"no target atom has the arguments "
                                                f"{', '.join(constant_text(c) for c in constants)}",
                                      path="--object"))
    if len(out) > limit:
        raise ExplainError(Diagnostic(
            "PSL310", f"{len(out)} target atoms mention {', '.join(constant_text(c) for c in constants)}",
            path="--object", help="narrow it down with --image (the object's image), or use --atom"))
    return out


__all__ = ["Context", "Contribution", "ExplainError", "Explanation", "OtherAtom", "atom_var", "binding_text",
           "explain", "explain_many", "explain_var", "object_atoms", "parse_atom", "potential_factors", "related_atoms", "stationarity"]
