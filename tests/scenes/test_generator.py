"""The procedural scenes: determinism, content, geometry, storage."""

from __future__ import annotations

import numpy as np

from pslc.scenes.classes import NAMES, OBJECT_CLASSES, ROAD, SIDEWALK, VOID
from pslc.scenes.depth import ground_position
from pslc.scenes.generator.config import GeneratorConfig
from pslc.scenes.generator.render import generate_scene, generate_scenes
from pslc.scenes.objects import find_objects


def test_deterministic_and_independent_of_count():
    a = generate_scene(7, 3)
    b = generate_scenes(5, seed=7)[3]
    assert a.id == b.id == "g7_00003"
    for x, y in ((a.rgb, b.rgb), (a.labels13, b.labels13), (a.meta["instances"], b.meta["instances"])):
        assert np.array_equal(x, y)
    assert np.array_equal(a.depth, b.depth, equal_nan=True)
    assert not np.array_equal(a.rgb, generate_scene(8, 3).rgb)


def test_classes_and_objects_present(scenes):
    seen = np.zeros(256, bool)
    counts = {c: 0 for c in OBJECT_CLASSES.values()}
    for f in scenes:
        assert f.rgb.shape == (256, 512, 3) and f.rgb.dtype == np.uint8
        assert f.labels13.dtype == np.uint8 and VOID not in f.labels13
        seen[np.unique(f.labels13)] = True
        for o in find_objects(f.labels13):
            counts[o.cls] += 1
    missing = [n for i, n in enumerate(NAMES) if not seen[i] and n != "other_vehicle"
               and n != "other_object"]
    assert missing == []
    assert counts["ped"] >= 12 and counts["tr_sign"] >= 8 and counts["tr_signal"] >= 4


def test_people_stand_mostly_on_walks_and_crossings(scenes):
    from pslc.scenes.pipeline import process_frame

    under = []
    for f in scenes:
        res, _ = process_frame(f)
        under += [res.features.under[o.id] for o in res.objects if o.cls == "ped"]
    pw = np.mean([u["pw"] > 0.5 for u in under])
    road = np.mean([u["r"] > 0.5 for u in under])
    assert pw > 0.35 and road > 0.1 and pw + road <= 1.0


def test_depth_is_flat_ground_geometry(scenes):
    f = scenes[0]
    rows, cols = np.nonzero(np.isin(f.labels13, [ROAD, SIDEWALK]))
    _, z = ground_position(cols.astype(float), rows.astype(float), f.intrinsics,
                           f.intrinsics.camera_height)
    d = f.depth[rows, cols] * (np.cos(f.intrinsics.pitch)
                               - (rows - f.intrinsics.cy) / f.intrinsics.fy * np.sin(f.intrinsics.pitch))
    near = z < 60
    assert np.median(np.abs(z[near] - d[near]) / d[near]) < 1e-3


def test_size_and_config(tmp_path):
    f = generate_scenes(1, seed=0, size=(128, 256))[0]
    assert f.rgb.shape == (128, 256, 3) and f.intrinsics.width == 256
    cfg = GeneratorConfig(pedestrians=(0, 0), signs=(0, 0), crosswalk_prob=0.0, extra_signals=(0, 0))
    g = generate_scene(0, 0, cfg)
    assert find_objects(g.labels13) == []


def test_write_and_read_back(tmp_path, scenes):
    from pslc.scenes.adapters.generated import GeneratedSource
    from pslc.scenes.generator.store import write_scenes

    write_scenes(scenes[:3], tmp_path / "g", seed=3)
    src = GeneratedSource(tmp_path / "g")
    assert src.ids() == [f.id for f in scenes[:3]]
    back = src.load(scenes[1].id)
    assert np.array_equal(back.rgb, scenes[1].rgb)
    assert np.array_equal(back.labels13, scenes[1].labels13)
    assert np.array_equal(back.meta["instances"], scenes[1].meta["instances"])
    ok = np.isfinite(scenes[1].depth) & (scenes[1].depth < 250)
    assert np.nanmax(np.abs(back.depth[ok] - scenes[1].depth[ok])) <= 0.5 / 256 + 1e-6
    assert back.intrinsics == scenes[1].intrinsics
