"""Oracle objects: closing, minimum area, stable zero-padded ids."""

from __future__ import annotations

from scene_helpers import blank_labels

from pslc.scenes.classes import CAR, PEDESTRIAN, POLE, TRAFFIC_SIGN, TRAFFIC_SIGNAL
from pslc.scenes.config import ObjectConfig
from pslc.scenes.objects import component_partition, find_objects, id_width


def test_closing_joins_an_object_cut_by_a_pole():
    lab = blank_labels(400, 400)
    lab[100:160, 50:70] = PEDESTRIAN
    lab[100:160, 70:72] = POLE                       # a 2 px pole in front of the person
    lab[100:160, 72:90] = PEDESTRIAN
    objs = find_objects(lab, ObjectConfig(closing_frac=0.01))
    assert [o.cls for o in objs] == ["ped"]
    assert objs[0].area == 60 * 38                   # original pixels only, not the pole
    assert find_objects(lab, ObjectConfig(closing_frac=0.0)).__len__() == 2


def test_minimum_area_and_classes():
    lab = blank_labels(200, 200)
    lab[10:12, 10:12] = TRAFFIC_SIGN                 # 4 px: noise
    lab[50:70, 50:70] = TRAFFIC_SIGNAL
    lab[100:140, 100:120] = CAR                      # not an object class
    objs = find_objects(lab, ObjectConfig(min_area_px=10))
    assert [(o.cls, o.area) for o in objs] == [("tr_signal", 400)]
    assert objs[0].bbox == (50, 50, 20, 20)


def test_ids_are_zero_padded_in_reading_order():
    lab = blank_labels(100, 1200)
    for k in range(11):
        lab[40:60, 20 + 100 * k:40 + 100 * k] = PEDESTRIAN if k % 2 else TRAFFIC_SIGN
    objs = find_objects(lab)
    assert [o.id for o in objs] == [f"o{k:02d}" for k in range(11)]
    assert [o.x0 for o in objs] == sorted(o.x0 for o in objs)
    assert sorted(o.id for o in objs) == [o.id for o in objs]     # string order = numeric order
    assert id_width(11) == 2 and id_width(100) == 2 and id_width(101) == 3 and id_width(1) == 2


def test_partition_is_union_of_components():
    lab = blank_labels(200, 200)
    lab[20:40, 20:30] = PEDESTRIAN
    lab[20:40, 32:40] = PEDESTRIAN                   # 2 px gap: merged by closing
    lab[100:130, 100:130] = TRAFFIC_SIGN
    objs = find_objects(lab, ObjectConfig(closing_frac=0.02))
    part = component_partition(lab, objs)
    assert sorted(len(v) for v in part.values()) == [1, 2]
