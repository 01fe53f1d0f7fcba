"""PSL2xx: lints. The reference accepts all of these rules; each is likely a mistake.

PSL201-PSL214 are checks on a resolved model (``pslc/lint/checks/``);
PSL280-PSL291 report problems with the linter's own input: unreadable files and
configuration.
"""

from pslc.codes import Code, Severity

E, W, I = Severity.ERROR, Severity.WARNING, Severity.INFO

CODES = (
    Code("PSL201", "singleton-variable", W, "a variable that appears only once in a rule",
         what="Reports a variable used once in a rule of two or more atoms. Single-literal rules "
              "(priors such as `0.01: ~HASCAT(A, C)`) and one-atom arithmetic rules are exempt.",
         why="A variable used once joins nothing: the rule is grounded once per constant it can take, "
             "which multiplies the ground rules and is usually a misspelt name.",
         example="1: Lived(P1, L1) & Lived(P2, L2) >> Knows(P1, P2) ^2",
         instead="1: Lived(P1, L) & Lived(P2, L) >> Knows(P1, P2) ^2"),
    Code("PSL202", "duplicate-rule", W, "a rule equal to an earlier one (or its contrapositive)",
         what="Reports a rule whose clause equals an earlier rule's, weight ignored: the same atoms, "
              "reordered, or moved across the arrow (`A >> B` and `~B >> ~A`). Both locations and "
              "weights are shown.",
         why="The reference keeps only the first of the two (`Model.addRule` logs a warning and skips "
             "the second), so the second weight silently has no effect. pslc does the same by default; "
             "`duplicates = \"sum\"` in `[tool.pslc.lint]` sums the weights instead.",
         example="0.542: HASCOLOR(O, 'white', I) >> ISTYPE(O, 'tr_sign', I) ^2\n"
                 "0.841: HASCOLOR(O, 'white', I) >> ISTYPE(O, 'tr_sign', I) ^2",
         instead="0.542: HASCOLOR(O, 'white', I) >> ISTYPE(O, 'tr_sign', I) ^2"),
    Code("PSL203", "asymmetric-percent", W, "`%` in a rule that is not symmetric in its two variables",
         what="Reports `A % B` (also `A ^ B`) in a rule that changes when `A` and `B` are swapped.",
         why="`A % B` holds only when `A` sorts before `B` (string order of the constants), so only one "
             "of each pair is grounded. That is right for a symmetric rule, where the other direction "
             "would be a second copy of the same ground rule; otherwise one direction is silently "
             "lost. Usually `!=` (\"another object\") was meant.",
         example="1: (O1 % O2) & DISTANCE(O1, O2, I) & ISTYPE(O2, 'ped', I) >> ISTYPE(O1, 'ped', I)",
         instead="1: (O1 != O2) & DISTANCE(O1, O2, I) & ISTYPE(O2, 'ped', I) >> ISTYPE(O1, 'ped', I)"),
    Code("PSL204", "possibly-same-object", W, "two variables of one type that can bind the same constant",
         what="Reports two variables of the same argument type (they fill the same predicate "
              "positions) that never appear together in one atom and are not kept apart by `!=` or "
              "`%`. Such a rule reads as if they were different objects, but grounding also binds "
              "both to the same constant.",
         why="With `O3 = O1` the rule below says that a traffic sign near a pedestrian makes the sign "
             "itself a pedestrian: `DISTANCE` is symmetric, so the binding is always available.",
         example="1: DISTANCE(O1, O2, I) & DISTANCE(O2, O3, I) & ISTYPE(O3, 'tr_sign', I)\n"
                 "   >> ISTYPE(O1, 'ped', I)",
         instead="1: DISTANCE(O1, O2, I) & DISTANCE(O2, O3, I) & ISTYPE(O3, 'tr_sign', I)\n"
                 "   & (O1 != O3) >> ISTYPE(O1, 'ped', I)"),
    Code("PSL205", "negligible-weight", W, "a weight below 1 % of the largest weight",
         what="Reports a positive weight smaller than `weight-ratio` (default 0.01) times the largest "
              "weight of the file.",
         why="Such a rule has no effect on the MAP state in practice, yet it is grounded and solved. "
             "Learned weights near zero mean the rule did not help.",
         example="0.957: A(X) >> B(X) ^2\n3.2E-5: C(X) >> B(X) ^2",
         instead="0.957: A(X) >> B(X) ^2"),
    Code("PSL206", "non-positive-weight", W, "a weight that is zero or negative",
         why="A zero weight turns the rule off. A negative weight rewards violating the rule, which "
             "makes the objective non-convex (and unbounded below for hinges); the reference accepts "
             "both without a word. pslc refuses to solve with a negative weight (PSL501); the "
             "warning says so.",
         example="-1.0: Friends(A, B) >> Knows(A, B)",
         instead="1.0: Friends(A, B) >> ~Knows(A, B)"),
    Code("PSL207", "unused-predicate", W, "a declared predicate that no rule uses",
         what="Reports a predicate of the schema file that appears in no rule (needs a schema).",
         why="Usually a rule was deleted or a name is misspelt in the rules.",
         example="[predicates.HASCOLOUR]\nargs = [\"object\", \"color\", \"image\"]",
         instead="remove the declaration, or use the predicate in a rule"),
    Code("PSL208", "never-observed-predicate", W, "an open (target) predicate that no rule infers",
         what="Reports a predicate declared open that appears only in rule bodies: no rule has it in "
              "its head and no arithmetic rule constrains it (needs a schema).",
         why="Open atoms are not observed; a target that no rule infers keeps its initial value, so "
             "every rule that reads it reads noise. Observed evidence must be declared closed.",
         example="[predicates.DISTANCE]\nargs = [\"o1\", \"o2\", \"image\"]\nopen = true",
         instead="[predicates.DISTANCE]\nargs = [\"o1\", \"o2\", \"image\"]\nopen = false"),
    Code("PSL209", "constant-outside-domain", W, "a constant that is not in its argument's declared domain",
         what="Reports a quoted constant in an argument whose schema declares a domain "
              "(`domains = { class = [\"ped\", ...] }`) that does not list it.",
         why="The constant never matches any data, so the rule never grounds: usually a typo.",
         example="1: INTERSECTIONUNDER(O, 'road', I) >> ISTYPE(O, 'ped', I)",
         instead="1: INTERSECTIONUNDER(O, 'r', I) >> ISTYPE(O, 'ped', I)"),
    Code("PSL210", "target-not-pushed-up", W, "a target predicate that no rule can raise",
         what="Reports an open predicate that appears only in rule bodies, negated heads, or "
              "arithmetic rules that bound it from above (needs a schema).",
         why="MAP inference lowers every atom that only makes rule bodies true, so the predicate is "
             "inferred as 0 everywhere.",
         example="1: ISTYPE(O, 'ped', I) >> ~ISTYPE(O, 'tr_sign', I)",
         instead="1: INTERSECTIONUNDER(O, 'pw', I) >> ISTYPE(O, 'ped', I)"),
    Code("PSL211", "greedy-coefficient", W, "a constant read as part of the next atom's coefficient",
         what="Reports a sum where a constant is followed by a coefficient and an atom, as in "
              "`1 + 2 * 3 * A(X)`. The reference's grammar reads the whole `1 + 2 * 3` as the "
              "coefficient of `A(X)`; pslc reads it the same way.",
         why="`1 + 2 * 3 * A(X) = 99` means `7 * A(X) = 99`, not `6 * A(X) = 98`.",
         example="1 + 2 * 3 * A(X) = 99 .",
         instead="2 * 3 * A(X) + 1 = 99 .   // or (1 + 2 * 3) * A(X) = 99 ."),
    Code("PSL212", "weight-too-large", W, "a weight larger than the largest pslc solves with (1e300)",
         what="Reports a weight above 1e300, or one that overflows to infinity (`1e400`); `pslc infer`, "
              "`learn` and `audit` refuse it (PSL504). Weights up to 1e300 are solved exactly.",
         why="The objective would overflow double precision; the reference reads weights as float32 "
             "and turns `1e40` into Infinity without a word.",
         example="1e400: A(X) >> B(X)", instead="1e30: A(X) >> B(X)   // or the hard rule A(X) >> B(X) ."),
    Code("PSL213", "spaced-operator", I, "a two-character operator written with a space inside (`& &`)",
         what="Notes `& &`, `| |`, `= =`, `! =` and `~ =`: operators written as two tokens with "
              "spaces or a comment between them. The reference's lexer reads them as `&&`, `||`, "
              "`==`, `!=` and `~=`, and so does pslc.",
         why="The rule means what it would with the usual spelling, but `! =` reads like a negation "
             "and `= =` like two comparisons. `pslc fmt` writes the usual spelling (so does the "
             "suggested fix when only spaces stand inside).",
         example="1: A(X) & & B(X, Y) & (X ! = Y) >> C(Y)",
         instead="1: A(X) && B(X, Y) && (X != Y) >> C(Y)"),
    Code("PSL214", "breaks-partition", W, "a rule that breaks the schema's `partition_by`",
         what="The schema's top-level `partition_by = \"ARG\"` says that every atom of every rule has the "
              "argument ARG, one plain variable there per rule (the image of the paper's model). This "
              "reports the first atom of each rule that breaks it, where `pslc infer --stream` reports it "
              "(PSL462): an atom without that argument, a constant or a summed variable there, or a "
              "second variable.",
         why="`pslc infer --stream` refuses the rules (PSL462): a ground rule that links two partitions "
             "would be cut. `pslc infer` without `--stream` solves them as they are.",
         example='partition_by = "image"   # the schema\n'
                 "1: Near(A, B, I) & Type(B, 'ped', I) >> Type(A, 'ped', J)",
         instead="1: Near(A, B, I) & Type(B, 'ped', I) >> Type(A, 'ped', I)"),
    Code("PSL280", "unreadable-file", E, "a rule file that cannot be read",
         what="The path does not exist, is a directory, or cannot be opened.",
         example="pslc lint rules/", instead="pslc lint rules/*.psl"),
    Code("PSL281", "undecodable-file", E, "a file that is binary or not UTF-8 text",
         what="Rule files are UTF-8 text. A file with NUL bytes is reported as binary; otherwise the "
              "first byte that is not UTF-8 is located.",
         example="a rule file saved as Latin-1 with `'Müller'` in it",
         instead="the same file saved as UTF-8"),
    Code("PSL290", "invalid-settings", E, "an invalid `[tool.pslc]` or `pslc.toml` setting",
         what="A configuration value has the wrong type, an unknown key, or names an unknown code.",
         example="[tool.pslc.lint]\nselect = \"PSL201\"", instead="[tool.pslc.lint]\nselect = [\"PSL201\"]"),
    Code("PSL291", "unknown-noqa-code", W, "a `# noqa:` comment that names an unknown code",
         example="1: A(X) >> B(X)  # noqa: PSL2O1", instead="1: A(X) >> B(X)  # noqa: PSL201"),
)
