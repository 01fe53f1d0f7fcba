"""Extreme weights (issue 12 §6): the largest float32 weight solves; beyond 1e300 is refused
up front (PSL504 when solving, a PSL212 warning in lint); a negative weight is refused and lint says so."""

import numpy as np
import pytest
from helpers_ground import db_from, model

from pslc.errors import SolverError
from pslc.lint import lint_model
from pslc.pipeline import compile as compile_program

DATA = {"Single": {"obs": [("a", 1.0), ("b", 0.5)]}, "B": {"targets": [("a",), ("b",)]}}


def test_largest_float32_weight_solves():
    sol = compile_program(model("3.4028235E38: Single(X) >> B(X)"), db_from(DATA)).solve()
    assert sol.status.value == "optimal"
    assert sol.value_of("B", "a") == pytest.approx(1.0, abs=1e-6)
    assert sol.value_of("B", "b") >= 0.5 - 1e-6
    assert sol.objective <= 1e-7 * 3.4028235e38  # zero up to the solver's tolerance, relative to the weight


@pytest.mark.parametrize("factor", [1e-30, 1e-5, 1e6, 1e30, 3.4e38 / 4])
def test_scaling_every_weight_keeps_the_map_state(factor):
    text = "{a}: Single(X) >> B(X) ^2\n{b}: ~B(X) ^2"
    base = compile_program(model(text.format(a=2, b=1)), db_from(DATA)).solve()
    scaled = compile_program(model(text.format(a=repr(2 * factor).replace("+", ""), b=repr(factor).replace("+", ""))), db_from(DATA)).solve()
    assert scaled.status.ok
    np.testing.assert_allclose(scaled.values, base.values, atol=1e-6)  # 2/3 of Single
    assert scaled.objective == pytest.approx(base.objective * factor, rel=1e-6)
    np.testing.assert_allclose(scaled.upper_duals, base.upper_duals * factor, rtol=1e-4, atol=1e-6 * factor)


@pytest.mark.parametrize("weight", ["1e400", "1e301"])
def test_a_weight_beyond_1e300_is_refused(weight):
    m = model(f"{weight}: Single(X) >> B(X)")
    with pytest.raises(SolverError) as e:
        compile_program(m, db_from(DATA))
    d = e.value.diagnostics[0]
    assert d.code == "PSL504" and f"`{weight}`" in d.message and "1e300" in d.message
    lint = [x for x in lint_model(m) if x.code == "PSL212"]
    assert len(lint) == 1 and "PSL504" in lint[0].message


def test_a_negative_weight_is_refused_and_lint_says_so():
    m = model("-1: Single(X) >> B(X)")
    with pytest.raises(SolverError) as e:
        compile_program(m, db_from(DATA))
    assert e.value.diagnostics[0].code == "PSL501"
    lint = [x for x in lint_model(m) if x.code == "PSL206"]
    assert len(lint) == 1 and "refuses to solve it (PSL501)" in lint[0].message
    zero = [x for x in lint_model(model("0: Single(X) >> B(X)")) if x.code == "PSL206"]
    assert "refuses" not in zero[0].message  # a zero weight solves (the rule is off)
