"""``pslc fmt``'s printer: canonical, idempotent, comments kept, and the same model back."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from pslc.errors import ParseError
from pslc.model import ir
from pslc.model.resolve import evaluate_coefficient, resolve, rule_key
from pslc.source import SourceFile
from pslc.syntax.parse import parse_source
from pslc.syntax.unparse import format_text

ROOT = Path(__file__).resolve().parents[1]
CONFORMANCE = ROOT / "tests" / "fixtures" / "conformance"


def _coefficients(rule: ir.Rule):
    if not isinstance(rule, ir.ArithmeticRule):
        return ()
    counts = {rule.variables[i]: 3 for i in rule.sum_variables}

    def value(c):
        try:
            return round(evaluate_coefficient(c, counts), 9)
        except (ZeroDivisionError, KeyError):
            return "error"
    return tuple(sorted(map(str, (value(t.coefficient) for t in rule.terms)))) + (value(rule.constant),)


def signature(text: str):
    """What must survive formatting: rules (reference equality), weights, coefficients,
    duplicates, predicates and the diagnostics' codes."""
    program, diags = parse_source(SourceFile("x.psl", text))
    assert not [d for d in diags if d.severity.value == "error"], [d.one_line() for d in diags]
    model, rdiags = resolve(program)
    rules = [(rule_key(r), r.weight, _coefficients(r)) for r in model.rules]
    dups = [(d.kept, d.weight) for d in model.duplicates]
    preds = [(p.name, p.arity) for p in model.predicates]
    return rules, dups, preds, sorted(d.code for d in diags + rdiags)


def _comment_chars(text: str) -> list[str]:
    program, _ = parse_source(SourceFile("x.psl", text))
    return sorted("".join(c.text for c in program.comments).replace(" ", "").replace("\n", ""))


def check_round_trip(text: str) -> str:
    once = format_text(text)
    assert format_text(once) == once, "formatting twice changed the text"
    assert signature(once) == signature(text)
    assert _comment_chars(once) == _comment_chars(text)
    return once


# -------------------------------------------------------------- corpora ----
RULE_FILES = sorted((ROOT / "rules").rglob("*.psl")) + [
    p for p in sorted((ROOT / "tests" / "fixtures" / "lint").glob("PSL2*.psl"))
    if p.is_file() and p.name[:6] not in ("PSL281",)]


@pytest.mark.parametrize("path", RULE_FILES, ids=lambda p: p.name)
def test_round_trip_files(path):
    check_round_trip(path.read_text(encoding="utf-8"))


def test_cleaned_rules_are_formatted():
    text = (ROOT / "rules" / "street" / "cleaned.psl").read_text(encoding="utf-8")
    assert format_text(text) == text


def _corpus() -> list[str]:
    verdicts = CONFORMANCE / "reference_verdicts.jsonl"
    source = verdicts if verdicts.exists() else CONFORMANCE / "cases.jsonl"
    if not source.exists():
        return []
    rows = [json.loads(line) for line in source.read_text(encoding="utf-8").splitlines() if line.strip()]
    out = []
    for row in rows:
        if row.get("accepted") is False:
            continue
        _, diags = parse_source(SourceFile("x.psl", row["rule"]))
        if not any(d.severity.value == "error" for d in diags):
            out.append(row["rule"])
    return out


def test_round_trip_conformance_corpus():
    corpus = _corpus()
    if not corpus:
        pytest.skip("tests/fixtures/conformance/cases.jsonl is not there yet")
    failures = []
    for text in corpus:
        try:
            check_round_trip(text)
        except AssertionError as e:  # collect them all
            failures.append(f"{text!r}: {e}")
    assert not failures, "\n".join(failures[:20])


# ------------------------------------------------------- canonical form ----
@pytest.mark.parametrize("source,expected", [
    ("1.0:A(X)&&B(X)->C(X)", "1.0: A(X) & B(X) >> C(X)"),
    ("1: Knows(B, A) <- Knows(A, B) ^2", "1: Knows(A, B) >> Knows(B, A) ^2"),
    ("1: !A(X) & B(X) >> ~~C(X) ^1", "1: ~A(X) & B(X) >> ~~C(X)"),
    ("1: A(X, Y) & (X ~= Y) & (X - 'a') & (X ^ Y) >> B(X)",
     "1: A(X, Y) & (X != Y) & (X != 'a') & (X % Y) >> B(X)"),
    ('1: A(X, "it\'s") >> B(X)', "1: A(X, 'it\\'s') >> B(X)"),
    ("0000000001: A(X) >> B(X)", "0000000001: A(X) >> B(X)"),
    ("3.2E-5: A(X) >> B(X) ^2", "3.2E-5: A(X) >> B(X) ^2"),
    ("- 5.2: A(X) >> B(X)", "-5.2: A(X) >> B(X)"),
    ("0.01: !HasCat(A, C) ^2", "0.01: ~HasCat(A, C) ^2"),
    ("1: ~A(X) || B(X) | C(X)", "1: ~A(X) | B(X) | C(X)"),
    ("A(X) >> B(X).", "A(X) >> B(X) ."),
    ("((A(X)) & (B(X))) >> C(X) .", "A(X) & B(X) >> C(X) ."),
    ("1.0 * ISTYPE(O, +Type, I) = 1.0 .", "1.0 * ISTYPE(O, +Type, I) = 1.0 ."),
    ("1: 2 A(X) + |Y| B(+Y) - C(X) <= 1", "1: 2 * A(X) + |Y| * B(+Y) - C(X) <= 1"),
    ("1 + 2 * 3 * A(X) = 99 .", "(1 + 2 * 3) * A(X) = 99 ."),
    ("1: A(X) - B(X) >= - 2", "1: A(X) - B(X) >= -2"),
    ("1: A(X) / 2 + 3 = 1", "1: A(X) / (2 + 3) = 1"),  # the divisor is greedy too
    ("1: 2 * A(X) / 3 + 1 = 0", "1: 2 * A(X) / (3 + 1) = 0"),
    ("1: 3 + A(X) / 2 = 1", "1: 3 + A(X) / 2 = 1"),
    ("1: 1 + (2 * 3 * A(X)) = 99", "1: 1 + (2 * 3 * A(X)) = 99"),
    ("1: 1 - (2 * A(X)) = 99", "1: 1 - (2 * A(X)) = 99"),
    ("1: B(X) - (2 * A(X)) = 0", "1: B(X) - 2 * A(X) = 0"),
    ("1: B(+X) - 2 * |X| * A(+Y) = 0", "1: B(+X) - 2 * |X| * A(+Y) = 0"),
    ("1: @Max(1, |X|) A(+X) = 1", "1: @Max[1, |X|] * A(+X) = 1"),
    ("1: 0 - |X| * A(+X) = 1", "1: (0 + -1 * |X|) * A(+X) = 1"),  # exact: needs |X|
    ("1: 1 - 2 * A(X) = 1", "1: (1 - 2) * A(X) = 1"),
    ("A(+X) = 1 .{X: B(X) || !C(X) && D(X)}", "A(+X) = 1 . {X: B(X) | ~C(X) & D(X)}"),
    ("1: A(+X) = 1 ^2 {X: (B(X) | C(X)) & D(X)}", "1: A(+X) = 1 ^2 {X: (B(X) | C(X)) & D(X)}"),
])
def test_canonical(source, expected):
    assert check_round_trip(source) == expected + "\n"


def test_constants_never_follow_a_division():
    from pslc.syntax.parse import parse
    from pslc.syntax.unparse import side_pieces

    div = parse("1: A(X) / 2 + B(X) = 3").rules[0].lhs[0]
    pre = parse("1: 2 * A(X) / 3 + B(X) = 3").rules[0].lhs[0]
    const = parse("1: A(X) = 3").rules[0].rhs[0]
    assert side_pieces((div, const)) == ["3", "+ A(X) / 2"]
    assert side_pieces((pre, const)) == ["(2 / 3) * A(X)", "+ 3"]
    assert side_pieces((const, pre)) == ["3", "+ (2 * A(X) / 3)"]


def test_wrapping():
    body = " & ".join(f"Pred{i}(Xvar, Yvar)" for i in range(8))
    out = check_round_trip(f"1.5: {body} >> Head(Xvar, Yvar) ^2")
    lines = out.splitlines()
    assert len(lines) == 3 and all(len(line) <= 100 for line in lines)
    assert lines[1].startswith("    & ") and lines[2].endswith(">> Head(Xvar, Yvar) ^2")
    assert format_text(f"1.5: {body} >> Head(Xvar, Yvar) ^2", width=200).count("\n") == 1


def test_comments_and_blank_lines():
    source = ("// header\n\n\n\n/* a */ 1: A(X) >> B(X)   # trailing\n"
              "# leading\n2: A(X) & // inside\n   B(X) >> C(X)\n\n3: C(X) >> D(X)  // noqa: PSL201\n"
              "4: A(X) &  # noqa\n  D(X) >> E(X)\n\n\n// tail\n")
    expected = ("// header\n\n/* a */\n1: A(X) >> B(X)  # trailing\n# leading\n// inside\n"
                "2: A(X) & B(X) >> C(X)\n\n3: C(X) >> D(X)  // noqa: PSL201\n"
                "4: A(X) & D(X) >> E(X)  # noqa\n\n// tail\n")
    assert check_round_trip(source) == expected


def test_line_endings_and_whitespace():
    assert format_text("1: A(X) >> B(X)   \r\n\r\n\r\n2: B(X) >> C(X)\r\n") == \
        "1: A(X) >> B(X)\n\n2: B(X) >> C(X)\n"


@pytest.mark.parametrize("bad", ["1: A(X) >>", "1: A(X, 'a) >> B(X)", "/* open\n1: A(X) >> B(X)", ""])
def test_refuses_syntax_errors(bad):
    with pytest.raises(ParseError):
        format_text(bad)


def test_public_facade():
    import pslc

    assert pslc.format_text("1:A(X)>>B(X)") == "1: A(X) >> B(X)\n"


# ------------------------------------------------------- comments anywhere ----
def _tokens_and_gaps(text: str):
    import re

    return [m.end() for m in re.finditer(r"[)\w'.:&|>]+", text)]


def test_comments_anywhere():
    from hypothesis import given, settings
    from hypothesis import strategies as st

    rules = [("0.234: ~INTERSECTIONBEHIND(O1, 'bckgr', I) & ~INTERSECTIONUNDER(O1, 'pw', I)\n"
              "& ~INTERSECTIONUNDER(O1, 'gr', I) >> ~ISTYPE(O1, 'ped', I) ^2\n"),
             "1: A(+X) + 2 * B(X) <= 1 ^2 {X: C(X) | ~D(X)}\nE(Y) >> F(Y) .\n",
             "1.0 * ISTYPE(O, +Type, I) = 1.0 .\n0.5: A(X) & (X != 'a') >> B(X) | C(X)\n"]
    comments = st.sampled_from(["// c\n", "# noqa: PSL201\n", "/* b */", "/* multi\n line */", "\n\n",
                                " // x\n"])

    @settings(max_examples=150, deadline=None, derandomize=True)
    @given(st.sampled_from(rules), st.lists(st.tuples(st.integers(0, 200), comments), max_size=4))
    def run(text, inserts):
        gaps = _tokens_and_gaps(text)
        for at, c in sorted(((gaps[pos % len(gaps)], c) for pos, c in inserts), key=lambda t: -t[0]):
            text = text[:at] + " " + c + text[at:]
        check_round_trip(text)

    run()


def test_paper_file_is_the_printed_appendix():
    tex = ROOT.parent / "shared" / "paper" / "plants-dont-walk-on-the-street.tex"
    if not tex.exists():
        pytest.skip("../shared/paper is not available")
    body = tex.read_text(encoding="utf-8").split("\\begin{verbatim}\n", 1)[1].split("\\end{verbatim}")[0]
    assert (ROOT / "rules" / "street" / "paper.psl").read_text(encoding="utf-8") == body
