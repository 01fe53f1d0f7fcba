"""The CamVid adapter: splits, raw labels, errors, the flat-ground camera."""

from __future__ import annotations

import numpy as np
import pytest
from scene_helpers import real

from pslc.errors import DataError
from pslc.scenes.adapters import open_source
from pslc.scenes.adapters.camvid import CAMVID_HORIZON_FRAC, SEQUENCE_CAMERAS, CamVidSource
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
    every = CamVidSource(root, split=["val", "test"], stride=2)
    assert every.ids() == both.ids()[::2]
    with pytest.raises(DataError, match="stride"):
        CamVidSource(root, stride=0)


def test_flat_ground_camera():
    src = CamVidSource(real("camvid"), split="test")
    for fid, (hor, cam) in (("Seq05VD_f02400", (CAMVID_HORIZON_FRAC, 1.70)),
                            ("0001TP_008850", SEQUENCE_CAMERAS["0001TP"])):
        intr = src.load(fid).intrinsics
        # the pitch puts the horizon at the estimated row of the frame's sequence
        assert intr.cy - intr.fy * np.tan(intr.pitch) == pytest.approx(hor * 360)
        assert intr.camera_height == cam
    fixed = CamVidSource(real("camvid"), split="test", horizon=0.5, camera_height=1.3)
    intr = fixed.intrinsics("0001TP_008850", (180, 240))
    assert intr.pitch == pytest.approx(0.0) and intr.camera_height == 1.3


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


def test_ground_line_recovers_a_camera():
    from pslc.scenes.camvid_geometry import fit_ground_line, footed_objects

    # pedestrians 1.7 m tall under a camera 1.4 m high with the horizon at row 80
    raw = np.full((240, 320), 3, np.uint8)
    raw[:80] = 0
    truth = []
    for k, foot in enumerate((120, 150, 180, 210, 230)):
        hpx = round(1.7 * (foot - 80) / 1.4)
        raw[foot - hpx:foot, 20 + 50 * k:30 + 50 * k] = 9
        truth.append(hpx)
    objs = footed_objects("s_1", raw, 9, (3, 4), min_area=10)
    assert sorted(o.height for o in objs) == sorted(truth)
    fit = fit_ground_line(objs)
    assert fit.horizon == pytest.approx(80, abs=1.5)
    assert fit.camera_height(1.7) == pytest.approx(1.4, rel=0.03)
    assert np.allclose(fit.implied_heights(objs, fit.camera_height(1.7)), 1.7, rtol=0.03)
    raw[238:, :] = 9                        # touching the bottom: no visible foot
    assert len(footed_objects("s_1", raw, 9, (3, 4), min_area=10)) == 5
    with pytest.raises(ValueError, match="at least 3"):
        fit_ground_line(objs[:2])
