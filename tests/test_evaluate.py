"""The evaluators on hand-computed examples, from Python and from `pslc eval` /
`pslc infer --eval`."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import pslc
from pslc import pipeline
from pslc.cli import main
from pslc.data.database import ObjectDatabase
from pslc.errors import ConfigError, DataError
from pslc.learn import evaluate as ev

PRED = np.array([0.9, 0.8, 0.3, 0.6, 0.2])
TRUTH = np.array([1.0, 0.0, 1.0, 1.0, 0.0])


def test_continuous_by_hand():
    m = ev.continuous(PRED, TRUTH)
    assert m["mae"] == pytest.approx(2.2 / 5)
    assert m["mse"] == pytest.approx(1.34 / 5)
    assert m["rmse"] == pytest.approx(math.sqrt(1.34 / 5))


def test_discrete_by_hand():
    m = ev.discrete(PRED, TRUTH, 0.5)
    assert (m["tp"], m["fp"], m["fn"], m["tn"]) == (2, 1, 1, 1)
    assert m["accuracy"] == pytest.approx(3 / 5)
    assert m["precision"] == pytest.approx(2 / 3)
    assert m["recall"] == pytest.approx(2 / 3)
    assert m["f1"] == pytest.approx(2 / 3)
    assert m["negative_precision"] == pytest.approx(1 / 2)
    assert m["negative_recall"] == pytest.approx(1 / 2)
    # value >= threshold is positive, for the prediction and the truth alike
    assert ev.discrete([0.5], [0.5], 0.5)["tp"] == 1
    # empty denominators give 0, as in the reference
    z = ev.discrete([0.1, 0.2], [0.0, 0.0], 0.5)
    assert z["precision"] == 0.0 and z["recall"] == 0.0 and z["f1"] == 0.0


def test_ranking_by_hand():
    # positives 0.9, 0.3, 0.6 against negatives 0.8, 0.2: 4 of 6 pairs ordered
    assert ev.auroc(PRED, TRUTH) == pytest.approx(4 / 6)
    # PR points (0,1) (1/3,1) (1/3,1/2) (2/3,2/3) (1,3/4) (1,3/5): trapezoids 1/3 + 7/36 + 17/72
    assert ev.auprc(PRED, TRUTH) == pytest.approx(55 / 72)
    # the negative class ranked by low values: (0,1) (1/2,1) (1/2,1/2) (1/2,1/3) (1,1/2) (1,2/5)
    assert ev.auprc(PRED, TRUTH, positive=False) == pytest.approx(17 / 24)
    # ties count half in AUROC, and a perfect ranking is 1
    assert ev.auroc([0.5, 0.5], [1.0, 0.0]) == pytest.approx(0.5)
    assert ev.auroc([0.9, 0.1], [1.0, 0.0]) == 1.0
    assert ev.auroc([0.9, 0.1], [0.0, 0.0]) == 0.0  # no positives
    assert ev.auroc([0.9, 0.1], [1.0, 1.0]) == 1.0  # no negatives (the reference's convention)


def test_categorical_by_hand():
    rows = [("o1", "ped", "i"), ("o1", "tr_sign", "i"), ("o1", "tr_signal", "i"),
            ("o2", "ped", "i"), ("o2", "tr_sign", "i"), ("o2", "tr_signal", "i"),
            ("o3", "ped", "i"), ("o3", "tr_sign", "i"), ("o3", "tr_signal", "i"),
            ("o4", "ped", "i"), ("o4", "tr_sign", "i"), ("o4", "tr_signal", "i")]
    pred = [0.6, 0.3, 0.1, 0.4, 0.4, 0.2, 0.9, 0.05, 0.05, 0.2, 0.1, 0.7]
    nan = float("nan")
    truth = [1, 0, 0, 1, 0, 0, nan, nan, nan, 0, 0, 1]
    m = ev.categorical_rows(np.array(rows, dtype=object), np.array(pred), np.array(truth, float), 1)
    # o1 hit; o2 ties ped/tr_sign -> the larger constant tr_sign -> miss; o3 unlabelled; o4 hit
    assert (m["categorical_hits"], m["categorical_groups"]) == (2, 3)
    assert m["categorical_accuracy"] == pytest.approx(2 / 3)
    # the same through PRED:ARG with a negative index (-2 is the class of a 3-ary atom)
    assert ev.Category.parse("istype:-2").column(3) == 1
    with pytest.raises(ConfigError):
        ev.Category.parse("ISTYPE")
    with pytest.raises(ConfigError):
        ev.Category.parse("ISTYPE:5").column(3)


def _small():
    model = pslc.load_model_text("1.0: A(X) >> T(X, 'x') ^2\n1.0: B(X) >> T(X, 'y') ^2\n"
                                 "T(X, +C) = 1 .\n")
    db = ObjectDatabase()
    db.add_observations("A", [("a",), ("b",)], [0.9, 0.1])
    db.add_observations("B", [("a",), ("b",)], [0.2, 0.8])
    rows = [("a", "x"), ("a", "y"), ("b", "x"), ("b", "y")]
    db.add_targets("T", rows)
    db.add_truth("T", rows, [1.0, 0.0, 0.0, 1.0])
    return model, db


def test_evaluate_solution():
    model, db = _small()
    sol = pipeline.compile(model, db).solve()
    m = ev.evaluate_solution(sol, category="T:1")
    assert m["categorical_accuracy"] == 1.0 and m["categorical_groups"] == 2
    assert m["atoms"] == 4 and m["category"] == "T:1"
    assert m["mse"] == pytest.approx(float(np.mean((sol.values - np.array([1, 0, 0, 1])) ** 2)))
    assert "T" in m["per_predicate"]
    with pytest.raises(ConfigError):
        ev.evaluate_solution(sol, category="U:1")


def test_evaluate_solution_without_truth_is_an_error():
    model = pslc.load_model_text("1.0: A(X) >> T(X) ^2\n")
    db = ObjectDatabase()
    db.add_observations("A", [("a",)], [0.9])
    db.add_targets("T", [("a",)])
    sol = pipeline.compile(model, db).solve()
    with pytest.raises(DataError) as e:
        ev.evaluate_solution(sol)
    assert e.value.diagnostics[0].code == "PSL721"


def _write_truth(tmp):
    d = tmp / "data"
    d.mkdir()
    (d / "t_targets.tsv").write_text("a\tx\na\ty\nb\tx\nb\ty\n")
    (d / "t_truth.tsv").write_text("a\tx\t1\na\ty\t0\nb\tx\t0\nb\ty\t1\n")
    return d


def test_pslc_eval(tmp_path, capsys):
    truth = _write_truth(tmp_path)
    pred = tmp_path / "pred"
    pred.mkdir()
    (pred / "T.tsv").write_text("a\tx\t0.7\na\ty\t0.3\nb\tx\t0.6\nb\ty\t0.4\n")
    (pred / "summary.json").write_text("{}")
    out = tmp_path / "m.json"
    rc = main(["eval", str(pred), "--truth", str(truth), "--category", "T:1", "-o", str(out)])
    assert rc == 0
    text = capsys.readouterr().out
    assert "categorical_accuracy" in text
    doc = json.loads(out.read_text())
    assert doc["categorical_accuracy"] == pytest.approx(0.5)  # a right, b wrong
    assert doc["mae"] == pytest.approx((0.3 + 0.3 + 0.6 + 0.6) / 4)
    assert doc["accuracy"] == pytest.approx(2 / 4)  # 0.7 and 0.3 right, 0.6 and 0.4 wrong
    # a refpsl-style inferred.tsv (predicate in the first column) reads the same
    (tmp_path / "inferred.tsv").write_text("T\ta\tx\t0.7\nT\ta\ty\t0.3\nT\tb\tx\t0.6\nT\tb\ty\t0.4\n")
    rc = main(["eval", str(tmp_path / "inferred.tsv"), "--truth", str(truth), "--category", "T:1", "--json"])
    assert rc == 0
    assert json.loads(capsys.readouterr().out)["categorical_accuracy"] == pytest.approx(0.5)


def test_pslc_eval_errors(tmp_path, capsys):
    truth = _write_truth(tmp_path)
    pred = tmp_path / "pred"
    pred.mkdir()
    (pred / "T.tsv").write_text("a\tx\tzero\n")
    assert main(["eval", str(pred), "--truth", str(truth)]) == 1
    assert "PSL722" in capsys.readouterr().err
    (pred / "T.tsv").write_text("q\tx\t0.5\n")
    assert main(["eval", str(pred), "--truth", str(truth)]) == 1
    assert "PSL721" in capsys.readouterr().err
    (pred / "T.tsv").write_text("a\tx\t0.5\n")
    assert main(["eval", str(pred), "--truth", str(truth), "--category", "T"]) == 1
    assert "PSL720" in capsys.readouterr().err
    assert main(["eval", str(tmp_path / "missing"), "--truth", str(truth)]) == 1
    assert "PSL722" in capsys.readouterr().err


def test_infer_eval_reports_metrics(tmp_path, capsys):
    truth = _write_truth(tmp_path)
    (truth / "a_obs.tsv").write_text("a\t0.9\nb\t0.1\n")
    (truth / "b_obs.tsv").write_text("a\t0.2\nb\t0.8\n")
    model = tmp_path / "m.psl"
    model.write_text("1.0: A(X) >> T(X, 'x') ^2\n1.0: B(X) >> T(X, 'y') ^2\nT(X, +C) = 1 .\n")
    out = tmp_path / "out"
    rc = main(["infer", str(model), "--data", str(truth), "-o", str(out), "--eval", "--category", "T:1", "-q"])
    assert rc == 0, capsys.readouterr().err
    doc = json.loads((out / "summary.json").read_text())
    assert doc["metrics"]["categorical_accuracy"] == 1.0
    # and `pslc eval` on that output agrees
    rc = main(["eval", str(out), "--truth", str(truth), "--category", "T:1", "--json"])
    assert rc == 0
    again = json.loads(capsys.readouterr().out)
    assert again["categorical_accuracy"] == 1.0
    assert again["mse"] == pytest.approx(doc["metrics"]["mse"], abs=1e-6)
