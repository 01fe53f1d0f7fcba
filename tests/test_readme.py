"""The README's commands run as written: its table, in order, from a folder that holds the
repository's rule files; and CI runs its test command verbatim."""

from __future__ import annotations

import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")


def _table_commands() -> list[str]:
    table = README[README.index("| you want to | command |"):]
    table = table[:table.index("\n\n")]
    cmds = []
    for row in table.splitlines()[2:]:
        cell = row.rstrip("|").rsplit("|", 1)[-1]
        cmds += [c for c in re.findall(r"`([^`]+)`", cell) if c.startswith("pslc ")]
    return cmds


def _fenced_after(heading: str) -> list[str]:
    part = README[README.index(heading):]
    block = re.search(r"```bash\n(.*?)```", part, re.S)
    return [line for line in block.group(1).splitlines() if line.strip()]


def test_the_table_lists_runnable_commands_only():
    cmds = _table_commands()
    assert len(cmds) >= 14
    for c in cmds:
        assert not re.search(r"\b(FILE|MODEL|DATA|OUT|DIR)\b|…|\.\.\.", c), c


def test_ci_runs_the_readme_test_command_verbatim():
    (test_cmd,) = [line for line in _fenced_after("The tests:")]
    assert "python -m pytest" in test_cmd and "python3 -m venv" in test_cmd
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8")
    assert test_cmd in ci.splitlines()


def test_the_main_job_command_uses_a_fresh_venv():
    (main_cmd,) = _fenced_after("The main job")
    assert main_cmd.startswith("python3 -m venv ") and "pslc experiment" in main_cmd
    assert main_cmd.index("torch==2.13.0") < main_cmd.index('".[vision]"')


def _pslc() -> list[str]:
    script = Path(sys.executable).with_name("pslc")
    return [str(script)] if script.is_file() else [sys.executable, "-m", "pslc"]


@pytest.mark.slow
def test_every_command_of_the_table_runs_as_written(tmp_path):
    shutil.copytree(ROOT / "rules", tmp_path / "rules")
    for cmd in _table_commands():
        argv = shlex.split(cmd)
        r = subprocess.run(_pslc() + argv[1:], cwd=tmp_path, capture_output=True, text=True,
                           timeout=1200)
        out = r.stdout + r.stderr
        assert r.returncode == 0 and "internal error" not in out, f"{cmd}\n{out[-3000:]}"
    assert (tmp_path / "out" / "ISTYPE.tsv").is_file()
    assert (tmp_path / "myrules" / "paper.psl").is_file()
    assert (tmp_path / "fog.png").is_file()
    assert (tmp_path / "runs" / "experiment-quick" / "report.html").is_file()
