"""A flat-ground camera for data without calibration (CamVid), estimated from object sizes.

On flat ground, an upright object of height ``H`` standing on image row ``v_b`` (its
foot) is ``h_px = H · (v_b − v_h) / h_cam`` pixels tall, whatever the focal length
(it cancels between the distance ``Z = f h_cam / (v_b − v_h)`` and the projection
``f H / Z``; Hoiem, Efros & Hebert 2006). A straight line fitted through the
(foot row, pixel height) pairs of many pedestrians therefore gives the horizon row
``v_h`` (where the line meets height 0) and ``h_cam / H`` (its slope). With an
assumed pedestrian height the camera height follows; the cars, fitted the same way,
check it: their implied height should be that of a car. The focal length (and so the
metric scale of depth) is *not* identifiable this way; the adapter assumes a field of
view.

Only objects whose foot is visible are used: a connected component of the class that
touches no image border and whose bottom-centre pixel sits on road or pavement.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

PEDESTRIAN_HEIGHT_M = 1.70
"""Assumed mean height of an adult pedestrian (standing or walking)."""
CAR_HEIGHT_M = 1.50
"""Typical height of a European passenger car (for the check)."""


@dataclass(frozen=True)
class Footed:
    """One object standing on the ground: its foot row and pixel height (full image)."""

    frame: str
    cls: int
    foot: float
    height: float


@dataclass(frozen=True)
class GroundFit:
    """A fitted flat-ground line ``height = slope · (foot − horizon)``."""

    horizon: float
    slope: float
    n: int
    residual_mad: float

    def camera_height(self, object_height_m: float) -> float:
        return object_height_m / self.slope

    def implied_heights(self, objs: Iterable[Footed], camera_height_m: float) -> np.ndarray:
        """Object heights in metres that this horizon and camera height imply."""
        o = list(objs)
        feet = np.array([x.foot for x in o])
        hs = np.array([x.height for x in o])
        with np.errstate(divide="ignore", invalid="ignore"):
            out = hs * camera_height_m / (feet - self.horizon)
        return out[feet > self.horizon + 1]


def footed_objects(frame_id: str, raw: np.ndarray, cls: int, ground: tuple[int, ...],
                   min_area: int = 120) -> list[Footed]:
    """Objects of raw class ``cls`` with a visible foot on one of the ``ground`` classes."""
    import cv2

    h, w = raw.shape
    n, lab, stats, _ = cv2.connectedComponentsWithStats((raw == cls).astype(np.uint8), 8)
    out = []
    for k in range(1, n):
        x, y, bw, bh, area = (int(v) for v in stats[k])
        if area < min_area or x == 0 or y == 0 or x + bw >= w or y + bh >= h - 1:
            continue
        bottom = y + bh - 1
        cols = np.flatnonzero(lab[bottom] == k)
        below = raw[min(bottom + 2, h - 1), cols]
        if not np.isin(below, ground).mean() >= 0.5:
            continue
        out.append(Footed(frame_id, cls, float(bottom + 1), float(bh)))
    return out


def fit_ground_line(objs: list[Footed], seed: int = 0, pairs: int = 20000) -> GroundFit:
    """Theil–Sen fit of pixel height against foot row (robust to merged groups,
    children, partly hidden feet): the median of pairwise slopes, then the median
    intercept. ``pairs`` random pairs (seeded) stand in for all of them."""
    if len(objs) < 3:
        raise ValueError(f"need at least 3 objects with a visible foot, got {len(objs)}")
    feet = np.array([o.foot for o in objs])
    hs = np.array([o.height for o in objs])
    rng = np.random.default_rng(seed)
    i, j = rng.integers(0, len(objs), (2, pairs))
    keep = np.abs(feet[i] - feet[j]) >= 4
    slopes = (hs[i] - hs[j])[keep] / (feet[i] - feet[j])[keep]
    slope = float(np.median(slopes))
    intercept = float(np.median(hs - slope * feet))
    res = hs - (slope * feet + intercept)
    mad = float(np.median(np.abs(res - np.median(res))))
    return GroundFit(horizon=-intercept / slope, slope=slope, n=len(objs), residual_mad=mad)
