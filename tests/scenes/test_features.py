"""Observed atoms on hand-made scenes: under, behind, colour, distance."""

from __future__ import annotations

import numpy as np
import pytest

from pslc.scenes.classes import BUILDING, CAR, NATURE, PEDESTRIAN, ROAD, SIDEWALK, SKY, TRAFFIC_SIGN
from pslc.scenes.config import FeatureConfig
from pslc.scenes.features import closeness, distances, extract_features
from pslc.scenes.objects import find_objects
from pslc.scenes.segmentation import Segmentation, ground_truth


def scene():
    lab = np.full((200, 300), BUILDING, np.uint8)
    lab[150:, :] = SIDEWALK
    lab[150:, 200:] = ROAD
    lab[100:150, 40:60] = PEDESTRIAN                 # stands on the sidewalk
    lab[100:140, 220:240] = PEDESTRIAN               # legs hidden by a car
    lab[140:200, 200:280] = CAR
    lab[20:50, 120:150] = TRAFFIC_SIGN               # in front of the sky
    lab[:60, 100:170] = np.where(lab[:60, 100:170] == TRAFFIC_SIGN, TRAFFIC_SIGN, SKY)
    rgb = np.full(lab.shape + (3,), 128, np.uint8)
    rgb[20:50, 120:150] = (230, 230, 230)            # white face ...
    rgb[20:28, 120:150] = (210, 20, 30)              # ... with a red band
    return lab, rgb


def test_under_behind_and_colour():
    lab, rgb = scene()
    objs = find_objects(lab)
    f = extract_features(rgb, objs, ground_truth(lab))
    by = {(o.cls, o.x0): o.id for o in objs}
    walker, hidden, sign = by[("ped", 40)], by[("ped", 220)], by[("tr_sign", 120)]
    assert f.under[walker]["pw"] == 1.0 and f.under[walker]["r"] == 0.0
    assert max(f.under[hidden].values()) == 0.0      # car under it: no ground is invented
    assert f.behind[walker]["bckgr"] > 0.9           # building around it
    assert f.behind[sign]["bckgr"] < 0.2             # sky around it
    assert f.colour[sign]["red"] == 1.0 and f.colour[sign]["white"] == 1.0
    assert f.colour[sign]["blue"] == 0.0 and f.colour[sign]["yellow"] == 0.0


def test_probabilities_give_soft_fractions():
    lab, rgb = scene()
    probs = np.zeros(lab.shape + (13,), np.float32)
    probs[..., ROAD] = 0.25
    probs[..., SIDEWALK] = 0.75
    seg = Segmentation(lab, probs, "pred")
    objs = find_objects(lab)
    f = extract_features(rgb, objs, seg)
    walker = next(o.id for o in objs if o.x0 == 40)
    assert f.under[walker]["pw"] == pytest.approx(0.75)
    assert f.under[walker]["r"] == pytest.approx(0.25)


def test_void_is_not_counted_and_image_edge_gives_zero():
    lab = np.full((100, 100), 255, np.uint8)
    lab[40:100, 40:60] = PEDESTRIAN                  # touches the bottom edge
    lab[10:30, 10:20] = PEDESTRIAN
    lab[10:30, 20:26] = NATURE
    objs = find_objects(lab)
    f = extract_features(np.zeros((100, 100, 3), np.uint8), objs, ground_truth(lab))
    edge = next(o.id for o in objs if o.x0 == 40)
    top = next(o.id for o in objs if o.x0 == 10)
    assert max(f.under[edge].values()) == 0.0
    assert f.behind[top]["bckgr"] == 1.0             # void ring pixels are left out


def test_distance_kernel_and_both_orders():
    cfg = FeatureConfig()
    assert closeness(np.array([0.0]), cfg)[0] == 1.0
    assert closeness(np.array([5.0]), cfg)[0] == pytest.approx(np.exp(-1))
    lab = np.full((50, 200), ROAD, np.uint8)
    lab[10:20, 10:14] = PEDESTRIAN
    lab[10:20, 100:104] = PEDESTRIAN
    objs = find_objects(lab)
    objs[0].position, objs[1].position = (0.0, 10.0), (3.0, 14.0)
    d = distances(objs, cfg)
    assert {(a, b) for a, b, _ in d} == {("o00", "o01"), ("o01", "o00")}
    assert all(v == pytest.approx(np.exp(-1.0)) for _, _, v in d)
    objs[1].position = (float("nan"), float("nan"))
    assert distances(objs, cfg) == []
