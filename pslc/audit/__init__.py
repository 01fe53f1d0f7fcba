"""``pslc audit``: is a rule set consistent, and what does each rule do on the data?

Without data (symbolic): contradicting rules (PSL301), hard rules that cannot hold together
(PSL302, PSL303), target atoms that no rule can push up or down (PSL304), rules that can never
ground (PSL305), and every lint check (reused from :mod:`pslc.lint`, not repeated).
With data: exact feasibility of the ground hard constraints with a minimal conflicting subset
when they are infeasible (PSL308), predicates without data (PSL306), rules that never fire
(PSL307), and a per-rule table (estimated and actual ground counts, share of the MAP
objective, mean distance to satisfaction, violated groundings).

Example:
    >>> from pslc.audit import audit, render_report
    >>> report = audit("rules/street/paper.psl")
    >>> sorted({d.code for d in report.diagnostics})
    ['PSL202', 'PSL203', 'PSL204', 'PSL205', 'PSL304']
"""

from pslc.audit.report import render_html, render_json, render_report, render_text, to_json_dict
from pslc.audit.run import AuditReport, DataAudit, audit, audit_data, audit_model
from pslc.audit.stats import RuleStats
from pslc.audit.symbolic import symbolic_diagnostics
from pslc.backend.feasibility import (
                                    Conflict,
                                    ConflictRow,
                                    Feasibility,
                                    check_feasibility,
                                    feasibility_diagnostics,
                                    infeasibility_diagnostics,
)

__all__ = ["AuditReport", "Conflict", "ConflictRow", "DataAudit", "Feasibility", "RuleStats", "audit", "audit_data",
           "audit_model", "check_feasibility", "feasibility_diagnostics", "infeasibility_diagnostics",
           "render_html", "render_json", "render_report", "render_text", "symbolic_diagnostics",
           "to_json_dict"]
