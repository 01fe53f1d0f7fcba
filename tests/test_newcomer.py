"""The rough edges a newcomer hit: each one pinned."""

from __future__ import annotations

import io
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pslc.cli import main

ROOT = Path(__file__).resolve().parents[1]


# --- pslc rules

def test_rules_lists_every_shipped_rule_file(capsys):
    assert main(["rules"]) == 0
    out = capsys.readouterr().out
    for name in ("street/paper", "street/prior", "street/cleaned", "examples/social", "examples/topics"):
        assert name in out
    assert "verbatim from its appendix" in out


def test_rules_copy_never_overwrites(tmp_path, capsys):
    dest = tmp_path / "r"
    assert main(["rules", "copy", "street/paper", "social", "-o", str(dest)]) == 0
    assert sorted(p.name for p in dest.iterdir()) == ["paper.psl", "paper.schema.toml",
                                                      "social.psl", "social.schema.toml"]
    (dest / "paper.psl").write_text("// mine\n")
    assert main(["rules", "copy", "paper", "-o", str(dest)]) == 1
    assert "already exist" in capsys.readouterr().err
    assert (dest / "paper.psl").read_text() == "// mine\n"


def test_rules_unknown_name_lists_the_known_ones(capsys):
    assert main(["rules", "show", "nope"]) == 1
    err = capsys.readouterr().err
    assert "no shipped rule file `nope`" in err and "street/paper" in err


def test_rules_path_and_show(capsys):
    assert main(["rules", "path", "paper"]) == 0
    path = Path(capsys.readouterr().out.strip())
    assert path.read_bytes() == (ROOT / "rules/street/paper.psl").read_bytes()
    assert main(["rules", "show", "examples/topics"]) == 0
    assert capsys.readouterr().out == (ROOT / "rules/examples/topics.psl").read_text()


# --- fmt

def test_every_shipped_rule_file_is_formatted_or_kept_verbatim_on_purpose(capsys):
    assert main(["fmt", "--check", str(ROOT / "rules")]) == 0
    err = capsys.readouterr().err
    assert "skipped" in err and "paper.psl" in err and "0 files would be reformatted" in err


def test_fmt_exclude_and_no_exclude(tmp_path, capsys, monkeypatch):
    (tmp_path / "pslc.toml").write_text('[fmt]\nexclude = ["keep/*.psl"]\n')
    (tmp_path / "keep").mkdir()
    messy = "1.0:A(X)>>B(X)\n"
    (tmp_path / "keep" / "a.psl").write_text(messy)
    (tmp_path / "b.psl").write_text(messy)
    monkeypatch.chdir(tmp_path)
    assert main(["fmt", "."]) == 0
    assert (tmp_path / "keep" / "a.psl").read_text() == messy
    assert (tmp_path / "b.psl").read_text() != messy
    assert "1 skipped" in capsys.readouterr().err
    assert main(["fmt", "--check", "--no-exclude", "keep/a.psl"]) == 1


def test_fmt_diff_headers_have_one_slash(tmp_path, capsys):
    f = tmp_path / "x.psl"
    f.write_text("1.0:A(X)>>B(X)\n")
    assert main(["fmt", "--diff", str(f)]) == 1
    out = capsys.readouterr().out
    assert f"--- a{f}" in out and "a//" not in out and "b//" not in out


def test_fmt_of_an_empty_folder_is_an_error(tmp_path, capsys):
    assert main(["fmt", str(tmp_path)]) == 1
    assert "PSL280" in capsys.readouterr().err


# --- compile --to cvxpy

def test_cvxpy_script_finds_its_data_beside_itself(tmp_path):
    pytest.importorskip("cvxpy")
    from pslc.data.synthetic import generate_paper_data

    data = tmp_path / "data"
    generate_paper_data(data, 2, 3, seed=0)
    assert main(["compile", str(ROOT / "rules/street/paper.psl"), "--data", str(data), "--to", "cvxpy",
                 "-o", str(tmp_path / "sub" / "prog.py")]) == 0
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    r = subprocess.run([sys.executable, str(tmp_path / "sub" / "prog.py")], cwd=elsewhere,
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "objective" in r.stdout


# --- learn's message

def test_learn_says_when_weights_were_only_rescaled():
    from types import SimpleNamespace

    from pslc.cli.learn import _weights_changed

    nan = float("nan")
    same = SimpleNamespace(weights=np.array([1.0, 2.0, nan]), initial_weights=np.array([1.0, 2.0, nan]))
    assert _weights_changed(same) == "weights unchanged"
    scaled = SimpleNamespace(weights=np.array([0.25, 0.5, nan, 0.0]),
                             initial_weights=np.array([1.0, 2.0, nan, 0.0]))
    assert _weights_changed(scaled).startswith("weights rescaled by 0.25")
    moved = SimpleNamespace(weights=np.array([0.3, 0.5]), initial_weights=np.array([1.0, 2.0]))
    assert _weights_changed(moved) == "2 of 2 weights changed"


# --- corrupt

def test_corrupt_says_what_it_wrote(tmp_path, capsys):
    pytest.importorskip("cv2")
    from pslc.scenes.imageio import write_png

    img = (np.arange(64 * 64 * 3) % 251).astype(np.uint8).reshape(64, 64, 3)
    write_png(tmp_path / "in.png", img)
    assert main(["corrupt", str(tmp_path / "in.png"), "--corruption", "fog", "--severity", "2",
                 "-o", str(tmp_path / "out.png")]) == 0
    err = capsys.readouterr().err
    assert "wrote" in err and "out.png" in err and "fog severity 2" in err


# --- progress without a terminal

def test_progress_writes_plain_lines_when_not_a_terminal():
    from pslc.progress import LineProgress, progress

    buf = io.StringIO()
    bar = progress(range(20), desc="work", unit="step", file=buf)
    assert isinstance(bar, LineProgress)
    assert list(bar) == list(range(20))
    text = buf.getvalue()
    assert "\x1b" not in text and "\r" not in text
    lines = text.splitlines()
    assert lines[0] == "work: 0/20 step" and lines[-1] == "work: 20/20 step done"
    assert len(lines) == 11  # start, nine tenths, done: by count, the same on every machine


def test_progress_quiet_writes_nothing():
    from pslc.progress import progress

    buf = io.StringIO()
    bar = progress(total=5, desc="x", file=buf, disable=True)
    for _ in range(5):
        bar.update(1)
    bar.close()
    assert buf.getvalue() == ""


# --- the experiment's quality gate

def test_quality_gate_names_every_failure():
    from pslc.experiment.config import QualityGate
    from pslc.experiment.outputs import quality_gate

    seg = [{"condition": "clean", "miou": 0.3, "iou_pedestrian": 0.02, "iou_traffic_sign": 0.5,
            "iou_traffic_signal": float("nan")}]
    g = quality_gate(seg, QualityGate(min_miou=0.4, min_object_iou=0.1))
    assert not g["passed"]
    assert any("mIoU 0.300" in t for t in g["failures"])
    assert any("pedestrian" in t for t in g["failures"])
    assert any("traffic signal" in t for t in g["failures"])   # NaN fails
    assert not any("traffic sign " in t for t in g["failures"])
    assert quality_gate(seg, QualityGate(min_miou=0.2, min_object_iou=None))["passed"]


def test_report_shows_a_red_box_below_the_gate():
    import inspect

    from pslc.experiment import report

    html = report.gate_box({"passed": False, "failures": ["clean mIoU 0.100 is below 0.4 <b>"]})
    assert "id='quality-gate'" in html and "clean mIoU 0.100 is below 0.4 &lt;b&gt;" in html
    assert report.gate_box({"passed": True, "failures": []}) == "" and report.gate_box(None) == ""
    src = inspect.getsource(report.write_report)  # the box comes before the paper's comparison
    assert "gate_box(" in src and src.index("gate_box(") < src.index("_comparison(")
    assert "The paper's comparison" in inspect.getsource(report._comparison)


@pytest.mark.parametrize("allow, code", [(False, 3), (True, 0)])
def test_experiment_exits_3_below_the_gate(tmp_path, monkeypatch, capsys, allow, code):
    from pslc.experiment import run as run_mod

    def fake_run(cfg, out, **kw):
        return run_mod.ExperimentResult(Path(out), [], {"quality": {
            "passed": False, "failures": ["clean IoU of pedestrian 0.020 is below 0.1"]}},
            run_mod.Cache(tmp_path / "c", reuse=False), 1.0)

    monkeypatch.setattr(run_mod, "run_experiment", fake_run)
    argv = ["experiment", "--quick", "-q", "-o", str(tmp_path / "o")]
    assert main(argv + (["--allow-weak-network"] if allow else [])) == code
    err = capsys.readouterr().err
    assert "below the quality gate" in err and "pedestrian 0.020" in err   # loud even with -q


# --- concise output and the summary line

@pytest.mark.parametrize("command", ["lint", "audit"])
def test_concise_lines_and_the_summary_are_separate_lines(tmp_path, command):
    f = tmp_path / "b.psl"
    f.write_text("1.0: Knows(A, B) & >> Knows(B, A)\n1: A(X) >> B(Y)")   # no final newline
    script = Path(sys.executable).with_name("pslc")
    argv = [str(script)] if script.is_file() else [sys.executable, "-m", "pslc"]
    r = subprocess.run(argv + [command, str(f), "--format", "concise"], capture_output=False,
                       stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, timeout=120)
    lines = r.stdout.splitlines()
    diag = [ln for ln in lines if ": PSL" in ln]
    assert len(diag) >= 2
    for ln in diag:   # a diagnostic line never carries the summary, nor another diagnostic
        assert ln.count(": PSL") == 1 and "errors," not in ln, ln
    assert any(ln.split(": ", 1)[-1].startswith(("2 errors", "1 file checked")) or
               ln.startswith("1 file checked") for ln in lines), lines
