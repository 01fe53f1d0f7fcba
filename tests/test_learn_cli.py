"""``pslc learn``: the written rule file differs from the input only in its weight
tokens, nothing is overwritten by accident, and bad input is a clear error."""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

import pytest
from helpers_learn import paper_data, paper_rules_file

from pslc.api import load
from pslc.cli import main

NUMBER = re.compile(r"[0-9]+(\.[0-9]+)?([eE]-?[0-9]+)?")


@pytest.fixture(scope="module")
def setup(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("learncli")
    rules = paper_rules_file(tmp)
    data = paper_data(tmp / "train", images=10, objects=5, seed=0)
    return tmp, rules, data


def run(args, capsys):
    rc = main([str(a) for a in args])
    out = capsys.readouterr()
    return rc, out.out, out.err


def strip_weights(path: Path) -> str:
    """The file's text with every weight token replaced by a placeholder."""
    model = load(path)
    text = path.read_bytes().decode("utf-8")
    spans = sorted({(r.node.weight.span.start, r.node.weight.span.end) for r in model.rules
                    if r.node.weight is not None}
                   | {(d.node.weight.span.start, d.node.weight.span.end) for d in model.duplicates
                      if d.node.weight is not None})
    out, pos = [], 0
    norm = text.replace("\r\n", "\n")
    for s, e in spans:
        out.append(norm[pos:s])
        out.append("<W>")
        pos = e
    out.append(norm[pos:])
    return "".join(out)


def test_learned_file_differs_only_in_weights(setup, capsys, tmp_path):
    _, rules, data = setup
    src = tmp_path / "model.psl"
    # comments, blank lines, odd spacing and a CRLF line end must all survive
    text = "# the paper's rules\n" + rules.read_text(encoding="utf-8").replace(
        "0.957: INTERSECTIONUNDER", "0.957:   INTERSECTIONUNDER  // under the walk\n  ").replace(
        "0.561: HASCOLOR", "0.561: HASCOLOR", 1)
    text = text.replace("\n0.709:", "\r\n0.709:")
    src.write_bytes(text.encode("utf-8"))
    out = tmp_path / "learned.psl"
    report = tmp_path / "report.json"
    rc, stdout, err = run(["learn", src, "--data", data, "-o", out, "--report", report, "-q"], capsys)
    assert rc == 0, err
    new = out.read_bytes().decode("utf-8")
    assert new != text
    assert strip_weights(out) == strip_weights(src)
    assert "\r\n0." in new  # the CRLF line end was kept
    assert src.read_bytes().decode("utf-8") == text  # the input is untouched
    # the learned weights in the file are the reported ones
    doc = json.loads(report.read_text())
    learned = load(out)
    for row, r in zip(doc["rules"], learned.rules):
        if row["hard"]:
            assert r.weight is None
        else:
            assert abs(r.weight - row["learned"]) <= 1e-5 * max(row["learned"], 1e-300)
    assert doc["method"] == "bilevel-mse" and doc["losses"]
    assert {"weight", "learned", "discarded", "line", "text"} <= set(doc["rules"][0])
    # the table on stdout lists old and new weights and marks discarded rules
    assert "learned" in stdout.splitlines()[0]
    disc = [r for r in doc["rules"] if r["discarded"]]
    assert stdout.count("[discarded by the data]") == len(disc)
    top = max(r["learned"] for r in doc["rules"] if not r["hard"])
    assert all(r["learned"] < 1e-3 * top for r in disc)


@pytest.mark.parametrize("method", ["mle", "mple", "perceptron", "bilevel-bce"])
def test_every_method_from_the_command_line(setup, capsys, tmp_path, method):
    _, rules, data = setup
    out = tmp_path / f"{method}.psl"
    rc, _, err = run(["learn", rules, "--data", data, "-o", out, "--method", method, "--steps", "3", "-q"],
                     capsys)
    assert rc == 0, err
    assert strip_weights(out) == strip_weights(rules)


def test_never_overwrites_by_accident(setup, capsys, tmp_path):
    _, rules, data = setup
    src = tmp_path / "m.psl"
    shutil.copy(rules, src)
    before = src.read_bytes()
    # -o naming the input
    rc, _, err = run(["learn", src, "--data", data, "-o", src], capsys)
    assert rc == 1 and "PSL713" in err and src.read_bytes() == before
    # an existing -o file
    out = tmp_path / "out.psl"
    out.write_text("keep me\n")
    rc, _, err = run(["learn", src, "--data", data, "-o", out], capsys)
    assert rc == 1 and "PSL712" in err and out.read_text() == "keep me\n"
    rc, _, err = run(["learn", src, "--data", data, "-o", out, "--force", "-q", "--steps", "2"], capsys)
    assert rc == 0 and out.read_text() != "keep me\n"
    # no -o at all
    rc, _, err = run(["learn", src, "--data", data], capsys)
    assert rc == 1 and "PSL712" in err
    # --in-place rewrites the input, and only its weights
    rc, _, err = run(["learn", src, "--data", data, "--in-place", "-q", "--steps", "2"], capsys)
    assert rc == 0, err
    assert src.read_bytes() != before
    assert strip_weights(src) == strip_weights(rules)
    assert not list(tmp_path.glob(".m.psl.*.tmp"))  # the atomic write left no temporary file


def test_bad_data_is_a_clear_error(setup, capsys, tmp_path):
    _, rules, data = setup
    bad = tmp_path / "bad"
    shutil.copytree(data, bad)
    (bad / "hascolor_obs.tsv").write_text("o00\twhite\timg0000\tnot-a-number\n")
    out = tmp_path / "o.psl"
    rc, _, err = run(["learn", rules, "--data", bad, "-o", out], capsys)
    assert rc == 1 and "PSL408" in err and "hascolor_obs.tsv" in err
    assert not out.exists()


def test_data_without_truth_is_a_clear_error(setup, capsys, tmp_path):
    _, rules, data = setup
    nt = tmp_path / "notruth"
    shutil.copytree(data, nt)
    (nt / "istype_truth.tsv").unlink()
    out = tmp_path / "o.psl"
    rc, _, err = run(["learn", rules, "--data", nt, "-o", out], capsys)
    assert rc == 1 and "PSL702" in err and "truth" in err
    assert not out.exists()


def test_model_without_targets_is_a_clear_error(setup, capsys, tmp_path):
    _, _, data = setup
    nt = tmp_path / "notargets"
    nt.mkdir()
    for name in ("hascolor_obs.tsv", "intersectionbehind_obs.tsv"):
        shutil.copy(data / name, nt / name)
    model = tmp_path / "m.psl"
    model.write_text("1.0: HASCOLOR(O, 'red', I) >> INTERSECTIONBEHIND(O, 'bckgr', I) ^2\n")
    rc, _, err = run(["learn", model, "--data", nt, "-o", tmp_path / "o.psl"], capsys)
    assert rc == 1 and "PSL701" in err
