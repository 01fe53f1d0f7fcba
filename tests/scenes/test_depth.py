"""Depth: flat ground against the A2D2 LiDAR sample, foot points, providers."""

from __future__ import annotations

import numpy as np
import pytest
from scene_helpers import real

from pslc.scenes.adapters.a2d2 import A2D2_CAMERA_HEIGHT_M, A2D2Source
from pslc.scenes.classes import POLE, ROAD, SIDEWALK, TRAFFIC_SIGN
from pslc.scenes.config import DepthConfig
from pslc.scenes.depth import (
    DepthMapDepth,
    FlatGroundDepth,
    find_foot,
    ground_depth_of_rows,
    ground_position,
)
from pslc.scenes.frame import Frame, Intrinsics
from pslc.scenes.lidar import load_a2d2_lidar
from pslc.scenes.objects import find_objects
from pslc.scenes.segmentation import ground_truth

LIDAR = "20180810142822_lidar_frontcenter_000015196.npz"


@pytest.fixture(scope="module")
def lidar_ground():
    pts = load_a2d2_lidar(real("a2d2_lidar", LIDAR))
    src = A2D2Source(real("a2d2"))
    fid = src.ids()[0]
    und = src.intrinsics(fid, (1208, 1920), undistorted=True)
    raw = src.intrinsics(fid, (1208, 1920), undistorted=False)
    sel = (np.abs(pts.points[:, 2] + A2D2_CAMERA_HEIGHT_M) < 0.15) & (pts.depth >= 5) & \
          (pts.depth <= 40)
    return pts, sel, und, raw


def test_flat_ground_agrees_with_lidar(lidar_ground):
    pts, sel, und, _ = lidar_ground
    assert sel.sum() > 1000
    z = ground_depth_of_rows(pts.row[sel], und, A2D2_CAMERA_HEIGHT_M)
    rel = np.abs(z - pts.depth[sel]) / pts.depth[sel]
    assert np.median(rel) < 0.10
    for lo, hi in ((5, 10), (10, 20), (20, 40)):
        band = (pts.depth[sel] >= lo) & (pts.depth[sel] < hi)
        assert np.median(rel[band]) < 0.10, (lo, hi)


def test_flat_ground_through_the_lens_model(lidar_ground):
    pts, sel, _, raw = lidar_ground
    frame = Frame("x", np.zeros((1208, 1920, 3), np.uint8), None, raw)
    u, v, _ = pts.pixels_for(frame)                       # raw (distorted) pixels
    assert np.abs(u - pts.col).max() > 5                  # distortion moved them
    x, z = ground_position(u[sel], v[sel], raw, A2D2_CAMERA_HEIGHT_M)
    rel = np.abs(z - pts.depth[sel]) / pts.depth[sel]
    assert np.median(rel) < 0.10
    lateral = -pts.points[sel, 1]                          # camera y is to the left
    assert np.median(np.abs(x - lateral)) < 0.5


def test_foot_walks_down_the_pole():
    lab = np.full((300, 200), ROAD, np.uint8)
    lab[:, 100:] = SIDEWALK
    lab[50:80, 120:150] = TRAFFIC_SIGN
    lab[80:200, 134:137] = POLE
    obj = find_objects(lab)[0]
    u, v, kind = find_foot(obj, lab, DepthConfig())
    assert kind == "ground" and v == 200 and 134 <= u <= 136


def test_providers_place_objects():
    intr = Intrinsics(500, 500, 320, 240, 640, 480, 1.5, 0.0)
    lab = np.full((480, 640), ROAD, np.uint8)
    lab[:240] = 3
    lab[300:340, 300:310] = 6                             # foot at row 340
    f = Frame("f", np.zeros((480, 640, 3), np.uint8), lab, intr)
    objs = find_objects(lab)
    FlatGroundDepth().locate(f, objs, ground_truth(lab))
    assert objs[0].position[1] == pytest.approx(500 * 1.5 / 100, rel=1e-6)
    f.depth = np.full((480, 640), 9.0, np.float32)
    DepthMapDepth().locate(f, objs, ground_truth(lab))
    assert objs[0].position[1] == pytest.approx(9.0) and objs[0].depth_source == "map"
