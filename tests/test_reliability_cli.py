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


# ---------------------------------------------------- paths the system refuses ----
def _predictions(knows: Path, out: Path) -> Path:
    assert main([str(a) for a in ["infer", knows / "knows.psl", "--data", knows / "data", "-o", out, "-q"]]) == 0
    return out


def test_a_path_the_system_refuses_is_psl463_not_an_internal_error(tmp_path, knows, capsys):
    pred = _predictions(knows, tmp_path / "pred")
    long = tmp_path / ("x" * 300)  # ENAMETOOLONG: os.stat raises it, Path.exists does not swallow it
    for argv in (["infer", knows / "knows.psl", "--data", long, "-o", tmp_path / "o", "-q"],
                 ["infer", knows / "knows.psl", "--data", knows / "data", "-o", long, "-q"],
                 ["audit", knows / "knows.psl", "--data", knows / "data", "-o", long],
                 ["learn", knows / "knows.psl", "--data", knows / "data", "-o", long, "-q", "--steps", "1"],
                 ["eval", pred, "--truth", long]):
        rc, out = run(argv, capsys)
        assert rc == 1 and "PSL463" in out and "File name too long" in out, (argv[0], out)
    loop = tmp_path / "loop"
    loop.symlink_to(loop)
    for argv in (["infer", knows / "knows.psl", "--data", knows / "data", "-o", loop, "-q"],
                 ["example", "-o", loop, "--images", "1", "--objects", "1", "-q"],
                 ["learn", knows / "knows.psl", "--data", knows / "data", "-o", loop, "-q", "--steps", "1"],
                 ["lint", knows / "knows.psl", "--config", loop], ["lint", loop], ["fmt", loop]):
        rc, out = run(argv, capsys)
        assert rc in (1, 2) and "PSL" in out, (argv[0], out)  # lint: a bad --config is exit 2


@pytest.mark.parametrize("argv, option", [
    (["extract", "--dataset", "camvid", "P", "-o", "O", "--classmap", "F"], "--classmap"),
    (["extract", "--dataset", "generic", "P", "-o", "O", "--frost-dir", "P"], "--frost-dir"),
    (["extract", "--dataset", "generic", "P", "-o", "O", "--corruption", "fog", "--severity", "1",
      "--frost-dir", "P"], "--frost-dir"),
    (["experiment", "--quick", "--print-config", "-o", "O"], "--output"),
    (["experiment", "--quick", "--print-config", "--resume"], "--resume"),
])
def test_options_of_another_mode_are_usage_errors(tmp_path, capsys, argv, option):
    f = tmp_path / "f.json"
    f.write_text("{}")
    names = {"P": tmp_path, "O": tmp_path / "o", "F": f}
    rc, out = run([str(names.get(a, a)) for a in argv], capsys)
    assert rc == 2 and "Error:" in out and option in out, out
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("argv, option", [
    (["infer", "M", "--data", "D", "-o", "O", "--stream", "--batch-mb", "nan"], "--batch-mb"),
    (["infer", "M", "--data", "D", "-o", "O", "--stream", "--batch-mb", "inf"], "--batch-mb"),
    (["infer", "M", "--data", "D", "-o", "O", "--stream", "--batch-mb", "1e308"], "--batch-mb"),
    (["example", "-o", "O", "--objects", "99999999999999999999"], "--objects"),
    (["example", "-o", "O", "--images", "99999999999999999999"], "--images"),
    (["example", "-o", "O", "--seed", "-1"], "--seed"),
    (["generate", "-o", "O", "-n", "99999999999999999999"], "-n"),
    (["generate", "-o", "O", "-n", "1", "--size", "1", "1"], "--size"),
    (["generate", "-o", "O", "-n", "1", "--size", "100000", "100000"], "--size"),
    (["learn", "M", "--data", "D", "-o", "L", "--steps", "99999999999999999999"], "--steps"),
    (["explain", "M", "--data", "D", "--atom", "A('a')", "--object", "a"], "not both"),
    # numbers Python reads but a shell script's user did not mean: other scripts' digits, `_`
    (["example", "-o", "O", "--images", "\u0661\u0662"], "--images"),
    (["example", "-o", "O", "--objects", "\uff13"], "--objects"),
    (["generate", "-o", "O", "-n", "1_0"], "-n"),
    (["infer", "M", "--data", "D", "-o", "O", "--tolerance", "\uff11e-6"], "--tolerance"),
    (["infer", "M", "--data", "D", "-o", "O", "--stream", "--batch-mb", "\u0968"], "--batch-mb"),
    (["learn", "M", "--data", "D", "-o", "L", "--steps", "\u0967\u0966"], "--steps"),
])
def test_option_values_no_command_can_use_are_usage_errors(tmp_path, knows, capsys, argv, option):
    names = {"M": knows / "knows.psl", "D": knows / "data", "O": tmp_path / "o", "L": tmp_path / "l.psl"}
    rc, out = run([names.get(a, a) for a in argv], capsys)
    assert rc == 2 and "Error:" in out and option in out, out
    assert not (tmp_path / "o").exists()


# ------------------------------------------------------------ corrupt's output ----
@pytest.fixture(scope="module")
def image(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("scenes") / "g"
    assert main(["generate", "-n", "1", "--size", "64", "128", "-o", str(out), "-q"]) == 0
    return min((out / "rgb").glob("*.png"))


@pytest.mark.parametrize("kind", ["empty", "dev-full", "fifo", "loop", "under-a-file", "folder"])
def test_corrupt_checks_its_output_before_any_work(tmp_path, image, capsys, kind):
    plain = tmp_path / "plain.txt"
    plain.write_text("mine\n")
    paths = {"empty": "", "dev-full": "/dev/full", "fifo": tmp_path / "fifo", "loop": tmp_path / "loop",
             "under-a-file": plain / "x.png", "folder": tmp_path}
    if kind == "fifo":
        os.mkfifo(paths["fifo"])
    if kind == "loop":
        paths["loop"].symlink_to(paths["loop"])
    rc, out = run(["corrupt", image, "--corruption", "fog", "--severity", "1", "-o", paths[kind], "-q"], capsys)
    assert rc in (1, 2) and ("PSL460" in out or "Error:" in out), out
    assert plain.read_text() == "mine\n"


def test_corrupt_writes_in_one_step_keeping_the_mode(tmp_path, image, capsys):
    out = tmp_path / "c.png"
    out.write_bytes(b"old")
    out.chmod(0o640)
    rc, _ = run(["corrupt", image, "--corruption", "fog", "--severity", "1", "-o", out, "-q"], capsys)
    assert rc == 0 and out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and (out.stat().st_mode & 0o777) == 0o640
    assert [p.name for p in tmp_path.iterdir()] == ["c.png"]  # no temporary file left


# ------------------------------------------------- outputs that are the inputs ----
@pytest.mark.parametrize("target", ["knows.psl", "knows.schema.toml", "data/lived_obs.tsv"])
def test_audit_never_writes_its_report_over_an_input(knows, capsys, target):
    (knows / "knows.schema.toml").write_text('[predicates.KNOWS]\nargs = ["a", "b"]\nopen = true\n'
                                             '[predicates.LIVED]\nargs = ["a", "b"]\nopen = false\n')
    before = (knows / target).read_bytes()
    rc, out = run(["audit", knows / "knows.psl", "--data", knows / "data", "-o", knows / target], capsys)
    assert rc == 1 and "PSL460" in out and "one of this command's inputs" in out, out
    assert (knows / target).read_bytes() == before


def test_eval_never_writes_its_metrics_over_the_predictions(tmp_path, knows, capsys):
    out_dir = tmp_path / "out"
    assert main([str(a) for a in ["infer", knows / "knows.psl", "--data", knows / "data", "-o", out_dir, "-q"]]) == 0
    before = (out_dir / "KNOWS.tsv").read_bytes()
    for target in (out_dir / "KNOWS.tsv", knows / "data" / "knows_truth.tsv"):
        rc, out = run(["eval", out_dir, "--truth", knows / "data", "-o", target], capsys)
        assert rc == 1 and "PSL460" in out, out
    assert (out_dir / "KNOWS.tsv").read_bytes() == before
    rc, _ = run(["eval", out_dir, "--truth", knows / "data", "-o", out_dir / "metrics.json"], capsys)
    assert rc == 0 and (out_dir / "metrics.json").is_file()


# ----------------------------------------------------------- configs' contents ----
def test_a_config_predicate_name_that_is_not_ascii(tmp_path, knows, capsys):
    pred = _predictions(knows, tmp_path / "pred")
    cfg = knows / "config.json"
    cfg.write_text(cfg.read_text().replace("Lived/2", "L\u00efved/2"))
    for argv in (["infer", cfg, "-o", knows / "o", "-q"], ["audit", knows / "knows.psl", "--data", cfg],
                 ["eval", pred, "--truth", cfg]):
        rc, out = run(argv, capsys)
        assert rc == 1 and "PSL401" in out and "config.json:10" in out and "L\u00efved" in out, (argv[0], out)


@pytest.mark.parametrize("cut", ["junk", "half", "blank"])
def test_fmt_of_a_damaged_yaml_config(knows, capsys, cut):
    cfg = knows / "configs" / "config.yaml"
    text = cfg.read_text()
    cfg.write_text({"junk": text + "\x01 ) ]", "half": text[:150], "blank": " \t\n"}[cut])
    before = cfg.read_bytes()
    rc, out = run(["fmt", cfg], capsys)
    assert rc == 1 and "PSL401" in out, out
    assert cfg.read_bytes() == before


# ------------------------------------------------ infer --stream's resume state ----
@pytest.fixture(scope="module")
def paper(tmp_path_factory) -> tuple[Path, Path]:
    from pslc.data.synthetic import generate_paper_data

    base = tmp_path_factory.mktemp("paper")
    return ROOT / "rules" / "street" / "paper.psl", generate_paper_data(base / "d", 30, 4, seed=2)


def _interrupted(argv) -> None:
    """Run `infer --stream` and stop it after its first batch, as Ctrl-C would."""
    from pslc.stream import run as stream_run

    real = stream_run.run_map

    def first_then_stop(*a, **k):
        for i, doc in enumerate(real(*a, **k)):
            if i == 1:
                raise KeyboardInterrupt
            yield doc

    stream_run.run_map = first_then_stop
    try:
        assert main([str(a) for a in argv]) == 130
    finally:
        stream_run.run_map = real


@pytest.mark.parametrize("rel, content", [
    ("manifest.json", "[]"), ("manifest.json", "null"), ("manifest.json", None),
    ("spilled.json", "{"), ("spilled.json", "{}"), ("spilled.json", "[1]"), ("spilled.json", None),
    ("batches/b00000.json", "{"), ("batches/b00000.json", "{}"), ("batches/b00000/ISTYPE.tsv", "GONE"),
])
def test_a_damaged_resume_state_is_done_again(tmp_path, paper, capsys, rel, content):
    model, data = paper
    clean = tmp_path / "clean"
    argv = ["infer", model, "--data", data, "-q", "--stream", "--batch-mb", "0.01"]
    assert main([str(a) for a in argv + ["-o", clean]]) == 0
    out = tmp_path / "out"
    _interrupted(argv + ["-o", out])
    target = out / ".pslc-stream" / rel
    assert target.exists()
    if content == "GONE":
        target.unlink()
    else:
        shutil.rmtree(target) if target.is_dir() else target.unlink()
        target.mkdir() if content is None else target.write_text(content)
    capsys.readouterr()
    rc, _ = run(argv + ["-o", out], capsys)
    assert rc == 0
    assert (out / "ISTYPE.tsv").read_bytes() == (clean / "ISTYPE.tsv").read_bytes()


@pytest.mark.parametrize("argv, option", [
    (["audit", "M", "--data", "D", "-o", ""], "--output"),
    (["eval", "P", "--truth", "D", "-o", ""], "--output"),
    (["learn", "M", "--data", "D", "-o", "L", "--report", "", "--steps", "1", "-q"], "--report"),
    (["learn", "M", "--data", "D", "-o", "", "--steps", "1", "-q"], "--output"),
    (["infer", "M", "--data", "D", "-o", "O", "-q", "--batch-mb", "2"], "--batch-mb goes with --stream"),
    (["infer", "M", "--data", "D", "-o", "O", "-q", "--partition-by", "I"], "--partition-by goes with --stream"),
])
def test_options_that_would_be_ignored_are_usage_errors(tmp_path, knows, capsys, argv, option):
    """`-o ""` (an unset shell variable) used to mean "no -o": the report went to the terminal
    and the metrics nowhere; --batch-mb and --partition-by without --stream did nothing."""
    pred = _predictions(knows, tmp_path / "pred")
    names = {"M": knows / "knows.psl", "D": knows / "data", "O": tmp_path / "o", "L": tmp_path / "l.psl",
             "P": pred}
    capsys.readouterr()
    rc, out = run([names.get(a, a) for a in argv], capsys)
    assert rc == 2 and "Error:" in out and option in out, out
    assert not (tmp_path / "o").exists() and not (tmp_path / "l.psl").exists()
