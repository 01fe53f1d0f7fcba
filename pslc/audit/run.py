"""The audit: lint + symbolic checks on the rules, then (with data) grounding, exact
feasibility of the hard constraints, per-rule figures and the MAP state."""

from __future__ import annotations

import time
from dataclasses import dataclass, field, fields

from pslc.audit.stats import (
    RuleStats,
    base_stats,
    estimates,
    ground_stats,
    map_stats,
    never_fire_diagnostics,
    predicates_without_data,
)
from pslc.audit.symbolic import symbolic_diagnostics
from pslc.backend.feasibility import Feasibility, check_feasibility, feasibility_diagnostics
from pslc.data.database import ObjectDatabase
from pslc.diagnostics import Diagnostic, Severity, sort_key
from pslc.errors import PslcError
from pslc.model import ir
from pslc.pipeline import CONFIG_SUFFIXES


@dataclass(kw_only=True)
class DataFigures:
    """What the data checks measure: feasibility of the hard constraints, the MAP state and
    the size of the ground program (``None`` where a check did not run). Both
    :class:`DataAudit` (what :func:`audit_data` returns) and :class:`AuditReport` carry
    them, declared once here."""

    feasibility: Feasibility | None = None
    map_status: str | None = None
    objective: float | None = None
    atoms: int | None = None
    ground_rules: int | None = None

    def take_figures(self, other: DataFigures) -> None:
        """Copy ``other``'s figures into this one."""
        for f in fields(DataFigures):
            setattr(self, f.name, getattr(other, f.name))


@dataclass
class AuditReport(DataFigures):
    """Everything ``pslc audit`` found. ``rules`` is empty when the model did not load."""

    model_path: str
    data_path: str | None
    diagnostics: list[Diagnostic] = field(default_factory=list)
    rules: list[RuleStats] = field(default_factory=list)
    timings: dict = field(default_factory=dict)
    model: ir.Model | None = None

    def count(self, severity: Severity) -> int:
        return sum(d.severity is severity for d in self.diagnostics)

    @property
    def has_errors(self) -> bool:
        return self.count(Severity.ERROR) > 0

    @property
    def status(self) -> str:
        if self.has_errors:
            return "error"
        return "warning" if self.count(Severity.WARNING) else "ok"

    def exit_code(self, strict: bool = False) -> int:
        return 1 if self.has_errors or (strict and self.count(Severity.WARNING)) else 0


def _dedupe(diags: list[Diagnostic]) -> list[Diagnostic]:
    seen, out = set(), []
    for d in diags:
        key = (d.code, d.message, d.file, d.location()[:2])
        if key not in seen:
            seen.add(key)
            out.append(d)
    return sorted(out, key=sort_key)


def audit_model(model: ir.Model) -> list[Diagnostic]:
    """The symbolic checks (PSL301-PSL305) of a resolved model."""
    return symbolic_diagnostics(model)


@dataclass
class DataAudit(DataFigures):
    """What the data checks found: diagnostics, per-rule figures, and the figures of
    :class:`DataFigures` (feasibility, the MAP state)."""

    rules: list[RuleStats]
    diagnostics: list[Diagnostic] = field(default_factory=list)
    timings: dict = field(default_factory=dict)


def audit_data(model: ir.Model, database: ObjectDatabase, *, rules: list[RuleStats] | None = None,
               ground_config=None, solver=None, solve: bool = True, max_conflicts: int = 5) -> DataAudit:
    """Ground, decide feasibility and solve; ``rules``: the per-rule figures to extend
    (by default the model's base figures)."""
    from pslc.pipeline import compile as compile_program

    t0 = time.perf_counter()
    stats = rules or base_stats(model)
    report = DataAudit(stats)
    for s, est in zip(stats, estimates(model, database)):
        s.estimated = est
    no_data = predicates_without_data(model, database)
    report.diagnostics += no_data
    missing = {p.id for p in model.predicates
               if p.name not in database.predicates or not (len(database.predicates[p.name].observed)
                                                             or len(database.predicates[p.name].targets))}
    try:
        compiled = compile_program(model, database, ground_config=ground_config, solver=solver)
    except PslcError as e:
        report.diagnostics += list(e.diagnostics)
        report.diagnostics.append(Diagnostic("PSL309", "data checks skipped: grounding failed",
                                             source=model.source, span=model.rules[0].span if model.rules else None,
                                             help="fix the problems above and run the audit again"))
        return report
    report.timings["ground_s"] = time.perf_counter() - t0
    prog = compiled.program
    report.atoms = prog.n_atoms
    report.ground_rules = int(prog.ground_counts().sum())
    ground_stats(stats, compiled)
    report.diagnostics += never_fire_diagnostics(model, stats, missing)
    t1 = time.perf_counter()
    feas = check_feasibility(prog, max_conflicts)
    report.timings["feasibility_s"] = time.perf_counter() - t1
    report.feasibility = feas
    report.diagnostics += feasibility_diagnostics(prog, feas)
    if not solve:
        report.diagnostics.append(Diagnostic("PSL309", "MAP figures skipped (`--no-solve`)", source=model.source,
                                             span=model.rules[0].span if model.rules else None))
        return report
    if not feas.feasible:
        return report
    t2 = time.perf_counter()
    sol = compiled.solve(check=False)
    report.timings["solve_s"] = time.perf_counter() - t2
    report.map_status = sol.status.value
    if sol.status.ok:
        report.objective = sol.objective
        map_stats(stats, sol)
    else:
        report.diagnostics.append(Diagnostic(
            "PSL309", f"MAP figures skipped: the solver stopped with `{sol.status.value}`",
            source=model.source, span=model.rules[0].span if model.rules else None,
            help="raise the solver's `max_iter`, or check the model's scale"))
    return report


def _lint(path: str, schema, model: ir.Model | None, data: str | None) -> list[Diagnostic]:
    from pslc.api import lint_file, lint_text

    if path.lower().endswith(CONFIG_SUFFIXES):
        if model is None:
            return []
        return lint_text(model.source.text, model.source.name, schema, data=path)
    return lint_file(path, schema, data=data)


def audit(model_path: str, data: str | None = None, schema: str | None = None, *, lint: bool = True,
          solve: bool = True, max_conflicts: int = 5, ground_config=None, solver=None,
          duplicates: str = "first") -> AuditReport:
    """Audit a rule file (``MODEL.psl``, optionally with data) or a runtime config.

    Lint diagnostics (PSL0xx-PSL2xx, from :func:`pslc.api.lint_file`) come first, then the
    audit's own (PSL3xx), then data and grounding problems. Nothing is raised for problems
    of the input: they are diagnostics of the report.
    """
    from pslc.front import load

    t0 = time.perf_counter()
    report = AuditReport(model_path, data)
    model = None
    dataset = None
    with_data = data is not None or model_path.lower().endswith(CONFIG_SUFFIXES)
    try:
        if with_data:
            from pslc.pipeline import load_inputs

            try:
                inputs = load_inputs(model_path, data, schema, duplicates=duplicates)
                model, dataset = inputs.model, inputs.dataset
                report.data_path = inputs.data_path
            except PslcError as e:
                if model_path.lower().endswith(CONFIG_SUFFIXES):
                    raise
                report.diagnostics += [d for d in e.diagnostics]
                model = load(model_path, schema=schema, data=data, duplicates=duplicates)
        else:
            model = load(model_path, schema=schema, duplicates=duplicates)
    except PslcError as e:
        report.diagnostics += list(e.diagnostics)
    if lint:
        try:
            report.diagnostics += _lint(model_path, schema, model, data)
        except PslcError as e:
            report.diagnostics += list(e.diagnostics)
    if model is not None:
        report.model = model
        report.rules = base_stats(model)
        report.diagnostics += audit_model(model)
        if dataset is not None:
            found = audit_data(model, dataset.infer, rules=report.rules, ground_config=ground_config,
                               solver=solver, solve=solve, max_conflicts=max_conflicts)
            report.rules = found.rules
            report.diagnostics += found.diagnostics
            report.timings.update(found.timings)
            report.take_figures(found)
    report.diagnostics = _dedupe(report.diagnostics)
    report.timings["total_s"] = time.perf_counter() - t0
    return report
