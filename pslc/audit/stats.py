"""Per-rule figures on data: estimated and actual ground counts, and at the MAP state each
rule's share of the objective, mean distance to satisfaction and violated groundings."""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from pslc.data.database import ObjectDatabase
from pslc.diagnostics import Diagnostic
from pslc.ground.text import rule_source
from pslc.model import ir

VIOLATED = 1e-6  # a distance (or a constraint violation) above this counts as violated


@dataclass
class RuleStats:
    """One row of the audit's per-rule table. Figures that need data or a MAP state are
    ``None`` without them."""

    index: int
    line: int
    text: str
    kind: str  # "logical" or "arithmetic"
    hard: bool
    weight: float | None
    squared: bool
    estimated: float | None = None  # join-size estimate of the grounding query
    ground: int | None = None  # ground rules (potentials + constraints)
    can_activate: int | None = None  # ground potentials that some value of the targets makes positive
    objective: float | None = None  # Σ w·φ^p at the MAP state
    share: float | None = None  # objective / total objective
    mean_distance: float | None = None  # mean φ (soft) or mean violation (hard)
    violated: float | None = None  # fraction of groundings with φ > 1e-6 (hard: violation)
    tight: float | None = None  # hard rules: fraction of groundings holding with equality
    fires: bool | None = None

    def to_dict(self) -> dict:
        return asdict(self)


def base_stats(model: ir.Model) -> list[RuleStats]:
    out = []
    for r in model.rules:
        out.append(RuleStats(r.index, model.rule_line(r), rule_source(model, r), r.kind, r.is_hard,
                             r.weight, r.squared))
    return out


def estimates(model: ir.Model, db: ObjectDatabase) -> list[float | None]:
    """The grounder's join-size estimate of each rule's grounding query (its size check)."""
    from pslc.ground.grounder import rule_estimates

    return rule_estimates(model, db)


def predicates_without_data(model: ir.Model, db: ObjectDatabase) -> list[Diagnostic]:
    """PSL306 for predicates that the rules use and the data never mentions."""
    out = []
    for p in model.predicates:
        pd = db.predicates.get(p.name)
        if pd is not None and (len(pd.observed) or len(pd.targets)):
            continue
        needing = [r for r in model.rules
                   if any(a.predicate == p.id for a in
                          (r.positive if isinstance(r, ir.LogicalRule) else [t.atom for t in r.terms]))]
        first = next((a.span for r in model.rules for a in _atoms(r) if a.predicate == p.id), None)
        lines = sorted({model.rule_line(r) for r in needing})
        what = (f"; the rule{'s' if len(lines) > 1 else ''} on line{'s' if len(lines) > 1 else ''} "
                f"{', '.join(map(str, lines))} never ground{'s' if len(lines) == 1 else ''}" if lines else "")
        out.append(Diagnostic(
            "PSL306", f"`{p.name}` has no observations and no targets in the data{what}",
            source=model.source, span=first, label="no data",
            help=f"add `{p.name.lower()}_obs.tsv` (observations) or `{p.name.lower()}_targets.tsv`, "
                 "or check the predicate's name in the data config"))
    return out


def _atoms(r: ir.Rule):
    if isinstance(r, ir.LogicalRule):
        return list(r.positive) + list(r.negative)
    return [t.atom for t in r.terms]


def ground_stats(stats: list[RuleStats], compiled) -> None:
    """Actual counts, and which potentials can ever be active (from the lowering)."""
    from pslc.backend.conic import NEVER

    prog = compiled.program
    counts = prog.ground_counts()
    n = len(stats)
    never = compiled.inverse.slack_of_potential == NEVER
    live = np.bincount(prog.pot_rule[~never], minlength=n) if prog.n_potentials else np.zeros(n, int)
    for s in stats:
        s.ground = int(counts[s.index])
        if s.hard:
            s.can_activate = None
            s.fires = s.ground > 0
        else:
            s.can_activate = int(live[s.index])
            s.fires = s.can_activate > 0


def map_stats(stats: list[RuleStats], sol) -> None:
    """Objective share, mean distance and violated fraction at the MAP state ``sol``."""
    prog = sol.program
    n = len(stats)
    obj = sol.rule_objective()
    total = float(obj.sum())
    d = sol.distances
    cnt = np.bincount(prog.pot_rule, minlength=n).astype(float)
    dist = np.bincount(prog.pot_rule, weights=d, minlength=n)
    bad = np.bincount(prog.pot_rule, weights=(d > VIOLATED).astype(float), minlength=n)
    viol = prog.constraint_violation(sol.values) if prog.n_constraints else np.zeros(0)
    lhs = prog.con_matrix @ sol.values if prog.n_constraints else np.zeros(0)
    tight_rows = np.abs(lhs - prog.con_rhs) <= VIOLATED if prog.n_constraints else np.zeros(0, bool)
    ccnt = np.bincount(prog.con_rule, minlength=n).astype(float)
    cviol = np.bincount(prog.con_rule, weights=viol, minlength=n)
    cbad = np.bincount(prog.con_rule, weights=(viol > VIOLATED).astype(float), minlength=n)
    ctight = np.bincount(prog.con_rule, weights=tight_rows.astype(float), minlength=n)
    for s in stats:
        i = s.index
        if s.hard:
            if ccnt[i]:
                s.mean_distance = float(cviol[i] / ccnt[i])
                s.violated = float(cbad[i] / ccnt[i])
                s.tight = float(ctight[i] / ccnt[i])
        else:
            s.objective = float(obj[i])
            s.share = float(obj[i] / total) if total > 0 else 0.0
            if cnt[i]:
                s.mean_distance = float(dist[i] / cnt[i])
                s.violated = float(bad[i] / cnt[i])


def never_fire_diagnostics(model: ir.Model, stats: list[RuleStats], no_data: set[int]) -> list[Diagnostic]:
    """PSL307 for rules with no ground rule that can ever be active."""
    out = []
    for s in stats:
        if s.fires is not False:
            continue
        rule = model.rules[s.index]
        if s.ground == 0:
            why = "it has no groundings on this data"
            preds = sorted({model.predicates[a.predicate].name for a in
                            (rule.positive if isinstance(rule, ir.LogicalRule) else [t.atom for t in rule.terms])
                            if not a.is_special and a.predicate in no_data})
            if preds:
                why += f" (no `{'`, `'.join(preds)}` data)"
        else:
            why = (f"each of its {s.ground} groundings is satisfied whatever the targets' values "
                   "(the observed atoms already decide it)")
        out.append(Diagnostic("PSL307", f"rule on line {s.line} never fires: {why}", source=model.source,
                              span=rule.span, label="no active ground rule",
                              help="check the data of the rule's body predicates, or drop the rule"))
    return out
