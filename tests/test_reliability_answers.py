"""Silent wrong answers (issue 13, item 6): an answer that breaks a hard constraint is
never written, optimal_inaccurate is an error unless accepted, and diverged learned
weights are refused."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from pslc.backend.accept import acceptance_diagnostics, violation_limit
from pslc.backend.solution import Status
from pslc.cli import main
from pslc.data.synthetic import generate_paper_data

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "rules" / "street" / "paper.psl"


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    return generate_paper_data(tmp_path_factory.mktemp("d") / "3x4", 3, 4, seed=3)


def _with_first_weight(tmp_path, weight: str) -> Path:
    text = PAPER.read_text()
    text = re.sub(r"^0\.768:", weight + ":", text, count=1, flags=re.M)
    p = tmp_path / "big.psl"
    p.write_text(text)
    return p


@pytest.mark.parametrize("weight", ["1e100", "1e250"])
def test_an_extreme_weight_answer_is_never_written_broken(data, tmp_path, capsys, weight):
    """Weight 1e100 once gave optimal_inaccurate with every ISTYPE at 0, exit 0. Now the
    answer is either refused (PSL510/PSL511) or written with every sum-to-one holding."""
    import json

    model = _with_first_weight(tmp_path, weight)
    out = tmp_path / "out"
    code = main(["infer", str(model), "--data", str(data), "-o", str(out), "-q"])
    err = capsys.readouterr().err
    assert "internal error" not in err
    if code == 1:
        assert ("PSL511" in err or "PSL510" in err) and not out.exists()
        return
    assert code == 0
    assert json.loads((out / "summary.json").read_text())["max_constraint_violation"] <= 1e-6
    sums: dict = {}
    for line in (out / "ISTYPE.tsv").read_text().splitlines():
        o, _, i, v = line.split("\t")
        sums[(o, i)] = sums.get((o, i), 0.0) + float(v)
    assert all(abs(v - 1.0) <= 1e-5 for v in sums.values())


def _solution(data, tmp_path):
    from pslc.api import load
    from pslc.data.load import load_database
    from pslc.pipeline import compile as compile_program

    model = load(str(PAPER))
    db = load_database(str(data), model=model).infer
    compiled = compile_program(model, db)
    return compiled, compiled.solve()


def test_inaccurate_is_an_error_unless_accepted(data, tmp_path):
    _, sol = _solution(data, tmp_path)
    assert acceptance_diagnostics(sol, 1e-8, False) == []
    sol.status = Status.OPTIMAL_INACCURATE  # the same (feasible) point, reported as inaccurate
    assert [d.code for d in acceptance_diagnostics(sol, 1e-8, False)] == ["PSL510"]
    assert acceptance_diagnostics(sol, 1e-8, True) == []


def test_a_violated_constraint_is_refused_even_when_accepted(data, tmp_path):
    _, sol = _solution(data, tmp_path)
    sol.values = np.zeros_like(sol.values)  # every ISTYPE at 0: no sum-to-one holds
    for accept in (False, True):
        d = acceptance_diagnostics(sol, 1e-8, accept)
        assert [x.code for x in d] == ["PSL511"] and d[0].line == 51
    assert violation_limit(1e-8) == 1e-6 and violation_limit(1e-3) == pytest.approx(1e-2)


LEARNERS = ["mle", "mple", "perceptron", "bilevel-mse", "bilevel-bce"]


@pytest.mark.parametrize("method", LEARNERS)
def test_learning_with_an_absurd_step_writes_nothing(data, tmp_path, capsys, method):
    """Every learner: `--step-size 1e300` is PSL723 (refused before learning, or at the
    first step that would land on a corner of the simplex), exit 1, nothing written."""
    out = tmp_path / "l.psl"
    code = main(["learn", str(PAPER), "--data", str(data), "-o", str(out), "--method", method,
                 "--step-size", "1e300", "-q"])
    err = capsys.readouterr().err
    assert code == 1 and not out.exists(), err
    assert "PSL723" in err and "too large" in err
    assert "internal error" not in err and "RuntimeWarning" not in err


@pytest.mark.parametrize("method, too_large, fine", [
    ("mle", 1.5e12, 1e3), ("mple", 1.5e12, 1e3), ("perceptron", 30.0, 0.5),
    ("bilevel-mse", 28.0, 20.0), ("bilevel-bce", 28.0, 20.0)])
def test_each_learner_refuses_just_past_its_limit_and_learns_below_it(data, tmp_path, method, too_large, fine):
    """The limits are the learners' own: just past it PSL723 through the API too; below it
    a result whose weights are finite, at most 1e12 and not all at the floor."""
    from pslc.api import load
    from pslc.data.load import load_database
    from pslc.errors import ConfigError
    from pslc.learn import learn
    from pslc.learn.sanity import diverged_weights

    model = load(str(PAPER))
    db = load_database(str(data), model=model)
    with pytest.raises(ConfigError) as e:
        learn(model, db, method=method, step_size=too_large, steps=3)
    assert e.value.diagnostics[0].code == "PSL723"
    with pytest.raises(ConfigError) as e:  # through the API, an infinite step too
        learn(model, db, method=method, step_size=float("inf"), steps=3)
    assert e.value.diagnostics[0].code == "PSL723" and "finite" in e.value.diagnostics[0].message
    res = learn(model, db, method=method, step_size=fine, steps=3)
    assert diverged_weights(model, res.weights, fine) is None
    soft = ~np.isnan(res.weights)
    assert np.isfinite(res.weights[soft]).all() and res.weights[soft].max() <= 1e12


def test_a_saturating_mirror_step_is_diagnosed():
    from pslc.api import load
    from pslc.learn.sanity import LOG_RANGE, saturating_step

    model = load(str(PAPER))
    g = np.array([0.0, 1.0, -1.0])
    assert saturating_step(model, LOG_RANGE / 2.0 * 0.99, g, 0) is None  # a move of 0.99 × the range
    d = saturating_step(model, LOG_RANGE / 2.0 * 1.01, g, 4)
    assert d.code == "PSL723" and "step 5" in d.message
    assert saturating_step(model, 1e300, np.zeros(3), 0) is None  # no move at all


def test_diverged_weights_check():
    from pslc.api import load
    from pslc.learn.sanity import diverged_weights

    model = load(str(PAPER))
    soft = np.array([r.weight is not None for r in model.rules])
    ok = np.where(soft, 0.5, np.nan)
    assert diverged_weights(model, ok, None) is None
    for bad in (np.where(soft, 4e299, np.nan), np.where(soft, np.nan, np.nan),
                np.where(soft, 1e-12, np.nan)):
        assert diverged_weights(model, bad, 1e300).code == "PSL719"


def test_the_objective_has_the_same_bits_under_row_orders(tmp_path):
    """summary.json's objective was summed in the rows' order (a bincount): with the same
    bit-identical values, one of four row orders of this instance changed its last bit. The
    sums are exact now (math.fsum), so the objective is a function of the program too."""
    import json
    import random

    from pslc.data.synthetic import generate_paper_data as make

    base = make(tmp_path / "base", 20, 8, seed=0)
    objectives, files = set(), set()
    for seed in [None, 0, 1, 2, 3]:
        folder = base
        if seed is not None:
            folder = tmp_path / f"s{seed}"
            folder.mkdir()
            rng = random.Random(seed)
            for f in sorted(base.iterdir()):
                lines = f.read_text().splitlines()
                rng.shuffle(lines)
                (folder / f.name).write_text("\n".join(lines) + "\n")
        out = tmp_path / f"out{seed}"
        assert main(["infer", str(PAPER), "--data", str(folder), "-o", str(out), "-q"]) == 0
        objectives.add(json.loads((out / "summary.json").read_text())["objective"])
        files.add((out / "ISTYPE.tsv").read_bytes())
    assert len(files) == 1  # the canonical optimum: the same values
    assert len(objectives) == 1, objectives
