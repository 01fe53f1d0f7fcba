"""The real A2D2 sample frames (skipped without ../shared): objects, colours, hidden feet."""

from __future__ import annotations

import numpy as np
from scene_helpers import GIVE_WAY_FRAME, OCCLUDED_FRAME

from pslc.scenes.config import ObjectConfig
from pslc.scenes.objects import component_partition, find_objects


def _contains(obj, x, y):
    return obj.x0 <= x < obj.x1 and obj.y0 <= y < obj.y1 and obj.mask[y - obj.y0, x - obj.x0]


def test_labels_are_registered_to_the_undistorted_images(a2d2_frames):
    for f in a2d2_frames.values():
        reg = f.meta["registration"]
        assert f.meta["geometry"] == "undistorted-image"
        assert reg["score_lens_remapped"] > 1.3 * reg["score_as_stored"]
        assert not reg["misregistered"]
        assert f.intrinsics.distortion == () and abs(f.intrinsics.fx - 1687.34) < 0.01


def test_objects_match_the_label_components(a2d2_frames):
    import cv2

    for f in a2d2_frames.values():
        cfg = ObjectConfig()
        objs = find_objects(f.labels13, cfg)
        part = component_partition(f.labels13, objs)
        for cls, gid in (("ped", 6), ("tr_sign", 7), ("tr_signal", 8)):
            mine = [o for o in objs if o.cls == cls]
            owned = [c for o in mine for c in part[o.id]]
            assert len(owned) == len(set(owned))          # no component in two objects
            n, _, stats, _ = cv2.connectedComponentsWithStats(
                (f.labels13 == gid).astype(np.uint8), connectivity=8)
            h, w = f.labels13.shape
            big = {i for i in range(1, n) if stats[i, 4] >= cfg.min_area_frac * h * w}
            assert big <= set(owned)                       # every large component is found
            for o in mine:                                 # an object is whole components
                assert o.area == int(sum(stats[c, 4] for c in part[o.id]))


def test_closing_mends_the_fractured_pedestrian(a2d2_frames):
    lab = a2d2_frames[OCCLUDED_FRAME].labels13
    mended = [o for o in find_objects(lab) if o.cls == "ped" and o.x0 < 610 < o.x1]
    torn = [o for o in find_objects(lab, ObjectConfig(closing_frac=0.0))
            if o.cls == "ped" and o.x0 < 610 < o.x1]
    assert len(mended) == 1 and torn == []           # two blobs, each under the minimum area


def test_give_way_signs_are_red_and_white(a2d2_results):
    res = a2d2_results[GIVE_WAY_FRAME]
    signs = [o for o in res.objects if o.cls == "tr_sign"
             and (_contains(o, 575, 465) or _contains(o, 1534, 505))]
    assert len(signs) == 2
    for o in signs:
        c = res.features.colour[o.id]
        assert c["red"] >= 0.8 and c["white"] >= 0.8, (o.id, c)
        assert c["yellow"] <= 0.2


def test_people_behind_cars_have_no_ground_under_them(a2d2_results):
    res = a2d2_results[OCCLUDED_FRAME]
    peds = [o for o in res.objects if o.cls == "ped"]
    assert len(peds) >= 3
    for o in peds:
        u = res.features.under[o.id]
        assert max(u.values()) <= 0.2, (o.id, o.bbox, u)
        assert o.depth_source.startswith("size-prior")       # the foot is hidden


def test_signals_are_dark_and_stand_against_background(a2d2_results):
    res = a2d2_results[GIVE_WAY_FRAME]
    sig = [o for o in res.objects if o.cls == "tr_signal" and o.area > 1000]
    assert sig
    assert np.median([res.features.under[o.id]["r"] for o in sig]) == 0.0
