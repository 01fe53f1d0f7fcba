"""The resolver: names, arities and the reference's semantic checks (PSL1xx)."""

from __future__ import annotations

import pytest

from pslc.model import ir
from pslc.model.resolve import resolve, rule_key
from pslc.model.schema import PredicateDecl, Schema
from pslc.source import SourceFile
from pslc.syntax.parse import parse, parse_source


def schema(**preds) -> Schema:
    """``name=(arity, open)``."""
    return Schema(predicates={n.upper(): PredicateDecl(name=n, arity=a, open=o)
                              for n, (a, o) in preds.items()}, origin="test.schema.toml")


S = schema(Single=(1, False), Double=(2, False), Nice=(1, False), Target=(1, True),
           Knows=(2, True), A=(1, False), B=(1, False), C=(1, False))


def check(text: str, decls: Schema | None = S):
    source = SourceFile("t.psl", text)
    program, d = parse_source(source)
    assert not d, [x.one_line() for x in d]
    model, diags = resolve(program, decls)
    for x in diags:
        assert x.span is not None and 0 <= x.span.start <= x.span.end <= len(text)
    return model, diags


def codes(text: str, decls: Schema | None = S) -> list[str]:
    return [d.code for d in check(text, decls)[1]]


@pytest.mark.parametrize("code,text", [
    ("PSL101", "1: Frend(A, B) >> Knows(A, B)"),
    ("PSL102", "1: Double(A, B, C) >> Knows(A, B)"),
    ("PSL103", "1: Double(A, B) >> Knows(A, C)"),
    ("PSL103", "1: Single(A)"),
    ("PSL103", "1: ~Single(A) >> Nice(A)"),
    ("PSL103", "1: Single(A) | Single(B)"),
    ("PSL103", "1: Single(A) & (A != B) >> Nice(B)"),
    ("PSL104", "1: Knows('a', 'b') >> Knows('b', 'a')"),
    ("PSL105", "1: Knows(_A, B) >> Knows(B, _A)"),
    ("PSL106", "1: $Knows(A, B) >> Knows(B, A)"),
    ("PSL107", "Double(+A, +A) = 1 ."),
    ("PSL107", "Single(+A) + Single(+A) = 1 ."),
    ("PSL108", "Double(+A, A) = 1 ."),
    ("PSL108", "Double(+A, B) + Single(A) = 1 ."),
    ("PSL109", "|A| Single(A) = 1 ."),
    ("PSL109", "Single(+A) = |B| ."),
    ("PSL110", "Double(+A, B) = 1 . {B: Single(B)}"),
    ("PSL111", "Double(+A, B) = 1 . {A: Double(A, C)}"),
    ("PSL112", "Single(A) = 1 . {A: Single(A)}"),
    ("PSL113", "Single(+A) <= 1 . {A: Target(A)}"),
    ("PSL114", "1: Single(A) & Single(A) >> Nice(A)"),
    ("PSL114", "1: Single(A) & Single(A) & Nice(A) >> Target(A)"),
    ("PSL114", "1: Single(A) >> Target(A) | Target(A)"),
    ("PSL114", "Single(+A) <= 1 . {A: Nice(A) | Nice(A)}"),
    ("PSL114", "Single(A) + Single(A) = 1 ."),
    ("PSL012", "Single(A) / (2 - 2) = 1 ."),
    ("PSL012", "Single(A) / @Min[0, 1] = 1 ."),
    ("PSL012", "Single(+A) / (|A| - |A|) = 1 ."),
])
def test_each_code(code, text):
    assert codes(text) == [code]


def test_valid_rules():
    for text in [
        "1: Single(A) & Double(A, B) >> Single(B) ^2",
        "1: ~Single(A) & Double(A, B) >> ~Nice(A)",        # the paper's negated head binds
        "1: Knows(A, B) & (A % B) >> Knows(B, A)",
        "0.01: !Knows(A, C) ^2",
        "1: Single(A) & Nice(B) & Single(A) >> Target(A)",  # repeated later: merged, as the reference
        "Single(+A) <= 1 . {A: Nice(A) | Double(A, 'b')}",
        "|A| Single(+A) = @Max[1, |A|] .",
        "Single(+A) / (|A| - 1) = 1 .",                     # zero only for one count: data-dependent
    ]:
        model, diags = check(text)
        assert not diags, (text, [d.one_line() for d in diags])


def test_negated_dnf():
    model, _ = check("1: Single(A) & ~Nice(A) >> Target(A) | ~Knows(A, B) & Double(A, B)"
                     .replace(" & Double(A, B)", ""), schema(Single=(1, False), Nice=(1, False),
                                                            Target=(1, True), Knows=(2, True)))
    # P = non-negated body atoms + negated head atoms; N = the others
    rule = model.rules[0]
    names = {p.id: p.name for p in model.predicates}
    assert sorted(names[a.predicate] for a in rule.positive) == ["KNOWS", "SINGLE"]
    assert sorted(names[a.predicate] for a in rule.negative) == ["NICE", "TARGET"]


def test_predicates_are_case_insensitive_variables_are_not():
    model, diags = check("1: single(A) & SINGLE(a) >> Nice(A)", None)
    assert [p.name for p in model.predicates] == ["SINGLE", "NICE"]
    assert model.rules[0].variables == ("A", "a")


def test_inferred_declarations_and_arity():
    model, diags = check("1: Foo(A, B) >> Bar(A)\n1: Foo(A) >> Bar(A)", None)
    assert [d.code for d in diags] == ["PSL102"]
    assert diags[0].labels  # points at the first use
    assert not model.predicate("foo").declared


def test_duplicates_keep_the_first():
    model, _ = check("1: Single(A) >> Nice(A)\n5: Single(A) >> Nice(A)\n"
                     "2: ~Nice(A) >> ~Single(A)\n3: ~Single(A) | Nice(A)\n4: Nice(A) << Single(A)")
    assert len(model.rules) == 1 and model.rules[0].weight == 1.0
    assert [d.weight for d in model.duplicates] == [5.0, 2.0, 3.0, 4.0]
    model, _ = check("1: Single(A) >> Nice(A)\n1: Single(A) >> Nice(A) ^2\nSingle(A) >> Nice(A) .")
    assert len(model.rules) == 3  # squared and hard rules differ
    model, _ = check("1: Single(X) >> Nice(X)\n1: Single(Y) >> Nice(Y)")
    assert len(model.rules) == 2  # variables compare by name, as in the reference


def test_arithmetic_duplicates_are_order_sensitive():
    model, _ = check("Single(A) + Nice(A) = 1 .\nNice(A) + Single(A) = 1 .")
    assert len(model.rules) == 2
    model, _ = check("Single(A) = Nice(A) .\nSingle(A) - Nice(A) = 0 .")
    assert len(model.rules) == 1
    model, _ = check("|A| Single(+A) = 1 .\n2 * |A| Single(+A) = 1 .")
    assert len(model.rules) == 2


def test_arithmetic_normal_form():
    model, _ = check("2.0 + Single(A) = Nice(A) - 3.0 .")
    r = model.rules[0]
    assert [t.value for t in r.terms] == [1.0, -1.0] and r.constant_value == -5.0
    assert r.comparator == "="
    model, _ = check("Single(+A) <= 1 + 2 * |A| .")
    assert model.rules[0].constant_value is None  # needs |A| at grounding time


def test_disjunctive_filters_split():
    model, _ = check("Double(+A, +B) = 1 . {A: Single(A) | Nice(A)} {B: A(B) | B(B)}")
    assert len(model.rules) == 4 and {r.split_of for r in model.rules} == {0}
    assert [r.index for r in model.rules] == [0, 1, 2, 3]


def test_fast_rule_keys_match_rule_key():
    from pslc.model import resolve as R

    program = parse("1: Single(A) & Double(A, B) >> Nice(B) ^2\n2: ~Nice(B) & Double(A, B) >> ~Single(A) ^2\n"
                    "1: Knows(A, 'c') & Knows(A, B) & (A != B) >> Knows(B, A)")
    res = R._Resolver(program, None)
    for node in program.rules:
        rule = res.logical(0, node)
        assert res.last_key == rule_key(rule)


def test_model_is_usable():
    model, _ = check("1: Single(A) >> Nice(A)")
    assert isinstance(model, ir.Model) and model.predicate("single").closed is True
    assert model.rule_text(model.rules[0]) == "1: Single(A) >> Nice(A)"


@pytest.mark.parametrize("text, where", [
    ("B(X) + (X - Y) = 1 .", "Y"),
    ("1: Single(X) + (X != Y) >= 1", "Y"),
    ("Single(X) + Double(X, Y) + (Y % Z) <= 1 .", "Z"),
])
def test_arithmetic_variable_only_in_a_comparison(text, where):
    model, diags = check(text)
    assert [d.code for d in diags] == ["PSL103"] and not model.rules
    d = diags[0]
    assert text[d.span.start:d.span.end] == where  # points at the comparison's variable
    assert "compare constants and bind nothing" in d.help and f"`{where}`" in d.message


def test_arithmetic_comparison_of_bound_variables_is_fine():
    assert codes("Single(X) + Double(X, Y) + (X != Y) = 1 .") == []
    assert codes("Knows(X, +Y) <= 1 . {Y: (X != Y)}") == []


def test_cardinality_before_its_summation_atom():
    # the reference accepts `|Y|` written before the atom that sums over Y (conformance: const-card-zero)
    assert codes("|Y| * Single(X) + Double(X, +Y) = 1 .") == []
    assert codes("Single(X) / |Y| + Double(X, +Y) <= 2 .") == []
    assert codes("|Z| * Single(X) + Double(X, +Y) = 1 .") == ["PSL109"]
