"""Every command output goes through one atomic writer (issue 13, items 11-13, round 2):
``compile``'s exports, the experiment's marker and cache entries, network checkpoints.

``pslc.outputs`` has the one helper (:func:`atomic_file` / :func:`write_atomic`: a
temporary file in the same folder, ``fsync``, the kept or umask mode, symlinks written
through, non-regular targets refused, ``os.replace``), the one lock
(:func:`exclusive_lock`) and the one folder swap (:func:`replace_folder`)."""

from __future__ import annotations

import errno
import os
import re
import stat
from pathlib import Path

import numpy as np
import pytest

from pslc.cli import main
from pslc.data.synthetic import generate_paper_data

ROOT = Path(__file__).resolve().parents[1]
PAPER = str(ROOT / "rules" / "street" / "paper.psl")


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    return generate_paper_data(tmp_path_factory.mktemp("d") / "2x3", 2, 3, seed=1)


def _leftovers(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.startswith("."))


@pytest.mark.parametrize("fmt", ["npz", "json", "cvxpy"])
def test_compile_replaces_through_a_symlink_keeping_the_mode(data, tmp_path, fmt):
    real = tmp_path / "real.out"
    real.write_text("old")
    os.chmod(real, 0o640)
    link = tmp_path / "prog.out"
    link.symlink_to(real.name)
    assert main(["compile", PAPER, "--data", str(data), "--to", fmt, "-o", str(link), "-q", "--force"]) == 0
    assert link.is_symlink() and real.read_bytes() != b"old"
    assert stat.S_IMODE(real.stat().st_mode) == 0o640
    if fmt == "npz":  # exactly the name given: numpy's `.npz` is not appended
        assert int(np.load(real, allow_pickle=False)["n_atoms"]) > 0
        assert not (tmp_path / "real.out.npz").exists() and not (tmp_path / "prog.out.npz").exists()
    if fmt == "cvxpy":
        assert (tmp_path / "prog.npz").is_file()
    assert _leftovers(tmp_path) == []


def test_a_failed_export_leaves_the_old_file(data, tmp_path, monkeypatch, capsys):
    out = tmp_path / "p.npz"
    out.write_bytes(b"the earlier program")

    def full(*a, **k):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(np, "savez_compressed", full)
    assert main(["compile", PAPER, "--data", str(data), "-o", str(out), "-q", "--force"]) == 1
    err = capsys.readouterr().err
    assert "PSL460" in err and "No space left" in err and "internal error" not in err
    assert out.read_bytes() == b"the earlier program" and _leftovers(tmp_path) == []


@pytest.mark.parametrize("make", ["folder", "fifo", "devnull"])
def test_compile_refuses_a_non_regular_output_before_any_work(data, tmp_path, capsys, monkeypatch, make):
    out = tmp_path / "p.npz"
    if make == "folder":
        out.mkdir()
    elif make == "fifo":
        os.mkfifo(out)
    else:
        out.symlink_to("/dev/null")
    import pslc.pipeline

    def no_work(*a, **k):
        raise AssertionError("loaded the inputs before refusing the output")

    monkeypatch.setattr(pslc.pipeline, "load_inputs", no_work)
    assert main(["compile", PAPER, "--data", str(data), "-o", str(out), "-q", "--force"]) == 1
    err = capsys.readouterr().err
    assert "PSL460" in err and "internal error" not in err


def test_the_experiment_marker_is_written_atomically(tmp_path, monkeypatch):
    from pslc import outputs
    from pslc.experiment.integrity import mark_failed

    marker = tmp_path / "experiment.json"
    marker.write_text('{"status": "running"}\n')
    os.chmod(marker, 0o644)
    seen = []
    real = outputs.atomic_file

    def spy(path, **kw):
        seen.append(Path(path).name)
        return real(path, **kw)

    monkeypatch.setattr(outputs, "atomic_file", spy)
    mark_failed(marker, RuntimeError("boom"))
    assert seen == ["experiment.json"] and '"failed"' in marker.read_text()
    assert stat.S_IMODE(marker.stat().st_mode) == 0o644 and _leftovers(tmp_path) == []


def test_the_cache_uses_the_one_lock_and_swap(tmp_path):
    from pslc.experiment import cache as cache_mod

    assert not hasattr(cache_mod, "_locked")
    c = cache_mod.Cache(tmp_path / "cache")
    c.run("s", "k1", lambda f: (f / "a.txt").write_text("1") and 1, lambda f: 0)
    c2 = cache_mod.Cache(tmp_path / "cache", reuse=False)
    c2.run("s", "k1", lambda f: (f / "b.txt").write_text("2") and 2, lambda f: 0)
    entry = tmp_path / "cache" / "s-k1"
    assert sorted(p.name for p in entry.iterdir()) == ["b.txt", "done.json"]  # replaced whole
    assert [p.name for p in (tmp_path / "cache").iterdir() if ".tmp" in p.name or ".old" in p.name] == []


# Files that still write output without pslc.outputs, each with its owner this round; the
# test fails when a new one appears (or when one listed here is fixed: drop it from the list).
KNOWN_RAW_WRITES = {
    "pslc/experiment/figures.py": "camvid (report figures)",
    "pslc/experiment/run.py": "cache entries: written inside the entry's staging folder, swapped in whole",
    "pslc/experiment/psl.py": "inside a cache entry's staging folder",
    "pslc/experiment/config.py": "presets written by `python -m pslc.experiment.config` (developer tool)",
    "pslc/vision/resumable.py": "camvid (training state, own tmp + os.replace)",
    "pslc/vision/predictions.py": "inside a cache entry's staging folder",
    "pslc/stream/run.py": "scale (own tmp + os.replace per batch)",
    "pslc/stream/records.py": "scale (spill records appended inside the run's own state folder; a spill "
                              "not recorded as finished is read again whole)",
    "pslc/scenes/writer.py": "a scene folder being generated (the command's own new folder)",
    "pslc/scenes/frame.py": "a scene folder being generated",
    "pslc/scenes/generator/store.py": "a scene folder being generated",
    "pslc/data/synthetic.py": "generated data (a new folder)",
    "pslc/syntax/grammar.py": "arch (the lark table cache: own mkstemp + os.replace)",
}
RAW = re.compile(r"\.write_text\(|\.write_bytes\(|open\([^)]*['\"][wa]b?['\"]|np\.save\(|savefig\(|torch\.save\(")


def test_no_raw_writes_outside_the_known_list():
    found = set()
    for p in sorted((ROOT / "pslc").rglob("*.py")):
        rel = str(p.relative_to(ROOT))
        if rel == "pslc/outputs.py":
            continue
        text = p.read_text(encoding="utf-8")
        code = "\n".join(line for line in text.splitlines() if not line.lstrip().startswith(("#", '"', "'")))
        hits = [m.group(0) for m in RAW.finditer(code)]
        if rel in ("pslc/vision/checkpoint.py", "pslc/experiment/through_rules.py"):
            # torch.save into pslc.outputs.atomic_file's handle
            hits = [h for h in hits if h != "torch.save("] if "atomic_file(" in text else hits
        if hits:
            found.add(rel)
    assert found - set(KNOWN_RAW_WRITES) == set(), "write through pslc.outputs.write_atomic/atomic_file"
    assert set(KNOWN_RAW_WRITES) - found == set(), "fixed: remove it from KNOWN_RAW_WRITES"
