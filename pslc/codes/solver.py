"""PSL5xx: the solver and the convex program."""

from pslc.codes import Code
from pslc.diagnostics import Severity

E = Severity.ERROR

CODES = (
    Code("PSL501", "negative-weight", E, "a negative weight makes the MAP problem non-convex",
         what="Rejects a rule weight below zero before solving.",
         why="The reference parses negative weights and then optimises a non-convex objective with "
             "ADMM, which has no guarantee; pslc's answer is exact, so it needs convexity.",
         example="-1.0: Smokes(A) >> Cancer(A)", instead="1.0: Smokes(A) >> ~Cancer(A)"),
    Code("PSL504", "weight-out-of-range", E, "a weight beyond the largest pslc solves with (1e300)",
         what="Rejects a rule weight above 1e300 (or one that overflows to infinity, such as `1e400`) "
              "before solving. Weights up to that are solved exactly: the solver works on the weights "
              "divided by the largest one, which leaves the MAP state unchanged.",
         why="The objective is a sum of weight × distance terms; beyond 1e300 it overflows double "
             "precision. The reference reads weights as float32 and turns `1e40` into Infinity.",
         example="1e400: Smokes(A) >> Cancer(A)", instead="1e30: Smokes(A) >> Cancer(A)   // or a hard rule: `.`"),
    Code("PSL502", "infeasible-constraints", E, "the hard constraints cannot all hold on this data",
         what="Reports the hard rules (with the constants that ground them) whose ground constraints "
              "contradict each other, from the solver's certificate of infeasibility.",
         why="The reference's ADMM returns an answer that silently violates them (its issue #211).",
         example="A(X) >> B(X) .\nA(X) >> ~B(X) .   with A('x') observed at 1",
         instead="make one of the rules soft: 1.0: A(X) >> ~B(X)"),
    Code("PSL503", "solver-failed", E, "the solver stopped before reaching the optimum",
         what="Iteration or time limit, or numerical trouble.",
         why="The answer would not be the MAP state.",
         instead="raise `max_iter` / `time_limit` in the solver settings"),
)
