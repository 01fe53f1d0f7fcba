"""Arithmetic ground rules whose atoms all cancel are constant comparisons (issue 12 §2).

A hard one that is false makes the program infeasible (PSL308, naming the rule), whatever
made the coefficients vanish; a true one is dropped (and counted, as the reference counts
it); a weighted one adds its constant penalty to the objective.
"""

import numpy as np
import pytest
from helpers_ground import db_from, model

from pslc.audit.feasibility import INFEASIBLE, check_feasibility
from pslc.errors import SolverError
from pslc.ground.grounder import ground
from pslc.pipeline import compile as compile_program

TARGETS_B = {"B": {"targets": [("a",), ("b",)]}}
WITH_SINGLE = {"B": {"targets": [("a",), ("b",)]}, "Single": {"obs": [("a", 1.0), ("b", 0.5)]},
               "Nice": {"obs": [("a", 1.0)]}}

FALSE_HARD = [
    "0 * B(X) = 1 .",  # a zero coefficient
    "@Min[1, 0] * B(X) = 1 .",  # after @Min
    "@Max[0, -1] * B(X) >= 1 .",  # after @Max
    "1.0 + 2.0 - 3.0 * B(X) = 99 .",  # the greedy coefficient: (1 + 2 - 3) * B(X)
    "(0.1 + 0.2 - 0.3) * B(X) = 1 .",  # cancellation up to rounding
    "B(X) - B(X) + Single(X) = 2 .",  # the same atom twice with opposite signs
    "B(X) + Single(X) - B(X) <= 0 .",  # ... not next to each other
    "2 * B(X) - B(X) + Single(X) - B(X) >= 2 .",
    # a summation over an empty set (the filter removes every constant), the rest cancels
    "B(X) - B(X) + Nice(+Y) = 1 . {Y: Nice(Y) & ~Nice(Y)}",
    "B(+Y) = 1 . {Y: Nice(Y) & ~Nice(Y)}",  # ... and nothing else (the reference grounds nothing)
    "|Y| * B(X) + Single(+Y) = 1 . {Y: Nice(Y) & ~Nice(Y)}",  # |Y| = 0: the coefficient vanishes
]


def _data(rule: str) -> dict:
    return WITH_SINGLE if ("Single" in rule or "Nice" in rule) else TARGETS_B


@pytest.mark.parametrize("rule", FALSE_HARD)
def test_false_constant_hard_rule_is_infeasible(rule):
    m = model(rule)
    prog = ground(m, db_from(_data(rule)))
    assert prog.n_constraints >= 1 and np.all(np.diff(prog.con_matrix.indptr) == 0)
    feas = check_feasibility(prog)  # the audit's verdict
    assert feas.status == INFEASIBLE and feas.conflicts and feas.conflicts[0].rules == [0]
    with pytest.raises(SolverError) as e:  # and infer's
        compile_program(m, db_from(_data(rule))).solve()
    diags = e.value.diagnostics
    assert diags[0].code == "PSL308" and "rule at line 1" in diags[0].message
    assert diags[0].span == m.rules[0].span
    notes = " ".join(diags[0].notes)
    assert " gives  0 " in notes and " c * " not in notes  # the constant comparison, coefficients as written


@pytest.mark.parametrize("rule, reference", [
    ("0 * B(X) = 0 .", 2), ("0 * B(X) <= 0.5 .", 2), ("B(X) - B(X) + Single(X) <= 1 .", 2),
    # single-atom rules the reference deems trivial (`x <= c` for c >= 1, `x >= c` for c <= 0)
    ("0 * B(X) <= 1 .", 0), ("@Min[1, 0] * B(X) >= -1 .", 0)])
def test_true_constant_hard_rule_is_dropped_and_counted(rule, reference):
    m = model(rule)
    c = compile_program(m, db_from(_data(rule)))
    assert c.program.n_constraints == 0
    assert c.program.ground_counts().tolist() == [reference]  # a target atom: the reference grounds them
    assert c.program.dropped["constants_true"].tolist() == [2]
    assert c.solve().status.ok


def test_hard_rule_violated_by_observations_alone_is_infeasible():
    # no target atom at all: the reference drops these ground rules; pslc reports them
    m = model("Single(X) + Nice(X) = 1 .")
    prog = ground(m, db_from(WITH_SINGLE))
    assert prog.ground_counts().tolist() == [0]
    assert check_feasibility(prog).status == INFEASIBLE  # Single(a) + Nice(a) = 2; b: 0.5 + 0


@pytest.mark.parametrize("rule, expected", [
    ("2: 0 * B(X) = 1 ^2", 2 * 2 * 1.0),  # two groundings, each 2 * 1^2
    ("1: 0 * B(X) >= 0.25", 2 * 0.25),
    ("1: 0 * B(X) <= 0.25", 0.0),
    ("3: B(X) - B(X) + Single(X) = 1", 3 * 0.5),  # Single(a) = 1 holds, Single(b) = 0.5 is 0.5 off
])
def test_weighted_constant_penalty_is_in_the_objective(rule, expected):
    m = model(rule)
    sol = compile_program(m, db_from(_data(rule))).solve()
    assert sol.status.ok
    assert sol.objective == pytest.approx(expected, abs=1e-7)


def test_weighted_constant_penalty_without_a_target_atom_is_left_out():
    # as the reference: a ground rule of observed atoms only is not grounded at all
    m = model("1: Single(X) + Nice(X) = 1\n1: B(X) = 0.5")
    sol = compile_program(m, db_from(WITH_SINGLE)).solve()
    assert sol.objective == pytest.approx(0.0, abs=1e-7)
    assert sol.program.ground_counts().tolist() == [0, 4]


def test_hard_logical_rule_violated_by_observations_alone_is_infeasible():
    m = model("Single(X) >> Nice(X) .")  # Single(b) = 0.5 and Nice(b) missing (closed: 0)
    prog = ground(m, db_from(WITH_SINGLE))
    assert prog.ground_counts().tolist() == [0]  # the reference drops them (no target atom)
    feas = check_feasibility(prog)
    assert feas.status == INFEASIBLE
    assert [c.rows[0].binding for c in feas.conflicts] == [{"X": "b"}]
    m = model("Nice(X) >> Single(X) .")  # holds: Nice(a) = 1 <= Single(a) = 1
    assert ground(m, db_from(WITH_SINGLE)).n_constraints == 0


def test_infer_and_audit_agree_on_a_rule_that_can_never_hold(tmp_path, capsys):
    """Issue 13 item 5: `0 * Knows(A, B) = 1 .` added to a model."""
    from pslc.cli import main

    (tmp_path / "m.psl").write_text("1: Friend(A, B) >> Knows(A, B) ^2\n0 * Knows(A, B) = 1 .\n")
    d = tmp_path / "d"
    d.mkdir()
    (d / "friend_obs.tsv").write_text("a\tb\t0.9\n")
    (d / "knows_targets.tsv").write_text("a\tb\nb\ta\n")
    args = [str(tmp_path / "m.psl"), "--data", str(d)]
    assert main(["infer", *args, "-o", str(tmp_path / "out"), "-q"]) == 1
    infer_out = capsys.readouterr()
    assert "PSL308" in infer_out.out + infer_out.err and not (tmp_path / "out" / "summary.json").exists()
    assert main(["audit", *args]) == 1
    audit_out = capsys.readouterr()
    text = audit_out.out + audit_out.err
    assert "PSL302" in text and "PSL308" in text and "line 2" in text
