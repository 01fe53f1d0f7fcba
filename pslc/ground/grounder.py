"""ir.Model + ObjectDatabase -> GroundProgram, with the reference's semantics.

Logical rules are grounded by joining the positive literals of the negated
clause (rows that exist in the data); the other atoms are looked up after
(closed-world 0 for missing closed atoms). Arithmetic rules join all their
atoms, then expand summations over the constants found. Everything is numpy
over integer id arrays; the only Python loops are over rules and atoms.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from pslc.data.database import ObjectDatabase
from pslc.diagnostics import Diagnostic
from pslc.errors import DataError, GroundingError
from pslc.ground import DEFAULT_MAX_GROUND_RULES
from pslc.ground.arithmetic_rows import CONSTANT_TOLERANCE, ZERO_COEFFICIENT, keep_arithmetic
from pslc.ground.chunks import DEFAULT_CHUNK_BYTES, chunked_join, rebatch
from pslc.ground.program import EQ, LE, AtomTable, GroundProgram
from pslc.ground.relations import AtomIndex, Matches, Probe, Relation, pairs, unique_rows
from pslc.model import ir
from pslc.model.resolve import evaluate_coefficient

# The reference's float tolerance for "observed at 0" / "observed at 1".
EPSILON = 1e-5


@dataclass(frozen=True)
class GroundConfig:
    """Grounding settings.

    Attributes:
        max_ground_rules: refuse a rule whose estimated (or actual) groundings exceed this.
        max_memory: refuse a rule (PSL455) whose groundings, or one of whose joins, would
            need more bytes than this; ``None``: the memory available when grounding starts.
        missing_targets: ``"error"`` (the reference's default, ``pam.throw=true``) or
            ``"drop"`` (drop ground rules that need an unlisted target atom).
        chunk_bytes: a rule's join runs in chunks of about this many bytes
            (:mod:`pslc.ground.chunks`; the ground rules are the same whatever it is).
    """

    max_ground_rules: int = DEFAULT_MAX_GROUND_RULES
    missing_targets: str = "error"
    max_memory: int | None = None  # bytes grounding may use; None: what is available (pslc.ground.memory)
    chunk_bytes: int = DEFAULT_CHUNK_BYTES


class _Context:
    def __init__(self, model: ir.Model, db: ObjectDatabase, config: GroundConfig):
        self.model, self.db, self.config = model, db, config
        self.radix = max(len(db.constants), 1)
        self.rank = db.rank() if db.constants else np.zeros(0, np.int64)
        names, args, sizes, truth, init = [], [], [], [], []
        self.indexes: dict[int, AtomIndex] = {}
        self.rows: dict[int, np.ndarray] = {}
        self.relations: dict[tuple, tuple[np.ndarray, dict]] = {}
        self.closed: dict[int, bool] = {}
        offset = 0
        for p in model.predicates:
            pd = db.predicates.get(p.name)
            if pd is None:
                obs_a = np.zeros((0, p.arity), np.int32)
                obs_v = np.zeros(0)
                tgt = np.zeros((0, p.arity), np.int32)
                tinit = np.zeros(0)
                closed = True
                truth_rows = None
            else:
                if pd.arity != p.arity:
                    raise DataError(Diagnostic(
                        "PSL415", f"data for `{p.name}` has {pd.arity} arguments, the rules use {p.arity}",
                        path=pd.observed.path or pd.targets.path,
                        help="fix the data files' columns or the rule's atoms"))
                obs_a, obs_v = pd.observed.args, pd.observed.values
                tgt = pd.targets.args
                if len(pd.targets):
                    order = unique_rows(pd.targets.args, self.radix)
                    tgt = pd.targets.args[order]
                    tinit = pd.targets.values[order]
                else:
                    tinit = np.zeros(0)
                closed = pd.closed
                truth_rows = pd.truth
            var = np.arange(offset, offset + len(tgt), dtype=np.int64)
            self.indexes[p.id] = AtomIndex(p.arity, self.radix, tgt, var, obs_a, obs_v)
            self.rows[p.id] = np.concatenate([obs_a, tgt]) if len(tgt) else obs_a
            self.closed[p.id] = closed
            names.append(p.name)
            args.append(tgt)
            init.append(tinit)
            t = np.full(len(tgt), np.nan)
            if truth_rows is not None and len(truth_rows) and len(tgt):
                # a truth row labels a target (an atom that is also observed is a target here)
                kind, tv, _ = self.indexes[p.id].lookup(truth_rows.args)
                ok = kind == AtomIndex.FREE
                t[tv[ok] - offset] = truth_rows.values[ok]
            truth.append(t)
            sizes.append(len(tgt))
            offset += len(tgt)
        self.atoms = AtomTable(names, args, np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64),
                               np.concatenate(truth) if truth else np.zeros(0),
                               np.concatenate(init) if init else np.zeros(0))
        n_rules = len(model.rules)
        self.reference_counts = np.zeros(n_rules, np.int64)
        self.dropped = {"tautologies": np.zeros(n_rules, np.int64),
                        "constants_true": np.zeros(n_rules, np.int64)}
        self.missing: list[Diagnostic] = []
        from pslc.ground.memory import available_bytes

        self.memory = config.max_memory if config.max_memory is not None else available_bytes()

    # -- helpers ---------------------------------------------------------------
    def const_id(self, value: str) -> int:
        i = self.db.constant_id(value)
        return -1 if i is None else i

    def relation(self, atom: ir.RAtom) -> Relation:
        """The bindings an atom's existing rows give its variables (and summation variables).

        Kept per predicate and pattern of constants and repeated variables for the whole
        grounding (rules share atoms), with what joins compute from them (:class:`Relation`'s
        memo)."""
        first: dict[int, int] = {}
        pattern = []
        for pos, a in enumerate(atom.args):
            if a.kind == ir.ArgKind.CONST:
                pattern.append(("c", a.value))
            else:
                pattern.append(("v", first.setdefault(a.var, pos)))
        key = (atom.predicate, tuple(pattern))
        kept = self.relations.get(key)
        if kept is None:
            kept = self.relations[key] = self._relation_rows(atom.predicate, pattern)
        return Relation(tuple(first), *kept)

    def _relation_rows(self, predicate: int, pattern: list) -> tuple[np.ndarray, dict]:
        data = self.rows[predicate]
        mask = None
        cols = []
        for pos, (what, x) in enumerate(pattern):
            if what == "c":
                m = data[:, pos] == self.const_id(x)
            elif x != pos:
                m = data[:, pos] == data[:, x]
            else:
                cols.append(pos)
                continue
            mask = m if mask is None else mask & m
        sel = data if mask is None else data[mask]
        sel = sel[:, cols] if cols else np.zeros((len(sel), 0), np.int32)
        sel = np.ascontiguousarray(sel, dtype=np.int32)
        if not self.indexes[predicate].unique:  # the rows hold an atom twice: bindings once
            sel = Relation(tuple(cols), sel).distinct(self.radix).data
        return sel, {}

    def positions(self, atom: ir.RAtom, rel: Relation, memo: dict | None = None) -> np.ndarray:
        """Positions in the atom's predicate index (:class:`AtomIndex` tables) of the atom
        under each binding of ``rel`` (``memo``: one dict per ``rel``, shared by its atoms)."""
        cols = [self.const_id(a.value) if a.kind == ir.ArgKind.CONST else rel.column(a.var) for a in atom.args]
        names = [None if a.kind == ir.ArgKind.CONST else a.var for a in atom.args]
        return self.indexes[atom.predicate].positions(cols, len(rel), names, memo)

    def ground_args(self, atom: ir.RAtom, rel: Relation) -> tuple[np.ndarray, np.ndarray]:
        """Argument ids [n, arity] of an atom under each binding, and a mask of
        rows whose constants exist in the database."""
        n = len(rel)
        out = np.empty((n, len(atom.args)), dtype=np.int32)
        ok = np.ones(n, dtype=bool)
        for pos, a in enumerate(atom.args):
            if a.kind == ir.ArgKind.CONST:
                cid = self.const_id(a.value)
                out[:, pos] = max(cid, 0)
                if cid < 0:
                    ok[:] = False
            else:
                out[:, pos] = rel.column(a.var)
        return out, ok

    def special_true(self, atom: ir.RAtom, rel: Relation) -> np.ndarray:
        cols = []
        for a in atom.args:
            if a.kind == ir.ArgKind.CONST:
                cid = self.const_id(a.value)
                cols.append(np.full(len(rel), cid, np.int64))
            else:
                cols.append(rel.column(a.var).astype(np.int64))
        left, right = cols
        if atom.special == "==":
            return left == right
        if atom.special == "!=":
            return left != right
        # `%`: left < right in the constants' order (the reference compares the string ids)
        if (left < 0).any() or (right < 0).any():
            consts = self.db.constants

            def strings(col, arg):
                return np.array([consts[i] if i >= 0 else arg.value for i in col], dtype=object)

            return np.asarray(strings(left, atom.args[0]) < strings(right, atom.args[1]), dtype=bool)
        return self.rank[left] < self.rank[right]

    def lookup(self, atom: ir.RAtom, rel: Relation):
        """(kind, variable, value) of the atom under each binding of ``rel``."""
        index = self.indexes[atom.predicate]
        pos = self.positions(atom, rel)
        return index.kind_t[pos], index.var_t[pos], index.value_t[pos]

    def check_memory(self, rule: ir.Rule, need: float, what: str) -> None:
        """PSL455 when ``need`` bytes would not fit the budget (before they are allocated)."""
        from pslc.ground.memory import format_size

        if self.memory is not None and need > self.memory:
            line = self.model.rule_line(rule)
            raise GroundingError(Diagnostic(
                "PSL455", f"rule at line {line} would need about {format_size(need)} to ground "
                f"({what}); {format_size(self.memory)} is available", source=self.model.source,
                span=rule.span, label=f"about {format_size(need)}",
                help="restrict the rule with more body atoms or `!=`/`%`, or allow more with "
                     "`--max-memory` (GroundConfig.max_memory)"))

    def check_size(self, rule: ir.Rule, n: float, what: str) -> None:
        from pslc.ground.memory import BYTES_PER_GROUNDING

        self.check_memory(rule, n * BYTES_PER_GROUNDING, f"{int(n):,} {what}")
        if n > self.config.max_ground_rules:
            line = self.model.rule_line(rule)
            raise GroundingError(Diagnostic(
                "PSL450", f"rule at line {line} would ground to about {int(n):,} {what}",
                source=self.model.source, span=rule.span,
                label=f"{int(n):,} {what} (limit {self.config.max_ground_rules:,})",
                help="restrict the rule with more body atoms or `!=`/`%`, or raise "
                     "`max_ground_rules` in the solver settings"))

    def join_all(self, rule: ir.Rule, atoms: list[ir.RAtom], specials: list[ir.RAtom]) -> Iterator[Relation]:
        """The bindings of the atoms' join, comparisons applied as soon as their variables
        are bound, in chunks (:func:`pslc.ground.chunks.chunked_join`: the same rows in the
        same order whatever the chunk size); the totals are checked before allocation."""
        rels = [self.relation(a) for a in atoms]
        if not rels:
            return iter(())
        self.check_size(rule, estimate(rels), "groundings")
        svars = [{a.var for a in sa.args if a.kind != ir.ArgKind.CONST} for sa in specials]
        return chunked_join(rels, specials, svars, self.radix, self.config.chunk_bytes,
                            lambda rel, sa: rel.select(self.special_true(sa, rel)),
                            lambda n, what: self.check_size(rule, n, what))

    def _apply_specials(self, rel: Relation, todo: list[ir.RAtom]):
        rest = []
        for sa in todo:
            vs = [a.var for a in sa.args if a.kind != ir.ArgKind.CONST]
            if all(v in rel.vars for v in vs):
                rel = rel.select(self.special_true(sa, rel))
            else:
                rest.append(sa)
        return rel, rest

    def missing_targets(self, rule: ir.Rule, atom: ir.RAtom, rel: Relation, rows: np.ndarray) -> None:
        """Report (``missing_targets = error``) the first three of the bindings ``rows`` of
        ``rel`` where ``atom`` is an open atom that is not a target (its arguments are built
        only for those)."""
        if self.config.missing_targets != "error":
            return
        for i in np.flatnonzero(rows)[:3]:
            args, _ = self.ground_args(atom, Relation(rel.vars, rel.data[i:i + 1]))
            self.missing_target(rule, atom, args[0])

    def missing_target(self, rule: ir.Rule, atom: ir.RAtom, args_row: np.ndarray) -> None:
        from pslc.data.load import missing_target_diagnostic

        if len(self.missing) >= 10:
            return
        pred = self.model.predicates[atom.predicate]
        pd = self.db.predicates.get(pred.name)
        self.missing.append(missing_target_diagnostic(
            pred.name, [self.db.constants[int(i)] for i in args_row], self.model.rule_line(rule),
            self.model.source.name, rule_text=self.model.rule_text(rule),
            targets_path=pd.targets.path if pd is not None else None,
            source=self.model.source, span=atom.span))


def _count(self, rule: ir.Rule, reference: int, **dropped: int) -> None:
    """Add to a rule's ground-rule count as the reference counts, and to what pslc dropped."""
    self.reference_counts[rule.index] += reference
    for k, v in dropped.items():
        self.dropped[k][rule.index] += v


_Context.count = _count


def _may_be_same_atom(a: ir.RAtom, b: ir.RAtom) -> bool:
    """Whether two atoms of a rule can ground to the same atom (same predicate, no clashing constants)."""
    if a.predicate != b.predicate or a.is_special:
        return False
    return all(not (x.kind == ir.ArgKind.CONST and y.kind == ir.ArgKind.CONST and x.value != y.value)
               for x, y in zip(a.args, b.args))


def estimate(rels: list[Relation]) -> float:
    """Join size estimate: |R1| * prod |Ri| / distinct(shared vars in Ri) (uniformity)."""
    if not rels:
        return 0.0
    order = sorted(rels, key=len)
    est = float(len(order[0]))
    bound = set(order[0].vars)
    rest = order[1:]
    while rest:
        nxt = next((r for r in rest if set(r.vars) & bound), rest[0])
        rest.remove(nxt)
        shared = [v for v in nxt.vars if v in bound]
        if shared and len(nxt):
            distinct = nxt.n_distinct(tuple(shared))
            est *= len(nxt) / max(distinct, 1)
        else:
            est *= len(nxt)
        bound |= set(nxt.vars)
    return est


# ---------------------------------------------------------------- logical ----
def _ground_logical(ctx: _Context, rule: ir.LogicalRule):
    """The ground rows of a logical rule: a list of parts ``(matrix, constant, binding,
    hinge)`` in the canonical order, or ``None``. The join comes in chunks; the rows are
    built over slices of :data:`CHUNK` bindings whatever the chunks were."""
    p_std = [a for a in rule.positive if not a.is_special]
    p_spec = [a for a in rule.positive if a.is_special]
    n_std = [a for a in rule.negative if not a.is_special]
    n_spec = [a for a in rule.negative if a.is_special]

    def bindings() -> Iterator[Relation]:
        for rel in ctx.join_all(rule, p_std, p_spec):
            for sa in n_spec:  # a true comparison in N satisfies the rule
                rel = rel.select(~ctx.special_true(sa, rel))
            yield rel

    parts = [p for p in (_logical_rows(ctx, rule, p_std, n_std, rel) for rel in rebatch(bindings(), CHUNK))
             if p is not None]
    return parts or None


CHUNK = 1 << 14


def _keeps(positive: bool, closed: bool):
    """The table of an index's atoms that leave a ground rule in: observed at 0 in the
    body (``positive``) or at 1 in the head satisfy it, a missing closed atom in the body
    (closed-world 0) too."""
    def make(index: AtomIndex) -> np.ndarray:
        obs = index.kind_t == AtomIndex.OBSERVED
        if not positive:
            return ~(obs & (index.value_t >= 1.0 - EPSILON))
        out = ~(obs & (index.value_t <= EPSILON))
        if closed:
            out &= index.kind_t != AtomIndex.MISSING
        return out
    return make


def _free_like(closed: bool):
    """The table of an index's atoms that are random variables: targets, and for an open
    predicate the atoms that are not listed (an error or a dropped ground rule later)."""
    def make(index: AtomIndex) -> np.ndarray:
        out = index.kind_t == AtomIndex.FREE
        if not closed:
            out |= index.kind_t == AtomIndex.MISSING
        return out
    return make


def _uniform(index: AtomIndex, name: tuple, make):
    """A derived table of ``index``, or ``True``/``False`` when all its entries are."""
    def build(ix: AtomIndex):
        t = make(ix)
        return bool(t[0]) if t.all() or not t.any() else t
    return index.derived(("uniform",) + name, build)


def _logical_rows(ctx: _Context, rule: ir.LogicalRule, p_std, n_std, rel: Relation):
    """Ground rows of a logical rule for the bindings in ``rel``: each atom is looked up
    once (a position into its predicate's tables), the rest are gathers from small tables
    (none where a table is uniform: a target-only or observed-only predicate)."""
    n = len(rel)
    keep = np.ones(n, dtype=bool)
    const = np.full(n, 1.0 - len(p_std))
    free_any: np.ndarray | bool = False  # some atom is a random variable
    entries = []  # (atom, sign, index, position, closed)
    memo: dict = {}  # the codes of the columns, shared by atoms of one predicate
    for sign, atoms in ((1.0, p_std), (-1.0, n_std)):
        for atom in atoms:
            index = ctx.indexes[atom.predicate]
            closed = ctx.closed[atom.predicate]
            pos = ctx.positions(atom, rel, memo)
            ok = _uniform(index, ("keep", sign > 0, closed), _keeps(sign > 0, closed))
            if ok is False:
                keep[:] = False
            elif ok is not True:
                keep &= ok.take(pos)
            if index.has_observed:
                if sign > 0:
                    const += index.value_t.take(pos)
                else:
                    const -= index.value_t.take(pos)
            # an open atom that is not listed would be a random variable too
            fr = _uniform(index, ("free", closed), _free_like(closed))
            if fr is True:
                free_any = True
            elif fr is not False and free_any is not True:
                free_any = fr.take(pos) if free_any is False else free_any | fr.take(pos)
            entries.append((atom, sign, index, pos, closed))
    # a hard ground rule of observed atoms only that they violate: a row without atoms, which
    # no point satisfies (the reference drops ground rules without a target atom)
    violated = None
    if rule.is_hard and free_any is not True:
        violated = keep & (const > CONSTANT_TOLERANCE)
        if free_any is not False:
            violated &= ~free_any
    if free_any is False:
        keep[:] = False
    elif free_any is not True:
        keep &= free_any
    n_lit = len(p_std) + len(n_std)
    # open atoms that are not targets: the reference's PersistedAtomManagementException
    unlisted = None
    for atom, _, _, pos, closed in entries:
        if not closed:
            miss = pos < 0  # the missing entry
            if miss.any():
                miss &= keep
            if miss.any():
                unlisted = miss if unlisted is None else unlisted | miss
                ctx.missing_targets(rule, atom, rel, miss)
    if unlisted is not None:
        keep &= ~unlisted
    counted = int(np.count_nonzero(keep))  # the reference keeps tautologies (and counts them)
    if n_lit >= 2:
        _drop_tautologies(entries, keep)
    ctx.count(rule, counted, tautologies=counted - int(np.count_nonzero(keep)))
    if violated is not None:
        keep |= violated
    rows_idx = np.flatnonzero(keep)
    if len(rows_idx) == 0:
        return None
    if len(rows_idx) == n:
        rows_idx = None  # every row
    mat, binding = _logical_matrix(ctx, rule, rel, entries, rows_idx)
    return mat, const if rows_idx is None else const[rows_idx], binding, n_lit >= 2


def _drop_tautologies(entries: list, keep: np.ndarray) -> None:
    """Clear ``keep`` where one free atom is a positive and a negative literal; only pairs
    of literals over the same predicate whose constants agree can be that atom."""
    for atom_p, sign_p, index_p, pos_p, _ in entries:
        if sign_p < 0:
            continue
        var_p = None
        for atom_n, sign_n, index_n, pos_n, _ in entries:
            if sign_n > 0 or not _may_be_same_atom(atom_p, atom_n):
                continue
            var_p = index_p.var_t[pos_p] if var_p is None else var_p
            keep &= ~((var_p == index_n.var_t[pos_n]) & (var_p >= 0))  # var -1: not free


def _logical_matrix(ctx: _Context, rule: ir.LogicalRule, rel: Relation, entries: list, rows_idx):
    """(matrix, binding) of the kept rows (``None``: all): the free atoms' coefficients
    (rows renumbered 0..) and the bindings."""
    m = len(rel) if rows_idx is None else len(rows_idx)
    entries = [e for e in entries if e[2].has_free]  # a predicate without targets has no variables
    k = len(entries)
    itype = np.int32 if m * k < 2**31 else np.int64
    cols = np.empty((m, k), dtype=np.int32)  # free atoms' variables, -1 for the others
    for j, (_, _, index, pos, _) in enumerate(entries):
        cols[:, j] = index.var32.take(pos if rows_idx is None else pos[rows_idx])
    signs = np.tile(np.array([e[1] for e in entries]), m)
    free = cols >= 0
    if free.all():  # every atom free in every row (the common case): no masks
        indptr = np.arange(0, m * k + 1, max(k, 1), dtype=itype) if k else np.zeros(m + 1, itype)
        indices, data = cols.reshape(-1), signs
    else:
        indptr = np.zeros(m + 1, dtype=itype)
        np.cumsum(free.sum(axis=1, dtype=itype), out=indptr[1:])
        flat = free.reshape(-1)
        indices, data = cols.reshape(-1)[flat], signs[flat]
    mat = sp.csr_matrix((data, indices, indptr), shape=(m, ctx.atoms.n))
    del cols, free, indices, data
    mat.sum_duplicates()  # sorted columns; the same atom twice: its coefficients add up
    rows = rel.data if rows_idx is None else rel.data[rows_idx]
    nv = len(rule.variables)
    if rel.vars == tuple(range(nv)):
        binding = rows.copy() if rows_idx is None else rows
    elif sorted(rel.vars) == list(range(nv)):
        binding = rows[:, [rel.vars.index(v) for v in range(nv)]]
    else:
        binding = np.empty((m, nv), dtype=np.int32)
        binding[:, list(rel.vars)] = rows
    return mat, binding


# ------------------------------------------------------------- arithmetic ----
def _ground_arithmetic(ctx: _Context, rule: ir.ArithmeticRule):
    sumv = rule.sum_variables
    std_terms = [t for t in rule.terms if not t.atom.is_special]
    specials = [t.atom for t in rule.terms if t.atom.is_special]
    rel = _distinct_bindings(ctx, ctx.join_all(rule, [t.atom for t in std_terms], []), sumv)
    if rel is None:
        return None
    rel, _ = ctx._apply_specials(rel, specials)
    n = len(rel)
    if n == 0:
        return None
    r_list, c_list, v_list = [], [], []
    obs_sum = np.zeros(n)
    unlisted = np.zeros(n, dtype=bool)
    card: dict[int, np.ndarray] = {}
    term_parts = []
    for t in std_terms:
        a = t.atom
        if not any(x.kind == ir.ArgKind.SUM for x in a.args):
            kind, var, value = ctx.lookup(a, rel)
            term_parts.append((t, np.arange(n), kind, var, value, rel))
            continue
        b_idx, kind, var, value, cand_vals = _summation_candidates(ctx, rule, a, rel)
        for sv in cand_vals:
            card[sv] = np.bincount(b_idx, minlength=n)
        term_parts.append((t, b_idx, kind, var, value, None))  # a summed atom: not reported
    coef_cache = _CoefficientEvaluator(rule, card, n)
    n_terms = np.zeros(n, dtype=np.int64)  # atoms per ground rule, observed ones included
    n_free = np.zeros(n, dtype=np.int64)  # target atoms per ground rule, whatever their coefficient
    for t, b_idx, kind, var, value, own in term_parts:
        n_terms += np.bincount(b_idx, minlength=n)
        coef = coef_cache.term(t)[b_idx]
        free = kind == AtomIndex.FREE
        obs = kind == AtomIndex.OBSERVED
        n_free += np.bincount(b_idx[free], minlength=n)
        np.add.at(obs_sum, b_idx[obs], coef[obs] * value[obs])
        if not ctx.closed[t.atom.predicate]:
            miss = kind == AtomIndex.MISSING
            if miss.any():
                unlisted[b_idx[miss]] = True
                if own is not None:  # the atom's rows are the bindings'
                    ctx.missing_targets(rule, t.atom, own, miss)
        nz = free & (coef != 0.0)
        r_list.append(b_idx[nz])
        c_list.append(var[nz])
        v_list.append(coef[nz])
    constant = coef_cache.constant()
    rhs = constant - obs_sum
    rr = np.concatenate(r_list) if r_list else np.zeros(0, np.int64)
    cc = np.concatenate(c_list) if c_list else np.zeros(0, np.int64)
    vv = np.concatenate(v_list) if v_list else np.zeros(0)
    mat = sp.csr_matrix((vv, (rr, cc)), shape=(n, ctx.atoms.n))
    mat.sum_duplicates()  # the same atom twice: its coefficients add up (and may cancel)
    mat.data[np.abs(mat.data) <= ZERO_COEFFICIENT] = 0.0  # cancellation up to rounding
    mat.eliminate_zeros()
    keep = keep_arithmetic(ctx, rule, mat, rhs, constant, n_terms, n_free, unlisted)
    rows_idx = np.flatnonzero(keep)
    if len(rows_idx) == 0:
        return None
    mat = mat[rows_idx]
    binding = np.full((len(rows_idx), len(rule.variables)), -1, dtype=np.int32)
    for j, v in enumerate(rel.vars):
        binding[:, v] = rel.data[rows_idx, j]
    return mat, rhs[rows_idx], binding


def _distinct_bindings(ctx: _Context, chunks: Iterator[Relation], sumv) -> Relation | None:
    """The distinct bindings of the variables that are not summed over, first occurrences
    in the join's order (each chunk's distinct projection, then across chunks), or
    ``None`` when the join is empty."""
    held: list[Relation] = []
    for c in chunks:
        plain = tuple(v for v in c.vars if v not in sumv)
        if not plain:
            return Relation((), np.zeros((1, 0), np.int32))
        held.append(c.project(plain).distinct(ctx.radix))
    if not held:
        return None
    rel = Relation(held[0].vars, np.concatenate([h.data for h in held]) if len(held) > 1 else held[0].data)
    return rel.distinct(ctx.radix) if len(held) > 1 else rel


def _summation_candidates(ctx: _Context, rule: ir.ArithmeticRule, atom: ir.RAtom, rel: Relation):
    """Expand a summation atom: for each binding, the rows of its predicate that match."""
    data = ctx.rows[atom.predicate]
    mask = np.ones(len(data), dtype=bool)
    for pos, a in enumerate(atom.args):
        if a.kind == ir.ArgKind.CONST:
            mask &= data[:, pos] == ctx.const_id(a.value)
    cand = data[mask]
    if len(cand) and not ctx.indexes[atom.predicate].unique:
        cand = cand[unique_rows(cand, ctx.radix)]
    fixed = [(pos, a.var) for pos, a in enumerate(atom.args) if a.kind == ir.ArgKind.VAR]
    if fixed:  # the candidates of each binding: its matches in the candidates' value order
        lo, counts, order = Probe(cand, tuple(p for p, _ in fixed), ctx.radix).ranges(
            [rel.column(v) for _, v in fixed])
        b_idx, c_idx = pairs(Matches(lo, counts, order))
    else:
        b_idx = np.repeat(np.arange(len(rel)), len(cand))
        c_idx = np.tile(np.arange(len(cand)), len(rel))
    rows = cand[c_idx]
    sum_pos = {a.var: pos for pos, a in enumerate(atom.args) if a.kind == ir.ArgKind.SUM}
    # filters on this atom's summation variables
    keep = np.ones(len(b_idx), dtype=bool)
    for sv, lits in rule.filters:
        if sv not in sum_pos:
            continue
        for lit in lits:
            truth = _filter_literal(ctx, rule, lit, rel, b_idx, sv, rows[:, sum_pos[sv]])
            keep &= truth != lit.negated
    b_idx, rows = b_idx[keep], rows[keep]
    kind, var, value = ctx.indexes[atom.predicate].lookup(rows)
    return b_idx, kind, var, value, {sv: rows[:, p] for sv, p in sum_pos.items()}


def _filter_literal(ctx, rule, lit: ir.FilterLiteral, rel: Relation, b_idx, sv: int, sv_vals) -> np.ndarray:
    cols = {v: rel.column(v)[b_idx] for v in rel.vars}
    cols[sv] = sv_vals
    sub = Relation(tuple(cols), np.stack([cols[v] for v in cols], axis=1) if cols else
                   np.zeros((len(b_idx), 0), np.int32))
    if lit.atom.is_special:
        return ctx.special_true(lit.atom, sub)
    kind, _, value = ctx.lookup(lit.atom, sub)
    return (kind == AtomIndex.OBSERVED) & (value > 0.0)


class _CoefficientEvaluator:
    """Coefficients per binding; only ``|X|`` makes them vary."""

    def __init__(self, rule: ir.ArithmeticRule, card: dict[int, np.ndarray], n: int):
        self.rule, self.card, self.n = rule, card, n

    def _eval(self, coef, folded):
        if folded is not None:
            return np.full(self.n, folded)
        names = self.rule.variables
        cols = {names[v]: c for v, c in self.card.items()}
        keys = np.stack(list(cols.values()), axis=1) if cols else np.zeros((self.n, 0), np.int64)
        uniq, inv = np.unique(keys, axis=0, return_inverse=True)
        vals = np.array([evaluate_coefficient(coef, dict(zip(cols, map(int, u)))) for u in uniq])
        return vals[inv.reshape(-1)]

    def term(self, t: ir.LinearTerm) -> np.ndarray:
        return self._eval(t.coefficient, t.value)

    def constant(self) -> np.ndarray:
        return self._eval(self.rule.constant, self.rule.constant_value)


# ------------------------------------------------------------------ entry ----
def ground(model: ir.Model, database: ObjectDatabase, config: GroundConfig | None = None) -> GroundProgram:
    """Ground every rule of ``model`` over ``database``.

    Raises:
        GroundingError: a rule would exceed ``config.max_ground_rules``.
        DataError: a ground rule needs an open atom that is not a target
            (with ``missing_targets="error"``, the reference's default).
    """
    config = config or GroundConfig()
    t0 = time.perf_counter()
    ctx = _Context(model, database, config)
    pots, cons = [], []
    bindings: list[np.ndarray] = []
    for rule in model.rules:
        if isinstance(rule, ir.LogicalRule):
            parts = _ground_logical(ctx, rule)
            if parts is None:
                bindings.append(np.zeros((0, len(rule.variables)), np.int32))
                continue
            bindings.append(np.concatenate([p[2] for p in parts]) if len(parts) > 1 else parts[0][2])
            start = 0
            for mat, const, _, hinge in parts:  # one row block per part, binding rows numbered on
                if rule.is_hard:
                    cons.append([mat, -const, rule.index, LE, start])
                else:
                    pots.append([mat, const, rule.index, 2 if rule.squared else 1, hinge, start])
                start += mat.shape[0]
            del parts
        else:
            out = _ground_arithmetic(ctx, rule)
            if out is None:
                bindings.append(np.zeros((0, len(rule.variables)), np.int32))
                continue
            mat, rhs, binding = out
            bindings.append(binding)
            cmp = rule.comparator
            if rule.is_hard:
                if cmp == ">=":
                    cons.append([-mat, -rhs, rule.index, LE, 0])
                else:
                    cons.append([mat, rhs, rule.index, EQ if cmp == "=" else LE, 0])
            else:
                p = 2 if rule.squared else 1
                if cmp in ("<=", "="):
                    pots.append([mat, -rhs, rule.index, p, True, 0])
                if cmp in (">=", "="):
                    pots.append([-mat, rhs, rule.index, p, True, 0])
    if ctx.missing:
        raise DataError(ctx.missing)
    n = ctx.atoms.n
    pot_power = np.repeat(np.array([p[3] for p in pots], np.int8), [p[0].shape[0] for p in pots])
    pot_hinge = np.repeat(np.array([p[4] for p in pots], bool), [p[0].shape[0] for p in pots])
    con_sense = np.repeat(np.array([c[3] for c in cons], np.int8), [c[0].shape[0] for c in cons])
    pot_matrix, pot_constant, pot_rule, pot_binding = _stack(pots, n)
    con_matrix, con_rhs, con_rule, con_binding = _stack(cons, n)
    prog = GroundProgram(
        model=model, database=database, atoms=ctx.atoms,
        pot_matrix=pot_matrix, pot_constant=pot_constant, pot_rule=pot_rule, pot_power=pot_power,
        pot_hinge=pot_hinge, pot_binding=pot_binding,
        con_matrix=con_matrix, con_rhs=con_rhs, con_sense=con_sense, con_rule=con_rule, con_binding=con_binding,
        bindings=bindings, reference_counts=ctx.reference_counts, dropped=ctx.dropped,
        weights=np.array([np.nan if r.weight is None else r.weight for r in model.rules], dtype=np.float64),
    )
    prog.timings["ground_s"] = time.perf_counter() - t0
    return prog


def _stack(parts: list[list], n: int):
    """Stack per-rule parts ``[matrix, constant, rule, ..., first binding row]`` into one CSR
    matrix, the constants, the rule of each row and its binding row, releasing each part once
    copied (the peak stays near the result's size)."""
    rows = np.array([p[0].shape[0] for p in parts], dtype=np.int64)
    nnz = [p[0].nnz for p in parts]
    m, z = int(rows.sum()), int(sum(nnz))
    idx_type = np.int32 if max(z, n) < 2**31 else np.int64
    data, indices = np.empty(z), np.empty(z, dtype=idx_type)
    indptr = np.empty(m + 1, dtype=idx_type)
    const = np.empty(m)
    rule = np.repeat(np.array([p[2] for p in parts], np.int32), rows)
    binding = np.empty(m, dtype=np.int32)
    at_r = at_z = 0
    for i, (k, q) in enumerate(zip(rows.tolist(), nnz)):
        mat = parts[i][0]
        data[at_z:at_z + q] = mat.data
        indices[at_z:at_z + q] = mat.indices
        indptr[at_r:at_r + k] = mat.indptr[:-1] + at_z
        const[at_r:at_r + k] = parts[i][1]
        binding[at_r:at_r + k] = np.arange(parts[i][-1], parts[i][-1] + k, dtype=np.int32)
        parts[i][0] = parts[i][1] = mat = None
        at_r, at_z = at_r + k, at_z + q
    indptr[m] = z
    return sp.csr_matrix((data, indices, indptr), shape=(m, n)), const, rule, binding


def rule_estimates(model: ir.Model, db: ObjectDatabase) -> list[float | None]:
    """The grounder's join-size estimate of each rule's grounding query (its size check)."""
    ctx = _Context(model, db, GroundConfig())
    out: list[float | None] = []
    for r in model.rules:
        atoms = [a for a in (r.positive if isinstance(r, ir.LogicalRule) else [t.atom for t in r.terms])
                 if not a.is_special]
        try:
            rels = [ctx.relation(a) for a in atoms]
            if isinstance(r, ir.ArithmeticRule) and r.sum_variables:
                rels = [rel.project(tuple(v for v in rel.vars if v not in r.sum_variables)).distinct(ctx.radix)
                        for rel in rels]
                rels = [rel for rel in rels if rel.vars] or rels[:1]
            est = float(estimate(rels))
        except Exception:  # noqa: BLE001 - an estimate is best effort
            est = None
        if est is not None and isinstance(r, ir.ArithmeticRule) and not r.is_hard and r.comparator == "=":
            est *= 2  # a weighted `=` grounds two hinges
        out.append(est)
    return out
