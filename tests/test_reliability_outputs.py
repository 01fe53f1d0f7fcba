"""Writing outputs (issue 13, items 4, 11-13 and 18): modes, symlinks, non-regular
targets, missing or read-only folders, whole-folder swaps, concurrent runs, option
values no command can use, and the exit status of Ctrl-C."""

from __future__ import annotations

import json
import os
import signal
import stat
import subprocess
import sys
import threading
import time
from pathlib import Path

import click
import pytest

from pslc.cli import main
from pslc.cli._common import run_cli
from pslc.data.synthetic import generate_paper_data
from pslc.errors import ConfigError
from pslc.outputs import OutputFolder, output_folder, write_atomic

ROOT = Path(__file__).resolve().parents[1]
PAPER = str(ROOT / "rules" / "street" / "paper.psl")
RULE = "1.0: A(X) >> B(X) ^2\n"
root_only = pytest.mark.skipif(os.geteuid() != 0, reason="needs root")
not_root = pytest.mark.skipif(os.geteuid() == 0, reason="root can write read-only folders")


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    return generate_paper_data(tmp_path_factory.mktemp("d") / "3x4", 3, 4, seed=2)


# -- write_atomic ---------------------------------------------------------------------
def test_existing_mode_is_kept(tmp_path):
    p = tmp_path / "m.psl"
    p.write_text("old")
    os.chmod(p, 0o664)
    write_atomic(p, "new")
    assert p.read_text() == "new" and stat.S_IMODE(p.stat().st_mode) == 0o664


def test_new_file_gets_the_umask(tmp_path):
    old = os.umask(0o027)
    try:
        write_atomic(tmp_path / "n.psl", "x")
    finally:
        os.umask(old)
    assert stat.S_IMODE((tmp_path / "n.psl").stat().st_mode) == 0o640


def test_symlink_is_written_through(tmp_path):
    target = tmp_path / "real.psl"
    target.write_text("old")
    os.chmod(target, 0o644)
    link = tmp_path / "link.psl"
    link.symlink_to(target)
    write_atomic(link, "new")
    assert link.is_symlink() and target.read_text() == "new"
    assert stat.S_IMODE(target.stat().st_mode) == 0o644


def test_dangling_symlink_creates_its_target(tmp_path):
    link = tmp_path / "link.psl"
    link.symlink_to(tmp_path / "later.psl")
    write_atomic(link, "x")
    assert link.is_symlink() and (tmp_path / "later.psl").read_text() == "x"


def _fifo(tmp_path):
    p = tmp_path / "pipe"
    os.mkfifo(p)
    return p


@pytest.mark.parametrize("make", [
    _fifo,
    lambda t: (t / "null").symlink_to("/dev/null") or t / "null",
    lambda t: (t / "d").mkdir() or t / "d",
    lambda t: ((t / "a").symlink_to(t / "b"), (t / "b").symlink_to(t / "a")) and t / "a",
], ids=["fifo", "link-to-dev-null", "folder", "symlink-loop"])
def test_non_regular_targets_are_refused(tmp_path, make):
    p = make(tmp_path)
    with pytest.raises(ConfigError) as e:
        write_atomic(p, "x")
    assert e.value.diagnostics[0].code == "PSL460"
    assert Path("/dev/null").exists() and stat.S_ISCHR(os.stat("/dev/null").st_mode)


@root_only
def test_device_node_is_not_replaced_even_as_root():
    with pytest.raises(ConfigError):
        write_atomic(Path("/dev/full"), "x")
    assert stat.S_ISCHR(os.stat("/dev/full").st_mode)


def test_missing_folder_and_file_parent_are_refused(tmp_path):
    (tmp_path / "f").write_text("a file")
    for p in (tmp_path / "nope" / "x.psl", tmp_path / "f" / "x.psl"):
        with pytest.raises(ConfigError) as e:
            write_atomic(p, "x")
        assert e.value.diagnostics[0].code == "PSL460"
    assert (tmp_path / "f").read_text() == "a file"


@not_root
def test_read_only_folder_is_a_diagnostic(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    os.chmod(ro, 0o555)
    try:
        with pytest.raises(ConfigError) as e:
            write_atomic(ro / "x.psl", "x")
        assert "permission denied" in e.value.diagnostics[0].message
    finally:
        os.chmod(ro, 0o755)


# -- commands ---------------------------------------------------------------------------
def test_fmt_keeps_mode_and_symlink(tmp_path, capsys):
    real = tmp_path / "real.psl"
    real.write_text("1.0:A(X)>>B(X)^2\n")
    os.chmod(real, 0o664)
    link = tmp_path / "link.psl"
    link.symlink_to(real)
    assert main(["fmt", str(link)]) == 0
    assert link.is_symlink() and real.read_text() == RULE
    assert stat.S_IMODE(real.stat().st_mode) == 0o664


def test_learn_in_place_keeps_the_mode(data, tmp_path, capsys):
    model = tmp_path / "m.psl"
    model.write_text(Path(PAPER).read_text())
    os.chmod(model, 0o664)
    assert main(["learn", str(model), "--data", str(data), "--in-place", "--steps", "2", "-q"]) == 0
    assert stat.S_IMODE(model.stat().st_mode) == 0o664


@pytest.mark.parametrize("opt,value", [("--tolerance", "nan"), ("--time-limit", "nan"),
                                       ("--time-limit", "inf"), ("--tolerance", "-1")])
def test_infer_rejects_unusable_numbers(data, tmp_path, capsys, opt, value):
    assert main(["infer", PAPER, "--data", str(data), "-o", str(tmp_path / "o"), opt, value]) == 2
    err = capsys.readouterr().err
    assert opt in err and "internal error" not in err
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("opt,value", [("--steps", "0"), ("--l2", "-1"), ("--step-size", "-1"),
                                       ("--step-size", "nan"), ("--l2", "inf")])
def test_learn_rejects_unusable_numbers(data, tmp_path, capsys, opt, value):
    assert main(["learn", PAPER, "--data", str(data), "-o", str(tmp_path / "l.psl"), opt, value]) == 2
    err = capsys.readouterr().err
    assert opt in err and "internal error" not in err


def test_infer_into_a_read_only_folder_or_under_a_file(data, tmp_path, capsys):
    f = tmp_path / "file"
    f.write_text("x")
    assert main(["infer", PAPER, "--data", str(data), "-o", str(f / "out"), "-q"]) == 1
    assert "PSL460" in capsys.readouterr().err
    if os.geteuid() != 0:
        ro = tmp_path / "ro"
        ro.mkdir()
        os.chmod(ro, 0o555)
        try:
            assert main(["infer", PAPER, "--data", str(data), "-o", str(ro / "out"), "-q"]) == 1
            assert "permission denied" in capsys.readouterr().err
        finally:
            os.chmod(ro, 0o755)


def test_infer_says_which_folders_it_creates(data, tmp_path, capsys):
    out = tmp_path / "new" / "deeper" / "out"
    assert main(["infer", PAPER, "--data", str(data), "-o", str(out)]) == 0
    assert f"created the folder `{out.parent}`" in capsys.readouterr().err
    assert (out / "summary.json").is_file()


def test_rerun_leaves_only_this_runs_files(data, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["infer", PAPER, "--data", str(data), "-o", str(out), "-q"]) == 0
    (out / "KNOWS.tsv").write_text("a\tb\t1.0\n")  # an earlier model's predicate
    assert main(["infer", PAPER, "--data", str(data), "-o", str(out), "-q"]) == 0
    doc = json.loads((out / "summary.json").read_text())
    assert sorted(os.listdir(out)) == sorted(doc["files"]) == ["ISTYPE.tsv", "summary.json"]
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no staging left


def test_forced_write_into_a_foreign_folder_keeps_the_users_files(data, tmp_path):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "notes.txt").write_text("precious")
    assert main(["infer", PAPER, "--data", str(data), "-o", str(out), "-q", "--force"]) == 0
    assert (out / "notes.txt").read_text() == "precious" and (out / "ISTYPE.tsv").is_file()


def test_output_folder_is_swapped_whole_or_not_at_all(tmp_path):
    out = tmp_path / "out"
    with output_folder(out) as d:
        (d / "A.tsv").write_text("1")
        (d / "summary.json").write_text("{}")
    with pytest.raises(RuntimeError), output_folder(out) as d:
        (d / "B.tsv").write_text("2")
        raise RuntimeError("the run failed")
    assert sorted(os.listdir(out)) == ["A.tsv", "summary.json"]
    assert sorted(os.listdir(tmp_path)) == ["out"]


def test_concurrent_swaps_leave_one_runs_whole_output(tmp_path):
    """Eight writers into one folder, each writing a pair of files that name the run:
    the folder always holds one run's pair, never a mix."""
    out = tmp_path / "out"
    errors: list = []
    mixed: list = []

    def writer(k: int) -> None:
        try:
            for _ in range(10):
                with OutputFolder(out) as d:
                    (d / "ISTYPE.tsv").write_text(str(k))
                    time.sleep(0.001)
                    (d / "summary.json").write_text(str(k))
        except Exception as e:
            errors.append(e)

    def read(fd: int, name: str) -> str:
        f = os.open(name, os.O_RDONLY, dir_fd=fd)
        try:
            return os.read(f, 100).decode()
        finally:
            os.close(f)

    def reader() -> int:
        seen = 0
        for _ in range(300):
            try:  # one folder, opened once: both files come from the same run's folder
                fd = os.open(out, os.O_RDONLY)
            except FileNotFoundError:
                continue  # between the two renames of a swap
            try:
                a, b = read(fd, "ISTYPE.tsv"), read(fd, "summary.json")
                seen += 1
                if a != b:
                    mixed.append((a, b))
            except FileNotFoundError:
                pass
            finally:
                os.close(fd)
        return seen

    threads = [threading.Thread(target=writer, args=(k,)) for k in range(8)]
    for t in threads:
        t.start()
    seen = reader()
    for t in threads:
        t.join()
    assert not errors and not mixed and seen > 0
    assert (out / "ISTYPE.tsv").read_text() == (out / "summary.json").read_text()
    assert sorted(os.listdir(tmp_path)) == ["out"]


# -- Ctrl-C -----------------------------------------------------------------------------------
def test_keyboard_interrupt_exits_130(capsys):
    @click.group()
    def g():
        pass

    @g.command()
    def boom():
        raise KeyboardInterrupt

    assert run_cli(g, ["boom"]) == 130
    assert "interrupted" in capsys.readouterr().err


def _wait_reading_stdin(proc, limit: float = 120.0) -> None:
    """Until the process sits in read(0, ...) (x86-64 syscall 0 on fd 0), or ``limit``."""
    deadline = time.monotonic() + limit
    path = Path(f"/proc/{proc.pid}/syscall")
    while time.monotonic() < deadline:
        try:
            if path.read_text().split()[:2] == ["0", "0x0"]:
                time.sleep(0.2)
                return
        except OSError:
            if not Path("/proc").is_dir():  # pragma: no cover - not Linux
                time.sleep(5)
                return
        time.sleep(0.1)


def test_ctrl_c_in_a_real_process_exits_130():
    # A shell's background job (`.ci/run &`, nohup) starts with SIGINT ignored, and a child
    # inherits that: Python then installs no KeyboardInterrupt handler (rightly). The test
    # gives the process the default disposition an interactive user's process has.
    proc = subprocess.Popen([sys.executable, "-m", "pslc", "fmt", "-"], stdin=subprocess.PIPE,
                            stderr=subprocess.PIPE, stdout=subprocess.PIPE,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    _wait_reading_stdin(proc)  # started (imports done) and blocked reading stdin
    proc.send_signal(signal.SIGINT)
    # stdin stays open until the process has exited: closing it at once (communicate) could
    # give a slow-to-schedule process EOF before the signal, which reads as an empty file
    proc.wait(timeout=60)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 130, err


def test_every_test_named_in_reliability_md_exists():
    import re

    doc = (ROOT / "docs" / "reliability.md").read_text(encoding="utf-8")
    current = None
    missing = []
    for m in re.finditer(r"`(tests/[\w/]+\.py)(?:::(\w+))?`|`::(\w+)`", doc):
        if m.group(1):
            current = ROOT / m.group(1)
            assert current.is_file(), m.group(1)
        name = m.group(2) or m.group(3)
        if name and f"def {name}(" not in current.read_text(encoding="utf-8"):
            missing.append(f"{current.name}::{name}")
    assert not missing


@pytest.mark.parametrize("command", ["compile", "learn", "audit"])
def test_file_outputs_under_a_file_fail_before_any_work(data, tmp_path, capsys, command):
    f = tmp_path / "file"
    f.write_text("x")
    args = {"compile": ["compile", PAPER, "--data", str(data), "--to", "npz", "-o", str(f / "x.npz")],
            "learn": ["learn", PAPER, "--data", str(data), "-o", str(f / "l.psl")],
            "audit": ["audit", PAPER, "--data", str(data), "-o", str(f / "a.txt")]}[command]
    t0 = time.perf_counter()
    assert main(args) == 1
    err = capsys.readouterr().err
    assert "PSL460" in err and "internal error" not in err
    assert f.read_text() == "x"
    assert time.perf_counter() - t0 < 5


def test_two_infer_processes_into_one_folder(tmp_path):
    """Two real runs (different data) into the same -o at once, 4 times: the folder always
    ends as one run's whole output (its ISTYPE.tsv is the answer for its summary's data)."""
    sets = [str(generate_paper_data(tmp_path / f"d{s}", 3, 4, seed=s)) for s in (5, 6)]
    code = "import importlib.util, sys; from pslc.cli import main; sys.exit(main(sys.argv[1:]))"
    answers = {}
    for d in sets:
        ref = tmp_path / f"ref-{Path(d).name}"
        assert main(["infer", PAPER, "--data", d, "-o", str(ref), "-q"]) == 0
        answers[d] = (ref / "ISTYPE.tsv").read_text()
    assert answers[sets[0]] != answers[sets[1]]
    out = tmp_path / "out"
    for _ in range(4):
        procs = [subprocess.Popen([sys.executable, "-c", code, "infer", PAPER, "--data", d, "-o", str(out),
                                   "-q"], stderr=subprocess.PIPE) for d in sets]
        for p in procs:
            _, err = p.communicate(timeout=300)
            assert p.returncode == 0, err
        doc = json.loads((out / "summary.json").read_text())
        assert (out / "ISTYPE.tsv").read_text() == answers[doc["data"]]
        assert sorted(os.listdir(out)) == ["ISTYPE.tsv", "summary.json"]


@pytest.mark.parametrize("args", [["generate", "-n", "1", "-o"], ["experiment", "--quick", "-q", "-o"],
                                  ["example", "-q", "-o"]], ids=["generate", "experiment", "example"])
def test_folder_outputs_under_a_file_fail_before_any_work(tmp_path, capsys, args):
    f = tmp_path / "file"
    f.write_text("x")
    assert main([*args, str(f / "out")]) == 1
    err = capsys.readouterr().err
    assert "PSL460" in err and "internal error" not in err


@pytest.mark.vision
def test_extract_under_a_file_fails_before_any_frame(tmp_path, capsys):
    pytest.importorskip("cv2")
    scenes = tmp_path / "scenes"
    assert main(["generate", "-n", "1", "-o", str(scenes), "-q"]) == 0
    f = tmp_path / "file"
    f.write_text("x")
    assert main(["extract", "--dataset", "generated", str(scenes), "-o", str(f / "out"), "-q"]) == 1
    assert "PSL460" in capsys.readouterr().err


@pytest.mark.vision
def test_a_saved_checkpoint_gets_the_umask_mode(tmp_path):
    pytest.importorskip("torch")
    from pslc.vision.checkpoint import save_checkpoint
    from pslc.vision.erfnet import ERFNet

    old = os.umask(0o022)
    try:
        path = save_checkpoint(tmp_path / "net.pt", ERFNet(3, width=0.25), ["a", "b", "c"], (32, 64))
    finally:
        os.umask(old)
    assert stat.S_IMODE(path.stat().st_mode) == 0o644
