"""`pslc audit` without data: PSL301-PSL305 and the lint checks it reuses."""

from __future__ import annotations

from pathlib import Path

import pytest

from pslc.audit import audit, symbolic_diagnostics
from pslc.audit.symbolic import (
    contradicting_rules,
    hard_conflicts,
    never_grounding,
    unpushed_targets,
)
from pslc.front import model_from_text
from pslc.model.schema import Schema

FIX = Path(__file__).parent / "fixtures" / "audit"
PAPER = Path(__file__).resolve().parents[1] / "rules" / "street" / "paper.psl"
CONFLICT = FIX / "conflict" / "conflict.psl"


def schema(**preds) -> Schema:
    """``schema(A=("x", True), G=("x r", False, {"r": [...]}))``: args, open, domains."""
    out = {}
    for name, spec in preds.items():
        args, is_open = spec[0].split(), spec[1]
        out[name.upper()] = {"name": name, "args": args, "open": is_open,
                             "domains": spec[2] if len(spec) > 2 else {}}
    return Schema.model_validate({"predicates": out})


def codes(diags):
    return [d.code for d in diags]


# ------------------------------------------------------------------ paper model ----
@pytest.fixture(scope="module")
def paper_report():
    return audit(str(PAPER))


def test_paper_reports_tr_signal_fact(paper_report):
    found = [d for d in paper_report.diagnostics if d.code == "PSL304"]
    assert len(found) == 1
    d = found[0]
    assert "`ISTYPE(_, 'tr_signal', _)` is never raised by a rule" in d.message
    assert "only through the hard constraint on line 51" in d.message
    assert "rule bodies (lines 19, 22, 25, 28, 31 and 36)" in d.message
    assert d.severity.value == "warning"


def test_paper_reuses_lint_for_duplicate_and_percent(paper_report):
    by_code = {}
    for d in paper_report.diagnostics:
        by_code.setdefault(d.code, []).append(d)
    dup = by_code["PSL202"]
    assert len(dup) == 1 and dup[0].location()[0] == 42 and "line 38" in dup[0].message
    assert sorted(d.location()[0] for d in by_code["PSL203"]) == [13, 16, 19]
    # the lint messages come from the linter itself, not a copy
    from pslc.api import lint_file

    lint = {(d.code, d.message) for d in lint_file(str(PAPER))}
    assert {(d.code, d.message) for d in dup + by_code["PSL203"]} <= lint


def test_paper_has_no_false_symbolic_findings(paper_report):
    assert not {"PSL301", "PSL302", "PSL303", "PSL305"} & set(codes(paper_report.diagnostics))
    assert paper_report.exit_code() == 0 and paper_report.status == "warning"


def test_paper_cli_text_and_exit(capsys):
    from pslc.cli import main

    assert main(["audit", str(PAPER)]) == 0
    out = capsys.readouterr().out
    assert "warning[PSL304]" in out and "tr_signal" in out and "warning[PSL202]" in out
    assert "0 errors, 10 warnings" in out


# ------------------------------------------------------------ PSL301 ---------------
def test_contradicting_rules_subsumed_body():
    m = model_from_text("0.8: WALK(O) >> PED(O) ^2\n0.5: WALK(O) & POLE(O) >> ~PED(O) ^2\n")
    (d,) = contradicting_rules(m)
    assert d.code == "PSL301" and "lines 1 and 2" in d.message and "`WALK(O) & POLE(O)`" in d.message
    assert any("0.8 / (0.8 + 0.5) = 0.615" in n for n in d.notes)


def test_contradicting_rules_renamed_variables_and_contrapositive_head():
    m = model_from_text("1: A(X, Y) >> B(X) ^2\n2: A(P, Q) >> ~B(P)\n3: A(P, Q) >> B(Q)\n")
    found = contradicting_rules(m)
    assert [d.message.split(" push")[0] for d in found] == ["rules on lines 1 and 2"]
    assert "same body" in found[0].notes[0]


def test_priors_are_not_contradictions():
    m = model_from_text("1: A(X) >> B(X) ^2\n0.1: ~B(X) ^2\n")
    assert contradicting_rules(m) == []


# ------------------------------------------------------------ PSL302/303 -----------
def test_pair_of_hard_arithmetic_rules_never_holds():
    m = model_from_text("A(X) + B(X) = 1 .\nA(X) + B(X) >= 1.5 .\nC(X) + D(X) <= 1 .\n")
    found = [d for d in hard_conflicts(m) if d.code == "PSL302"]
    assert len(found) == 1
    assert found[0].message == "hard rules on lines 1 and 2 can never hold together on `A(X)`, `B(X)`"
    assert found[0].severity.value == "error"


def test_single_hard_rule_never_holds():
    m = model_from_text("C(X) + D(X) >= 2.5 .\n")
    (d,) = hard_conflicts(m)
    assert d.code == "PSL302" and "can never hold" in d.message


def test_sum_to_one_and_two_lower_bounds():
    m = model_from_text("T(X, +Y) = 1 .\nT(X, 'a') >= 0.7 .\nT(X, 'b') >= 0.6 .\nT(X, 'c') >= 0.2 .\n")
    found = [d for d in hard_conflicts(m) if d.code == "PSL302"]
    assert len(found) == 1
    assert "lines 1, 2 and 3" in found[0].message  # minimal: line 4 is not needed


def test_hard_rules_conflicting_on_observed_data():
    m = model_from_text("WALK(O) >> PED(O) .\nPOLE(O) >> ~PED(O) .\n",
                        schema=schema(WALK=("o", False), POLE=("o", False), PED=("o", True)))
    (d,) = hard_conflicts(m)
    assert d.code == "PSL303" and d.severity.value == "warning"
    assert "`WALK(O)` and `POLE(O)` are observed true" in d.message


def test_feasible_hard_rules_are_quiet():
    m = model_from_text("T(X, +Y) = 1 .\nT(X, 'a') >= 0.3 .\nT(X, 'b') >= 0.6 .\nA(X) >> T(X, 'a') .\n")
    assert hard_conflicts(m) == []


# ------------------------------------------------------------ PSL304 ---------------
def test_target_raised_only_by_constraint():
    m = model_from_text("1: RED(O) >> TYPE(O, 'sign') ^2\n1: TYPE(O, 'signal') & NEAR(O, P) >> WALK(P) ^2\n"
                        "TYPE(O, +T) = 1 .\n",
                        schema=schema(RED=("o", False), NEAR=("o p", False), WALK=("p", True),
                                      TYPE=("o t", True, {"t": ["sign", "signal"]})))
    found = unpushed_targets(m)
    msgs = [d.message for d in found]
    assert any(msg.startswith("`TYPE(_, 'signal')` is never raised") for msg in msgs)
    assert not any("'sign')` is never raised" in msg for msg in msgs)


def test_target_nobody_lowers():
    m = model_from_text("1: RED(O) >> SIGN(O) ^2\n", schema=schema(RED=("o", False), SIGN=("o", True)))
    (d,) = unpushed_targets(m)
    assert d.message == "no rule can lower `SIGN(_)`: it appears only in heads (line 1)"


# ------------------------------------------------------------ PSL305 ---------------
def test_rules_that_never_ground():
    sch = schema(E=("x y", False), F=("x", True), G=("x r", False, {"r": ["r1", "r2"]}),
                 H=("x c", False, {"c": ["c1"]}))
    m = model_from_text("1: E(X, Y) & (X != X) >> F(X) ^2\n1: G(X, R) & H(X, R) >> F(X) ^2\n"
                        "1: G(X, R) & (R == 'zz') >> F(X) ^2\n1: G(X, R) & (R == 'r1') >> F(X) ^2\n"
                        "1: E(X, Y) & ('a' == 'b') >> F(X) ^2\n", schema=sch)
    found = never_grounding(m)
    assert [m.source.line_col(d.span.start)[0] for d in found] == [1, 2, 3, 5]
    assert "`X != X` is always false" in found[0].message
    assert "whose domains share no constant" in found[1].message


def test_symbolic_on_conflict_fixture_names_the_pair():
    from pslc.api import load

    diags = symbolic_diagnostics(load(str(CONFLICT)))
    assert codes(diags) == ["PSL303"]
    assert "lines 7 and 8" in diags[0].message
