"""The 13 grouped classes, their PSL roles, and the data sets' class tables.

The tables live in ``pslc/scenes/tables/`` (the project's own copy of the facts:
class names, colours, ids and their group). The grouping into 13 classes is a
proposal, because the paper says "13 classes via grouping" without listing
them; ``docs/scenes.md`` records every choice.
"""

from __future__ import annotations

import functools
import json
from importlib import resources

import numpy as np

VOID = 255
"""Label value of void pixels (not trained, not evaluated, not counted in fractions)."""

ROAD, SIDEWALK, GROUND, BUILDING, NATURE, SKY = 0, 1, 2, 3, 4, 5
PEDESTRIAN, TRAFFIC_SIGN, TRAFFIC_SIGNAL, CAR, OTHER_VEHICLE, POLE, OTHER_OBJECT = range(6, 13)

NAMES = ("road", "sidewalk", "ground", "building", "nature", "sky", "pedestrian",
         "traffic_sign", "traffic_signal", "car", "other_vehicle", "pole", "other_object")
NUM_CLASSES = len(NAMES)

OBJECT_CLASSES: dict[int, str] = {PEDESTRIAN: "ped", TRAFFIC_SIGN: "tr_sign",
                                  TRAFFIC_SIGNAL: "tr_signal"}
"""Group13 id -> PSL class constant of the three object types the rules reason about."""

PSL_CLASSES = ("ped", "tr_sign", "tr_signal")
REGIONS: dict[str, tuple[int, ...]] = {"r": (ROAD,), "pw": (SIDEWALK,), "gr": (GROUND,)}
"""PSL region constant of INTERSECTIONUNDER -> the group13 classes it covers."""
BACKGROUND: dict[str, tuple[int, ...]] = {"bckgr": (BUILDING, NATURE)}
"""PSL constant of INTERSECTIONBEHIND -> the group13 classes it covers."""
COLOURS = ("white", "blue", "yellow", "red")


def _table(name: str) -> dict:
    text = resources.files("pslc.scenes").joinpath("tables", name).read_text(encoding="utf-8")
    return json.loads(text)


@functools.cache
def group13() -> dict:
    """The group13 table: ids, names, PSL roles and display colours."""
    return _table("group13.json")


@functools.cache
def palette() -> np.ndarray:
    """A (256, 3) uint8 display palette: group13 colours, black for void and unused ids."""
    pal = np.zeros((256, 3), np.uint8)
    for c in group13()["classes"]:
        pal[c["id"]] = c["color_rgb"]
    return pal


def colour_key(rgb: np.ndarray) -> np.ndarray:
    """Pack an (..., 3) uint8 RGB array into int32 keys ``r << 16 | g << 8 | b``."""
    rgb = np.asarray(rgb)
    return (rgb[..., 0].astype(np.int32) << 16) | (rgb[..., 1].astype(np.int32) << 8) | rgb[..., 2]


def hex_to_rgb(text: str) -> tuple[int, int, int]:
    """``"#rrggbb"`` -> (r, g, b)."""
    t = text.strip().lstrip("#")
    if len(t) != 6:
        raise ValueError(f"not a #rrggbb colour: {text!r}")
    return int(t[0:2], 16), int(t[2:4], 16), int(t[4:6], 16)


@functools.cache
def a2d2_colour_map() -> dict[int, int]:
    """A2D2 colour key -> group13 id (from the project's copy of class_list.json)."""
    return {int(colour_key(np.array(hex_to_rgb(c["hex"])))): int(c["group13"])
            for c in _table("a2d2_classes.json")["classes"]}


@functools.cache
def a2d2_name_map() -> dict[str, int]:
    """A2D2 class name (as in class_list.json) -> group13 id."""
    return {c["name"]: int(c["group13"]) for c in _table("a2d2_classes.json")["classes"]}


def cityscapes_lut(kind: str) -> np.ndarray:
    """A 256-entry LUT from Cityscapes ``labelIds`` or ``trainIds`` to group13.

    Entries that the table does not define are ``-1`` (reported as unknown ids).

    Args:
        kind: ``"labelIds"`` or ``"trainIds"``.
    """
    lut = np.full(256, -1, np.int16)
    for c in _table("cityscapes_labels.json")["classes"]:
        if kind == "labelIds" and c["id"] >= 0:
            lut[c["id"]] = c["group13"]
        elif kind == "trainIds" and 0 <= c["trainId"] < 255:
            lut[c["trainId"]] = c["group13"]
    if kind == "trainIds":
        lut[255] = VOID
    return lut


def camvid_lut() -> np.ndarray:
    """A 256-entry LUT from CamVid 11-class indices (11 = unlabelled) to group13."""
    lut = np.full(256, -1, np.int16)
    for c in _table("camvid11_classes.json")["classes"]:
        lut[c["index"]] = c["group13"]
    return lut


def group13_id(value: int | str) -> int:
    """A group13 id from an id, a group13 name, or ``"void"``.

    Raises:
        ValueError: for an unknown name or an id outside 0..12 and 255.
    """
    if isinstance(value, str):
        key = value.strip().lower()
        if key in ("void", "ignore"):
            return VOID
        if key in NAMES:
            return NAMES.index(key)
        raise ValueError(f"unknown group13 class {value!r} (one of {', '.join(NAMES)}, void)")
    v = int(value)
    if v == VOID or 0 <= v < NUM_CLASSES:
        return v
    raise ValueError(f"group13 id {v} outside 0..12 and 255")


def apply_lut(values: np.ndarray, lut: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Map an index image through a LUT; returns (uint8 group13 image, unknown values)."""
    mapped = lut[values]
    bad = mapped < 0
    unknown = np.unique(values[bad]) if bad.any() else np.zeros(0, values.dtype)
    return np.where(bad, VOID, mapped).astype(np.uint8), unknown
