"""PSL3xx: audit. Findings about a rule set as a whole (``pslc audit``): rules that
contradict each other, hard rules that cannot hold together, target atoms that no rule
can move, rules that never ground; with data, infeasible hard constraints (a minimal
conflicting subset) and rules that never fire.

PSL301-PSL305 need only the rules (and the schema); PSL306-PSL309 need data.
"""

from pslc.codes import Code, Severity

E, W, I = Severity.ERROR, Severity.WARNING, Severity.INFO

CODES = (
    Code("PSL301", "contradicting-rules", W, "two rules with the same or a subsumed body and opposite heads",
         what="Reports two logical rules where one rule's body is the other's body or a part of it "
              "(up to renaming variables) and the heads are opposite literals, e.g. `A(X) >> B(X)` and "
              "`A(X) & C(X) >> ~B(X)`. Whenever the longer body holds, one rule pushes the head atom up "
              "and the other pushes it down; both weights are shown.",
         why="The two rules fight over the same atom on the same evidence: only their weight ratio "
             "decides the outcome (for two squared rules with their bodies true the optimum is "
             "`w1 / (w1 + w2)`), and with a hard rule the weighted one has no effect at all.",
         example="0.8: ONWALKWAY(O) >> ISPED(O) ^2\n0.5: ONWALKWAY(O) & ONPOLE(O) >> ~ISPED(O) ^2",
         instead="0.8: ONWALKWAY(O) & ~ONPOLE(O) >> ISPED(O) ^2\n0.5: ONWALKWAY(O) & ONPOLE(O) >> ~ISPED(O) ^2"),
    Code("PSL302", "hard-rules-never-hold", E, "hard rules that cannot all hold whenever they ground together",
         what="Builds the smallest grounding in which two hard rules (or one hard arithmetic rule) share "
              "an atom, with every atom free in [0, 1], and decides with an LP whether their "
              "constraints can hold together. They cannot: every dataset that grounds them this way "
              "makes MAP inference infeasible.",
         why="The reference does not check hard constraints: its ADMM returns an answer that silently "
             "violates them (linqs/psl issue #211). pslc refuses to solve an infeasible program.",
         example="ISTYPE(O, +T) = 1 .\nISTYPE(O, 'ped') + ISTYPE(O, 'car') >= 1.5 .",
         instead="ISTYPE(O, +T) = 1 .\nISTYPE(O, 'ped') + ISTYPE(O, 'car') >= 0.5 ."),
    Code("PSL303", "hard-rules-conflict-on-data", W, "hard rules that conflict when their observed atoms are true",
         what="Like PSL302, but the conflict needs the observed (closed) atoms of the shared grounding "
              "to be true: the rules hold together on some data and not on other data.",
         why="A dataset in which both bodies are observed true for the same constants has no MAP "
             "state; `pslc audit --data` finds such groundings (PSL308).",
         example="ONWALKWAY(O) >> ISPED(O) .\nONPOLE(O) >> ~ISPED(O) .",
         instead="ONWALKWAY(O) & ~ONPOLE(O) >> ISPED(O) .\nONPOLE(O) >> ~ISPED(O) ."),
    Code("PSL304", "target-not-pushed", W, "target atoms that no rule can push up, or down",
         what="For every open predicate, and every constant its arguments take in the rules or the "
              "schema's domains (e.g. `ISTYPE(_, 'tr_signal', _)`), lists the rules that can raise its "
              "atoms (non-negated heads, negated body atoms, arithmetic rules bounding them from below) "
              "and lower them. Reports the atoms that no rule raises, or that only hard arithmetic "
              "constraints (such as a sum-to-one) raise, and likewise for lowering.",
         why="Such atoms are not inferred from evidence: an atom that only appears in rule bodies is "
             "pushed to 0 by every rule that reads it, and gets its value only from what the "
             "constraints leave over.",
         example="1: HASCOLOR(O, 'red') >> ISTYPE(O, 'sign')\n1: ISTYPE(O, 'signal') >> NEAR(O)\n"
                 "ISTYPE(O, +T) = 1 .",
         instead="1: HASCOLOR(O, 'red') >> ISTYPE(O, 'sign')\n1: HASLIGHT(O) >> ISTYPE(O, 'signal')\n"
                 "ISTYPE(O, +T) = 1 ."),
    Code("PSL305", "rule-never-grounds", W, "a rule that no data can ground",
         what="Reports rules whose grounding query can never match: a comparison that is always false "
              "(`X != X`, `'a' == 'b'`, `X % X`), or a variable used in argument positions whose "
              "declared domains have no constant in common, or compared with a constant outside them.",
         why="The rule contributes nothing on any data; usually a typo in a constant or a variable name.",
         example="1: INTERSECTIONUNDER(O, R) & HASCOLOR(O, R) >> ISTYPE(O, 'ped')",
         instead="1: INTERSECTIONUNDER(O, R) & HASCOLOR(O, C) >> ISTYPE(O, 'ped')"),
    Code("PSL306", "predicate-without-data", W, "a predicate that the rules use but the data never mentions",
         what="Reports a predicate with no observations and no targets in the data. Every rule that "
              "needs its atoms in the grounding query (its positive body atoms) never grounds.",
         why="Usually a missing or misnamed data file, or the wrong split.",
         example="hascolour_obs.tsv   (the rules say HASCOLOR)",
         instead="hascolor_obs.tsv"),
    Code("PSL307", "rule-never-fires", W, "a rule with no ground rule that can ever be active on this data",
         what="Reports a rule that grounds to nothing on this data, or whose every grounding is "
              "satisfied for any value of the targets (the hinge can never become positive).",
         why="The rule does not take part in inference on this data: its weight cannot matter, and "
             "a learned weight for it is meaningless.",
         example="1: DISTANCE(O1, O2) & ISTYPE(O2, 'ped') >> ISTYPE(O1, 'ped')   (no DISTANCE rows)",
         instead="check the data of the rule's body predicates"),
    Code("PSL308", "infeasible-hard-constraints", E, "the hard constraints cannot all hold on this data",
         what="Decides with an LP (Clarabel) whether all ground hard constraints and the box [0, 1] "
              "have a common solution. When they do not, reports a minimal conflicting subset of ground "
              "constraints (removing any one of them makes the rest feasible), with the rules' lines, "
              "the constants that ground them, and the multipliers that prove the conflict "
              "(a Farkas certificate: the weighted sum of the constraints reads `0 <= -1`).",
         why="No MAP state exists. The reference's ADMM returns values that violate the constraints "
             "without a word (linqs/psl issue #211); `pslc infer` fails with this explanation.",
         example="ONWALKWAY(O) >> ISPED(O) .\nONPOLE(O) >> ~ISPED(O) .\n"
                 "with ONWALKWAY('o2') and ONPOLE('o2') both observed 1",
         instead="ONWALKWAY(O) & ~ONPOLE(O) >> ISPED(O) .\nONPOLE(O) >> ~ISPED(O) ."),
    Code("PSL309", "audit-skipped", I, "an audit step that could not run",
         what="Reports a data check that was skipped, with the reason: grounding failed, the solver "
              "did not converge, or the step was turned off.",
         example="pslc audit model.psl --data data/ --no-solve",
         instead="pslc audit model.psl --data data/"),
    Code("PSL310", "atom-not-a-target", E, "`pslc explain` was asked about an atom that is not a target",
         what="Reports an `--atom` that does not parse, names an unknown predicate, or is not one of the "
              "target (open) atoms of the ground program: an observed atom, or one no data lists.",
         why="Only target atoms get a value from inference; an observed atom's value is its data.",
         example="pslc explain paper.psl --data d/ --atom \"ISTYPE(o3, ped)\"",
         instead="pslc explain paper.psl --data d/ --atom \"ISTYPE('o03', 'ped', 'img0007')\""),
)
