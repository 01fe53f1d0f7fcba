"""The CamVid adapter: splits, raw labels, errors, the flat-ground camera."""

from __future__ import annotations

import numpy as np
import pytest
from scene_helpers import real

from pslc.errors import DataError
from pslc.scenes.adapters import open_source
from pslc.scenes.adapters.camvid import CAMVID_HORIZON_FRAC, CamVidSource
from pslc.scenes.imageio import write_png


def test_splits_of_the_shared_subset():
    root = real("camvid")
    counts = {s: len(open_source("camvid", root, split=s).ids()) for s in ("train", "val", "test")}
    assert counts == {"train": 7, "val": 1, "test": 4}
    both = CamVidSource(root, split=["val", "test"])
    assert len(both.ids()) == 5 and {both.split_of(i) for i in both.ids()} == {"val", "test"}
    fid = both.ids()[0]
    f = both.load(fid)
    raw = both.load_index(fid)
    # the 11 classes map one to one onto group13 ids, 11 (unlabelled) onto void
    for k in range(11):
        assert (f.labels13[raw == k] == f.labels13[raw == k][0]).all() if (raw == k).any() else True
    assert (f.labels13[raw == 11] == 255).all()
    assert f.meta["split"] == both.split_of(fid)


def test_flat_ground_camera():
    src = CamVidSource(real("camvid"), split="test")
    intr = src.intrinsics((360, 480))
    # the pitch puts the horizon at the estimated row
    horizon = intr.cy - intr.fy * np.tan(intr.pitch)
    assert horizon == pytest.approx(CAMVID_HORIZON_FRAC * 360)
    assert intr.camera_height == src.camera_height


def test_errors(tmp_path):
    with pytest.raises(DataError, match="unknown CamVid split"):
        CamVidSource(tmp_path, split="training")
    (tmp_path / "test").mkdir()
    (tmp_path / "testannot").mkdir()
    with pytest.raises(DataError, match="no CamVid frames of split test"):
        CamVidSource(tmp_path, split="test")
    write_png(tmp_path / "test" / "a.png", np.zeros((8, 8, 3), np.uint8))
    lab = np.zeros((8, 8), np.uint8)
    lab[0, 0] = 12
    write_png(tmp_path / "testannot" / "a.png", lab)
    with pytest.raises(DataError, match=r"outside CamVid's 0..11: \[12\]") as e:
        CamVidSource(tmp_path).load("a")
    assert e.value.diagnostics[0].code == "PSL604"
    with pytest.raises(DataError, match="horizon"):
        CamVidSource(tmp_path, horizon=1.5)
