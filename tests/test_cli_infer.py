"""`pslc infer` and `pslc compile` end to end (in-process, via pslc.cli.main)."""

import json
from pathlib import Path

import numpy as np
import pytest

from pslc.cli import main
from pslc.data.synthetic import generate_paper_data

ROOT = Path(__file__).resolve().parents[1]
PAPER = str(ROOT / "rules" / "street" / "paper.psl")


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    return generate_paper_data(tmp_path_factory.mktemp("d") / "4x6", 4, 6, seed=1)


def test_infer_writes_predictions_and_summary(data, tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["infer", PAPER, "--data", str(data), "-o", str(out), "-q"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    for key in ("status", "objective", "ground_rules", "ground_rules_per_rule", "max_constraint_violation",
                "timings"):
        assert key in summary
    assert summary["status"] == "optimal"
    assert set(summary["timings"]) >= {"load_s", "ground_s", "compile_s", "solve_s"}
    scr = summary["screening"]  # the solver kept fewer hinges than the program has
    assert 1 <= scr["rounds"] <= 8 and 0 < scr["hinges_solved"] < scr["hinge_candidates"]
    per_rule = summary["ground_rules_per_rule"]
    assert len(per_rule) == 20 and sum(r["ground_rules"] for r in per_rule) == summary["ground_rules"]
    assert per_rule[0]["line"] < per_rule[1]["line"]
    lines = (out / "ISTYPE.tsv").read_text().splitlines()
    assert len(lines) == 4 * 6 * 3
    rows = [ln.split("\t") for ln in lines]
    vals = {}
    for o, c, i, v in rows:
        vals.setdefault((o, i), []).append(float(v))
    assert all(abs(sum(v) - 1.0) < 1e-5 for v in vals.values())
    assert summary["duplicates_dropped"] and summary["duplicates_dropped"][0]["weight"] == pytest.approx(0.841)


def test_infer_refuses_a_non_empty_folder(data, tmp_path, capsys):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "notes.txt").write_text("precious")
    assert main(["infer", PAPER, "--data", str(data), "-o", str(out), "-q"]) == 1
    assert "not empty" in capsys.readouterr().err
    assert (out / "notes.txt").read_text() == "precious"


def test_infer_from_a_runtime_config(data, tmp_path):
    cfg = {"rules": PAPER, "predicates": {
        "INTERSECTIONUNDER/3": {"observations": [str(data / "intersectionunder_obs.tsv")]},
        "INTERSECTIONBEHIND/3": {"observations": [str(data / "intersectionbehind_obs.tsv")]},
        "DISTANCE/3": {"observations": [str(data / "distance_obs.tsv")]},
        "HASCOLOR/3": {"observations": [str(data / "hascolor_obs.tsv")]},
        "ISTYPE/3": {"targets": [str(data / "istype_targets.tsv")], "truth": [str(data / "istype_truth.tsv")]}}}
    path = tmp_path / "config.json"
    path.write_text(json.dumps(cfg))
    out_a, out_b = tmp_path / "a", tmp_path / "b"
    assert main(["infer", str(path), "-o", str(out_a), "-q"]) == 0
    assert main(["infer", PAPER, "--data", str(data), "-o", str(out_b), "-q"]) == 0
    a = json.loads((out_a / "summary.json").read_text())
    b = json.loads((out_b / "summary.json").read_text())
    assert a["ground_rules"] == b["ground_rules"]
    assert a["objective"] == pytest.approx(b["objective"], rel=1e-9)


def test_infer_bad_data_is_exit_1_with_location(tmp_path, capsys):
    d = tmp_path / "bad"
    d.mkdir()
    (d / "knows_obs.tsv").write_text("a\tb\t0.5\na\tc\tlots\n")
    (d / "knows_targets.tsv").write_text("b\ta\n")
    rules = tmp_path / "m.psl"
    rules.write_text("1: Knows(A, B) >> Knows(B, A) ^2\n")
    assert main(["infer", str(rules), "--data", str(d), "-o", str(tmp_path / "o"), "-q"]) == 1
    err = capsys.readouterr().err
    assert "knows_obs.tsv:2" in err


def test_infer_infeasible_fails_instead_of_answering(tmp_path, capsys):
    d = tmp_path / "d"
    d.mkdir()
    (d / "a_obs.tsv").write_text("x\t1.0\n")
    (d / "b_targets.tsv").write_text("x\n")
    rules = tmp_path / "m.psl"
    rules.write_text("A(X) >> B(X) .\nA(X) >> ~B(X) .\n1: ~B(X)\n")
    out = tmp_path / "o"
    assert main(["infer", str(rules), "--data", str(d), "-o", str(out), "-q"]) == 1
    err = capsys.readouterr().err
    assert "cannot all hold" in err
    assert not out.exists()  # a failed run leaves no half-written output folder


@pytest.mark.parametrize("fmt", ["npz", "json"])
def test_compile_exports(data, tmp_path, fmt):
    out = tmp_path / f"p.{fmt}"
    assert main(["compile", PAPER, "--data", str(data), "--to", fmt, "-o", str(out), "-q"]) == 0
    assert out.exists() and out.stat().st_size > 0
    if fmt == "npz":
        d = np.load(out, allow_pickle=False)
        assert int(d["n_atoms"]) == 4 * 6 * 3
    # refuses to overwrite without --force
    assert main(["compile", PAPER, "--data", str(data), "--to", fmt, "-o", str(out), "-q"]) == 1


def test_summary_counts_ground_rules_as_the_reference(tmp_path):
    # tautologies (X = Y) counted; `1: 2 * B(X) = 1` one ground rule per grounding, `B(X) = 0.5` two
    (tmp_path / "m.psl").write_text("1: Link(X, Y) & B(Y) >> B(X)\n1: 2 * B(X) = 1 ^2\n1: B(X) = 0.5\n")
    d = tmp_path / "d"
    d.mkdir()
    (d / "link_obs.tsv").write_text("".join(f"{x}\t{y}\n" for x in "abc" for y in "abc"))
    (d / "b_targets.tsv").write_text("a\nb\nc\n")
    out = tmp_path / "out"
    assert main(["infer", str(tmp_path / "m.psl"), "--data", str(d), "-o", str(out), "-q"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    per_rule = summary["ground_rules_per_rule"]
    assert [r["ground_rules"] for r in per_rule] == [9, 3, 6]
    assert [r["tautologies_dropped"] for r in per_rule] == [3, 0, 0]
    assert [r["potentials"] for r in per_rule] == [6, 6, 6]
    assert summary["ground_rules"] == 18
    assert summary["pslc_counts"]["tautologies_dropped"] == 3
    assert summary["pslc_counts"]["potentials"] == summary["potentials"] == 18
    assert summary["pslc_counts"]["hinges_screened_out"] >= 0
