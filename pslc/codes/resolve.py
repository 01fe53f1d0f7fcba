"""PSL1xx: names, arities and the reference's semantic rule checks."""

from pslc.codes import Code
from pslc.diagnostics import Severity

E, I = Severity.ERROR, Severity.INFO

CODES = (
    Code("PSL101", "undeclared-predicate", E, "a predicate that the schema does not declare",
         why="The reference throws `Undefined predicate` before parsing the rule.",
         example="1: Frend(A, B) >> Knows(A, B)", instead="1: Friend(A, B) >> Knows(A, B)"),
    Code("PSL102", "arity-mismatch", E, "an atom with the wrong number of arguments",
         why="The reference throws `Length of Schema does not match the number of arguments`.",
         example="1: Lived(P1, L) & Knows(P1, P2, L) >> Knows(P2, P1)",
         instead="1: Lived(P1, L) & Knows(P1, P2) >> Knows(P2, P1)"),
    Code("PSL103", "unbound-variable", E, "a variable that no positive literal binds",
         what="Every variable must appear in a non-negated body atom or a negated head atom of a real "
              "predicate (the positive literals of the negated clause); in an arithmetic rule, in an "
              "atom of a real predicate. Comparisons (`==`, `!=`, `-`, `%`) do not bind.",
         why="Grounding joins over those literals; an unbound variable has no constants to range over.",
         example="1: Friend(A, B) >> Knows(A, C)", instead="1: Friend(A, B) & Lives(B, C) >> Knows(A, C)"),
    Code("PSL104", "no-variables", E, "a rule without variables",
         why="The reference rejects it: `Formula has no Variables`.",
         example="1: Knows('a', 'b') >> Knows('b', 'a')", instead="1: Knows(A, B) >> Knows(B, A)"),
    Code("PSL105", "invalid-variable-name", E, "a variable name that does not start with a letter",
         example="1: Knows(_A, B) >> Knows(B, _A)", instead="1: Knows(A, B) >> Knows(B, A)"),
    Code("PSL106", "invalid-predicate-name", E, "a predicate name with characters other than letters, digits, `_`",
         example="1: $Knows(A, B) >> Knows(B, A)", instead="1: Knows(A, B) >> Knows(B, A)"),
    Code("PSL107", "duplicate-summation-variable", E, "the same `+X` twice in one rule",
         example="A(+X) + B(+X) = 1 .", instead="A(+X) + B(+Y) = 1 ."),
    Code("PSL108", "summation-variable-reused", E, "a summation variable also used as a normal variable",
         example="A(+X) + B(X) = 1 .", instead="A(+X) + B(Y) = 1 ."),
    Code("PSL109", "cardinality-not-summed", E, "`|X|` for a variable that is not a summation variable",
         example="|X| A(X) = 1 .", instead="|X| A(+X) = 1 ."),
    Code("PSL110", "filter-key-not-summation", E, "a filter `{X: ...}` whose key is not a summation variable",
         example="A(+X, Y) = 1 . {Y: B(Y)}", instead="A(+X, Y) = 1 . {X: B(X)}"),
    Code("PSL111", "filter-unknown-variable", E, "a filter that uses a variable the rule does not have",
         example="A(+X) = 1 . {X: B(X, Z)}", instead="A(+X, Z) = 1 . {X: B(X, Z)}"),
    Code("PSL112", "filter-without-summation", E, "a filter on a rule that sums over nothing",
         example="A(X) = 1 . {X: B(X)}", instead="A(+X) = 1 . {X: B(X)}"),
    Code("PSL113", "open-predicate-in-filter", E, "a filter over an open (target) predicate",
         why="The reference evaluates filters on observed data and throws at grounding time.",
         example="A(+X) = 1 . {X: Target(X)}", instead="A(+X) = 1 . {X: Observed(X)}"),
    Code("PSL114", "repeated-literal", E, "the same literal twice on one side of a rule",
         why="The reference deduplicates literals and then fails with `Must provide at least two formulas`.",
         example="1: A(X) & A(X) >> B(X)", instead="1: A(X) >> B(X)"),
    Code("PSL120", "inferred-declarations", I, "no schema was found; predicates were inferred from use",
         what="Linting a rule file alone: arities come from the first use and open/closed is unknown, "
              "so checks that need declarations are skipped.",
         instead="rules.psl with rules.schema.toml beside it (or --schema FILE)"),
)
