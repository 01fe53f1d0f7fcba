"""Adapters: the real Cityscapes/CamVid frames, generic data sets, and every error case."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scene_helpers import real

from pslc.errors import DataError
from pslc.scenes.adapters import open_source
from pslc.scenes.imageio import write_png


def test_cityscapes_and_camvid_real():
    cs = open_source("cityscapes", real("cityscapes_mmseg"))
    f = cs.load(cs.ids()[0])
    assert f.meta["label_kind"] == "labelIds" and f.intrinsics.width == 256
    assert 6 in f.labels13 and 7 in f.labels13          # people and a sign
    cs_train = open_source("cityscapes", real("cityscapes_mmseg"), ids="trainIds")
    g = cs_train.load(cs.ids()[0])
    same = (f.labels13 != 255) & (g.labels13 != 255)
    assert (f.labels13[same] == g.labels13[same]).mean() > 0.99
    cv = open_source("camvid", real("camvid"))
    assert len(cv.ids()) == 12
    fr = cv.load(cv.ids()[0])
    assert fr.labels13.shape == (360, 480) and fr.meta["intrinsics"] == "estimated"


def _generic(tmp_path, fmt="index", label=None, image=None):
    (tmp_path / "images").mkdir()
    (tmp_path / "labels").mkdir()
    img = np.zeros((40, 60, 3), np.uint8) if image is None else image
    write_png(tmp_path / "images" / "a.png", img)
    if fmt == "index":
        lab = np.zeros((40, 60), np.uint8) if label is None else label
        lab[10:30, 10:20] = 24
        classes = [{"id": 0, "group13": "road"}, {"id": 24, "group13": "pedestrian"}]
    else:
        lab = np.zeros((40, 60, 3), np.uint8) if label is None else label
        lab[10:30, 10:20] = (220, 20, 60)
        classes = [{"colour": "#000000", "group13": 0}, {"colour": [220, 20, 60], "group13": 6}]
    write_png(tmp_path / "labels" / "a.png", lab)
    (tmp_path / "classmap.json").write_text(json.dumps({"format": fmt, "classes": classes}))
    return open_source("generic", tmp_path)


@pytest.mark.parametrize("fmt", ["index", "colour"])
def test_generic_index_and_colour(tmp_path, fmt):
    f = _generic(tmp_path, fmt).load("a")
    assert (f.labels13[10:30, 10:20] == 6).all() and f.labels13[0, 0] == 0


def test_bad_image_names_the_file(tmp_path):
    src = _generic(tmp_path)
    (tmp_path / "images" / "a.png").write_bytes(b"\x89PNG\r\n\x1a\n not really")
    with pytest.raises(DataError) as e:
        src.load("a")
    d = e.value.diagnostics[0]
    assert d.code == "PSL601" and d.path.endswith("a.png") and "cannot decode" in d.message


def test_unknown_colours_are_listed(tmp_path):
    lab = np.zeros((40, 60, 3), np.uint8)
    lab[0:5, 0:7] = (1, 2, 3)
    src = _generic(tmp_path, "colour", label=lab)
    with pytest.raises(DataError) as e:
        src.load("a")
    d = e.value.diagnostics[0]
    assert d.code == "PSL602" and d.path.endswith("labels/a.png")
    assert "#010203 (35 px, first at x=0 y=0)" in d.message


def test_unknown_ids_are_listed(tmp_path):
    lab = np.zeros((40, 60), np.uint8)
    lab[0, 0] = 99
    with pytest.raises(DataError, match=r"does not list: \[99\]") as e:
        _generic(tmp_path, label=lab).load("a")
    assert e.value.diagnostics[0].code == "PSL604"


def test_size_mismatch_names_both_files(tmp_path):
    src = _generic(tmp_path, image=np.zeros((41, 60, 3), np.uint8))
    with pytest.raises(DataError) as e:
        src.load("a")
    d = e.value.diagnostics[0]
    assert d.code == "PSL603" and d.path.endswith("labels/a.png")
    assert "60x40" in d.message and "60x41" in d.message and "images/a.png" in d.message


def test_a2d2_unknown_colour_and_missing_label(tmp_path):
    (tmp_path / "camera").mkdir()
    (tmp_path / "label").mkdir()
    write_png(tmp_path / "camera" / "s_camera_frontcenter_000001.png", np.zeros((30, 40, 3), np.uint8))
    write_png(tmp_path / "camera" / "s_camera_frontcenter_000002.png", np.zeros((30, 40, 3), np.uint8))
    lab = np.zeros((30, 40, 3), np.uint8)
    lab[:] = (255, 0, 255)
    lab[3, 4] = (254, 0, 254)
    write_png(tmp_path / "label" / "s_label_frontcenter_000001.png", lab)
    src = open_source("a2d2", tmp_path, geometry="raw")
    with pytest.raises(DataError) as e:
        src.load("s_camera_frontcenter_000001")
    d = e.value.diagnostics[0]
    assert d.code == "PSL602" and "#fe00fe (1 px, first at x=4 y=3)" in d.message
    assert d.path.endswith("s_label_frontcenter_000001.png")
    with pytest.raises(DataError) as e:
        src.load("s_camera_frontcenter_000002")
    assert e.value.diagnostics[0].code == "PSL605"


def test_nothing_found(tmp_path):
    with pytest.raises(DataError) as e:
        open_source("a2d2", tmp_path)
    assert e.value.diagnostics[0].code == "PSL606"
    with pytest.raises(DataError, match="no scenes.json"):
        open_source("generated", tmp_path)
