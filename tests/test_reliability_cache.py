"""The experiment's cache and marker (issue 13, items 16-17, and a bad
``network.checkpoint`` from item 4): entries written once, atomically, under a lock;
verified by checksum on every read; a damaged entry is recomputed with a note; a
failed run's marker says so."""

from __future__ import annotations

import json
import threading
import time

import numpy as np
import pytest

from pslc.errors import ConfigError
from pslc.experiment.cache import Cache
from pslc.experiment.integrity import mark_failed, user_checkpoint


def _stage(calls: list, value=42):
    def compute(folder):
        calls.append(1)
        (folder / "map.json").write_text(json.dumps({"v": value}))
        np.save(folder / "confusion.npy", np.eye(3))
        return value

    def load(folder):
        v = json.loads((folder / "map.json").read_text())["v"]
        if not isinstance(v, int):
            raise ValueError("wrong shape")
        assert np.load(folder / "confusion.npy").shape == (3, 3)
        return v

    return compute, load


@pytest.mark.parametrize("damage", ["edit-number", "truncate-npy", "garbage-npy", "delete-file",
                                    "extra-file", "garbage-done"])
def test_a_damaged_entry_is_recomputed_with_a_note(tmp_path, damage):
    notes: list[str] = []
    cache = Cache(tmp_path / "c", log=notes.append)
    calls: list = []
    compute, load = _stage(calls)
    assert cache.run("infer-clean", "k", compute, load) == 42
    folder = cache.folder("infer-clean", "k")
    if damage == "edit-number":
        (folder / "map.json").write_text(json.dumps({"v": 41}))
    elif damage == "truncate-npy":
        data = (folder / "confusion.npy").read_bytes()
        (folder / "confusion.npy").write_bytes(data[: len(data) // 2])
    elif damage == "garbage-npy":
        (folder / "confusion.npy").write_bytes(b"\x00garbage" * 10)
    elif damage == "delete-file":
        (folder / "map.json").unlink()
    elif damage == "extra-file":
        (folder / "stray.txt").write_text("?")
    else:
        (folder / "done.json").write_text("{not json")
    assert not cache.has("infer-clean", "k")
    assert cache.run("infer-clean", "k", compute, load) == 42
    assert len(calls) == 2 and len(notes) == 1 and "recomputing" in notes[0]
    assert cache.records[-1].note == notes[0] and "note" in cache.summary()[-1]
    assert cache.has("infer-clean", "k")  # the new entry is intact


def test_an_entry_the_loader_rejects_is_recomputed(tmp_path):
    notes: list[str] = []
    cache = Cache(tmp_path / "c", log=notes.append)
    calls: list = []
    compute, load = _stage(calls, value=7)
    cache.run("weights", "k", compute, load)
    bad_compute, _ = _stage([], value="x")  # a writer that stored a wrong-shaped value
    Cache(tmp_path / "c", reuse=False).run("weights", "k2", bad_compute, load)
    assert cache.run("weights", "k2", compute, load) == 7
    assert "cannot be loaded (ValueError: wrong shape)" in notes[0]


def test_two_runs_sharing_a_cache_compute_an_entry_once(tmp_path):
    calls: list = []

    def slow(folder):
        calls.append(1)
        time.sleep(0.3)
        (folder / "x.json").write_text("1")
        return 1

    def load(folder):
        return int((folder / "x.json").read_text())

    results: list = []
    threads = [threading.Thread(target=lambda: results.append(
        Cache(tmp_path / "c").run("network", "k", slow, load))) for _ in range(3)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert results == [1, 1, 1] and len(calls) == 1


def test_recompute_without_resume_replaces_the_entry_whole(tmp_path):
    calls: list = []
    compute, load = _stage(calls)
    Cache(tmp_path / "c").run("s", "k", compute, load)
    compute2, _ = _stage(calls, value=43)
    assert Cache(tmp_path / "c", reuse=False).run("s", "k", compute2, load) == 43
    assert Cache(tmp_path / "c").run("s", "k", compute, load) == 43 and len(calls) == 2
    assert sorted(p.name for p in (tmp_path / "c").iterdir() if not p.name.startswith(".lock")) == ["s-k"]


def test_interrupted_compute_leaves_nothing(tmp_path):
    cache = Cache(tmp_path / "c")

    def broken(folder):
        (folder / "x.json").write_text("half")
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        cache.run("s", "k", broken, lambda f: None)
    assert not cache.has("s", "k")
    assert [p.name for p in (tmp_path / "c").iterdir()] == [".lock-s-k"]


def test_marker_of_a_failed_or_interrupted_run(tmp_path):
    marker = tmp_path / "experiment.json"
    for err, status in ((RuntimeError("boom"), "failed"), (KeyboardInterrupt(), "interrupted")):
        marker.write_text(json.dumps({"status": "running", "name": "x"}))
        mark_failed(marker, err)
        data = json.loads(marker.read_text())
        assert data["status"] == status and "earlier run" in data["outputs"]
    marker.write_text(json.dumps({"status": "complete"}))
    mark_failed(marker, RuntimeError("later"))
    assert json.loads(marker.read_text())["status"] == "complete"


@pytest.mark.parametrize("content", [None, b"", b"garbage" * 100, b"PK\x03\x04" + bytes(200)])
def test_a_bad_network_checkpoint_is_a_diagnostic(tmp_path, content):
    pytest.importorskip("torch")
    from pslc.vision.checkpoint import load_checkpoint

    path = tmp_path / "net.pt"
    if content is not None:
        path.write_bytes(content)
    with pytest.raises(ConfigError) as e:
        user_checkpoint(path, load_checkpoint)
    d = e.value.diagnostics[0]
    assert d.code == "PSL750" and "network.checkpoint" in d.message and str(path) in d.message
