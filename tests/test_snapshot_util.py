"""tests/snapshot_util.py: a missing snapshot fails in CI and is written elsewhere."""

import pytest

import snapshot_util


@pytest.fixture
def snapshots(tmp_path, monkeypatch):
    monkeypatch.setattr(snapshot_util, "SNAPSHOTS", tmp_path)
    monkeypatch.delenv("PSLC_UPDATE_SNAPSHOTS", raising=False)
    return tmp_path


@pytest.mark.parametrize("value", ["true", "1", "yes"])
def test_a_missing_snapshot_fails_in_ci(snapshots, monkeypatch, value):
    monkeypatch.setenv("CI", value)
    with pytest.raises(AssertionError, match="missing"):
        snapshot_util.assert_snapshot("new.txt", "text")
    assert not (snapshots / "new.txt").exists()


@pytest.mark.parametrize("value", [None, "", "false", "0"])
def test_a_missing_snapshot_is_written_outside_ci(snapshots, monkeypatch, value):
    if value is None:
        monkeypatch.delenv("CI", raising=False)
    else:
        monkeypatch.setenv("CI", value)
    snapshot_util.assert_snapshot("new.txt", "text")
    assert (snapshots / "new.txt").read_text() == "text\n"
    with pytest.raises(AssertionError, match="differs"):
        snapshot_util.assert_snapshot("new.txt", "other")


def test_an_update_writes_even_in_ci(snapshots, monkeypatch):
    monkeypatch.setenv("CI", "true")
    monkeypatch.setenv("PSLC_UPDATE_SNAPSHOTS", "1")
    snapshot_util.assert_snapshot("new.txt", "text")
    assert (snapshots / "new.txt").is_file()
