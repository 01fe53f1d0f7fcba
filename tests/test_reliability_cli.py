"""Reliability round 3: what the hostile-input pass over every command found (tests/hostile_cli.py),
each as a regression test through the command line. Every case is a diagnostic with a code
and exit 1 (or a click usage error, exit 2) — never an internal error, a hang or a run that
reads forever."""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
from pathlib import Path

import pytest

from pslc.cli import main

ROOT = Path(__file__).resolve().parents[1]
KNOWS = ROOT / "tests" / "fixtures" / "data" / "knows"


@contextlib.contextmanager
def deadline(seconds: int = 30):
    """A FIFO opened for reading blocks until a writer comes: fail instead of hanging."""
    def fail(signum, frame):
        raise AssertionError(f"still running after {seconds} s (blocked on a FIFO, or reading forever?)")

    old = signal.signal(signal.SIGALRM, fail)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


def run(argv, capsys) -> tuple[int, str]:
    with deadline():
        rc = main([str(a) for a in argv])
    out = capsys.readouterr()
    text = out.out + out.err
    assert "internal error" not in text and "Traceback" not in text, text
    return rc, text


@pytest.fixture
def knows(tmp_path) -> Path:
    dst = tmp_path / "knows"
    shutil.copytree(KNOWS, dst)
    return dst


# ------------------------------------------------------------- schema shapes ----
@pytest.mark.parametrize("text, message, line", [
    ("predicates = 3\n", "`predicates` must be a table of declarations", 1),
    ("# x\n[predicates]\nKNOWS = 3\n", "predicate `KNOWS`: its declaration must be a table, not int", 3),
    ('[predicates]\nKNOWS = ["p", "q"]\n', "its declaration must be a table, not list", 2),
    ('\n[predicates.KNOWS]\nargs = [1, 2]\n', "predicate `KNOWS`", 2),
])
def test_schema_tables_of_the_wrong_type(knows, capsys, text, message, line):
    (knows / "knows.schema.toml").write_text(text)
    rc, out = run(["lint", knows / "knows.psl", "--format", "concise"], capsys)
    assert rc == 1 and f"knows.schema.toml:{line}: PSL401 " in out and message in out, out


@pytest.mark.parametrize("name, text, message", [
    ("s.json", '{"predicates": [1, 2]}', "`predicates` must be a table"),
    ("s.json", '{"predicates": {"Knows/2": 5}}', "its declaration must be a table, not int"),
    ("s.json", '{"predicates": {"Kn\\u00f6ws/2": {"arity": 2}}}', "a predicate name is ASCII"),
    ("s.json", '{"predicates": {"Li ved/2": {}}}', "has no arity"),
    ("s.json", '{"predicates": {"Knows/2": {}, "Li ved": {"arity": 2}}}', "a predicate name is ASCII"),
    ("s.json", '{"predicates": {"Knows/2": {}, "Lived": {"types": 5}}}', "has no arity"),
    ("s.yaml", "predicates:\n  Knows/2: {}\n  5: {}\n", "predicate `5` has no arity"),
    ("s.json", '{"predicates": {"Li ved": {"arity": 2}}}', "String should match pattern"),
    ("s.data", "predicates: [a, b]\n", "the `predicates` section must map"),
    ("s.data", "predicates:\n  Lived:\n    - types: 5\n", "has no arity"),
    ("s.data", "predicates:\n  'L d':\n    - types: [a]\n    - open\n", "a predicate name is ASCII"),
])
def test_runtime_config_and_data_file_schemas_of_the_wrong_shape(knows, capsys, name, text, message):
    (knows / name).write_text(text)
    rc, out = run(["lint", knows / "knows.psl", "--schema", knows / name, "--format", "concise"], capsys)
    assert rc == 1 and "PSL401" in out and message in out, out
    rc, out = run(["infer", knows / "knows.psl", "--data", knows / "data", "--schema", knows / name,
                   "-o", knows / "out", "-q"], capsys)
    assert rc == 1 and "PSL401" in out and message in out, out


# ------------------------------------------------- input files that are not files ----
def _specials(tmp_path: Path) -> dict[str, Path]:
    fifo = tmp_path / "fifo.psl"
    os.mkfifo(fifo)
    zero = tmp_path / "zero.psl"
    zero.symlink_to("/dev/zero")
    return {"fifo": fifo, "dev-zero": zero, "dev-null": Path("/dev/null")}


@pytest.mark.parametrize("kind", ["fifo", "dev-zero", "dev-null"])
def test_a_rule_file_that_is_a_fifo_or_device(tmp_path, knows, capsys, kind):
    path = _specials(tmp_path)[kind]
    for argv in (["lint", path], ["fmt", "--check", path],
                 ["infer", path, "--data", knows / "data", "-o", tmp_path / "o", "-q"],
                 ["audit", path]):
        rc, out = run(argv, capsys)
        assert rc == 1 and "PSL280" in out and ("a FIFO" in out or "a device" in out), (argv, out)


@pytest.mark.parametrize("kind", ["fifo", "dev-zero"])
def test_a_schema_or_lint_config_that_is_a_fifo_or_device(tmp_path, knows, capsys, kind):
    path = _specials(tmp_path)[kind]
    rc, out = run(["lint", knows / "knows.psl", "--schema", path, "--format", "concise"], capsys)
    assert rc == 1 and "PSL401" in out and "not a file" in out, out
    rc, out = run(["infer", knows / "knows.psl", "--data", knows / "data", "--schema", path, "-o",
                   tmp_path / "o", "-q"], capsys)
    assert rc == 1 and "PSL401" in out, out
    rc, out = run(["lint", knows / "knows.psl", "--config", path], capsys)
    assert rc == 2 and "PSL290" in out and "not a file" in out, out  # lint: a bad configuration is exit 2


@pytest.mark.parametrize("kind", ["fifo", "dev-zero", "bad-utf8"])
def test_scene_and_experiment_configs_that_cannot_be_read(tmp_path, capsys, kind):
    if kind == "bad-utf8":
        path = tmp_path / "c.yaml"
        path.write_bytes(b"seed: 1 # caf\xe9\n")
    else:
        path = _specials(tmp_path)[kind]
    rc, out = run(["experiment", path, "--print-config"], capsys)
    assert rc == 1 and "PSL750" in out, out
    rc, out = run(["generate", "-n", "1", "-o", tmp_path / "g", "--config", path, "-q"], capsys)
    assert rc == 1 and "PSL607" in out, out
    assert not (tmp_path / "g").exists()


@pytest.mark.parametrize("kind", ["folder", "fifo", "bad-utf8", "binary"])
def test_eval_predictions_that_cannot_be_read(tmp_path, knows, capsys, kind):
    out_dir = tmp_path / "out"
    assert main([str(a) for a in ["infer", knows / "knows.psl", "--data", knows / "data", "-o", out_dir, "-q"]]) == 0
    bad = out_dir / "OTHER.tsv"
    if kind == "folder":
        bad.mkdir()
    elif kind == "fifo":
        os.mkfifo(bad)
    else:
        bad.write_bytes(b"alice\tbob\t0.5\xff\n" if kind == "bad-utf8" else b"\x00\x01")
    capsys.readouterr()
    rc, text = run(["eval", out_dir, "--truth", knows / "data"], capsys)
    assert rc == 1 and ("PSL404" in text or "PSL403" in text) and "OTHER.tsv" in text, text
    rc, text = run(["eval", bad, "--truth", knows / "data"], capsys)
    assert rc == 1 and "PSL" in text, text
