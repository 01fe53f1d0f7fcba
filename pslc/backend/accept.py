"""Whether a solver answer may be given out as the MAP state.

A solve that Clarabel calls ``AlmostSolved`` or ``InsufficientProgress``
(``optimal_inaccurate``) met looser tolerances than asked; with extreme weights
(``1e100``) such an answer can break the hard constraints outright (every ISTYPE
at 0, so no sum-to-one holds). Two rules, checked before anything is written:

* an answer that violates a hard constraint by more than :func:`violation_limit`
  is never a result (PSL511), whatever was asked;
* an ``optimal_inaccurate`` answer is an error (PSL510) unless the caller accepts
  it (``SolverConfig.accept_inaccurate``, ``--accept-inaccurate``).
"""

from __future__ import annotations

import numpy as np

from pslc.backend.solution import Solution, Status
from pslc.diagnostics import Diagnostic


def violation_limit(tol_feas: float) -> float:
    """The largest hard-constraint violation an answer may have: ten times the
    feasibility tolerance, and never below 1e-6 (the precision values are written with)."""
    return max(1e-6, 10.0 * tol_feas)


def acceptance_diagnostics(sol: Solution, tol_feas: float, accept_inaccurate: bool) -> list[Diagnostic]:
    """Empty when ``sol`` may be used; else the errors that say why not."""
    if sol.status not in (Status.OPTIMAL, Status.OPTIMAL_INACCURATE):
        return []  # failures are reported by the caller
    prog = sol.program
    model = prog.model
    path = model.source.name
    biggest = float(np.max(np.abs(sol.weights))) if len(sol.weights) else 0.0
    scale_help = (f"the largest weight is {biggest:.3g}; weights far apart (or near 1e100) exceed the "
                  "solver's precision: rescale them" if biggest > 1e6 else
                  "tighten or loosen `--tolerance`, or check the model's scale")
    viol = prog.constraint_violation(sol.values) if prog.n_constraints else np.zeros(0)
    limit = violation_limit(tol_feas)
    if viol.size and float(viol.max()) > limit:
        row = int(np.argmax(viol))
        rule = model.rules[int(prog.con_rule[row])]
        return [Diagnostic("PSL511", f"the solver's answer ({sol.status.value}) violates a hard constraint by "
                           f"{float(viol.max()):.1e}, more than the tolerance {limit:.0e}; it is not a MAP "
                           f"state and was not written", path=path, line=model.rule_line(rule),
                           notes=(f"{int((viol > limit).sum())} of {viol.size} constraint rows are violated; "
                                  f"the worst is a grounding of the rule on this line",),
                           help=scale_help)]
    if sol.status is Status.OPTIMAL_INACCURATE and not accept_inaccurate:
        return [Diagnostic("PSL510", "the solver reached only an inaccurate optimum (optimal_inaccurate); "
                           "nothing was written", path=path,
                           notes=(f"hard constraints hold to {float(viol.max()) if viol.size else 0.0:.1e}",),
                           help=scale_help + "; or pass --accept-inaccurate to take the answer as it is")]
    return []
