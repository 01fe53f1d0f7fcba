"""Observed atoms of the paper's rules, as soft truth values in [0, 1].

* ``INTERSECTIONUNDER(o, r|pw|gr, img)``: fraction of road / sidewalk / ground in a
  band under the object's foot columns (those whose lowest pixel is near its bottom). A pedestrian whose legs
  are hidden by a car has the car under it: all three are low (the feature does
  not invent ground it cannot see).
* ``INTERSECTIONBEHIND(o, bckgr, img)``: fraction of building + nature in a ring
  around the object (the part below its bottom row left out).
* ``HASCOLOR(o, white|blue|yellow|red, img)``: fraction of the object's pixels of
  each HSV colour class in the RGB image, saturated: ``min(1, f / f_sat)``.
* ``DISTANCE(o1, o2, img)``: closeness ``k(d)`` of the ground-plane positions of
  the two objects (both orders).

Fractions are taken over non-void pixels of the segmentation, which is the
ground truth for weight learning and the network's prediction for inference.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from pslc.scenes.classes import COLOURS, REGIONS, VOID, group13_id
from pslc.scenes.config import ColourConfig, FeatureConfig
from pslc.scenes.objects import SceneObject
from pslc.scenes.segmentation import Segmentation


@dataclass
class FrameFeatures:
    """The observed atoms of one frame (values in [0, 1])."""

    under: dict[str, dict[str, float]] = field(default_factory=dict)
    behind: dict[str, dict[str, float]] = field(default_factory=dict)
    colour: dict[str, dict[str, float]] = field(default_factory=dict)
    distance: list[tuple[str, str, float]] = field(default_factory=list)
    white_level: float = 255.0


def _lowest_rows(mask: np.ndarray, foot_frac: float) -> tuple[np.ndarray, np.ndarray]:
    """The object's foot columns and their lowest object row.

    Foot columns are those whose lowest pixel lies in the bottom ``foot_frac`` of
    the object: a pedestrian's legs, not the hands beside them (under a hand
    is the background, not the ground it stands on).
    """
    has = mask.any(axis=0)
    low = mask.shape[0] - 1 - np.argmax(mask[::-1, :], axis=0)
    tol = max(1, round(foot_frac * mask.shape[0]))
    cols = np.flatnonzero(has & (low >= mask.shape[0] - 1 - tol))
    return cols, low[cols]


def under_band(obj: SceneObject, shape: tuple[int, int], cfg: FeatureConfig
               ) -> tuple[np.ndarray, np.ndarray]:
    """Pixel coordinates ``(rows, cols)`` of the band under an object."""
    h_img = shape[0]
    b = max(cfg.under_band_min_px, round(cfg.under_band_frac * obj.height))
    if cfg.under_band_max_px is not None:
        b = min(b, cfg.under_band_max_px)
    cols, low = _lowest_rows(obj.mask, cfg.under_foot_frac)
    rows = (obj.y0 + low + 1)[:, None] + np.arange(b)[None, :]
    cc = np.broadcast_to((obj.x0 + cols)[:, None], rows.shape)
    ok = rows < h_img
    return rows[ok], cc[ok]


def ring(obj: SceneObject, shape: tuple[int, int], cfg: FeatureConfig
         ) -> tuple[np.ndarray, np.ndarray]:
    """Pixel coordinates ``(rows, cols)`` of the ring around an object."""
    import cv2

    h_img, w_img = shape
    r = max(cfg.ring_min_px, round(cfg.ring_frac * np.sqrt(obj.area)))
    y0, x0 = max(0, obj.y0 - r), max(0, obj.x0 - r)
    y1 = obj.y1 if cfg.ring_exclude_below else min(h_img, obj.y1 + r)
    x1 = min(w_img, obj.x1 + r)
    pad = np.zeros((obj.y1 + r - (obj.y0 - r), obj.x1 + r - (obj.x0 - r)), np.uint8)
    pad[r:r + obj.height, r:r + (obj.x1 - obj.x0)] = obj.mask
    k = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1))
    grown = cv2.dilate(pad, k)
    ring_m = (grown > 0) & (pad == 0)
    sub = ring_m[y0 - (obj.y0 - r):y1 - (obj.y0 - r), x0 - (obj.x0 - r):x1 - (obj.x0 - r)]
    rr, cc = np.nonzero(sub)
    return rr + y0, cc + x0


def white_level(rgb: np.ndarray) -> float:
    """The frame's white level: 99th percentile of V = max(R, G, B) on a 1/8 grid."""
    v = rgb[::8, ::8].max(axis=2)
    return float(max(np.percentile(v, 99), 1.0))


def _hue_in(h: np.ndarray, ranges: tuple[tuple[int, int], ...]) -> np.ndarray:
    out = np.zeros(h.shape, bool)
    for lo, hi in ranges:
        out |= (h >= lo) & (h <= hi)
    return out


def colour_fractions(hsv: np.ndarray, cfg: ColourConfig, white: float) -> dict[str, float]:
    """Raw fraction of each colour class among (N, 3) OpenCV-HSV pixels."""
    if hsv.shape[0] == 0:
        return {c: 0.0 for c in COLOURS}
    h, s, v = hsv[:, 0], hsv[:, 1], hsv[:, 2]
    chroma = (s >= cfg.chroma_min_s) & (v >= cfg.chroma_min_v)
    wmin = max(cfg.white_min_v, cfg.white_min_v_rel * white)
    n = float(hsv.shape[0])
    return {
        "white": float(((s <= cfg.white_max_s) & (v >= wmin)).sum() / n),
        "blue": float((chroma & _hue_in(h, cfg.blue_hue)).sum() / n),
        "yellow": float((chroma & _hue_in(h, cfg.yellow_hue)).sum() / n),
        "red": float((chroma & _hue_in(h, cfg.red_hue)).sum() / n),
    }


def has_colour(obj: SceneObject, rgb: np.ndarray, cfg: ColourConfig, white: float
               ) -> dict[str, float]:
    """HASCOLOR values of one object: saturated colour fractions of its pixels."""
    import cv2

    crop = np.ascontiguousarray(rgb[obj.y0:obj.y1, obj.x0:obj.x1])
    hsv = cv2.cvtColor(crop, cv2.COLOR_RGB2HSV)[obj.mask]
    frac = colour_fractions(hsv, cfg, white)
    return {c: min(1.0, f / cfg.saturation_fraction) for c, f in frac.items()}


def closeness(d: np.ndarray, cfg: FeatureConfig) -> np.ndarray:
    """The DISTANCE kernel: 1 at d = 0, falling with the distance in metres."""
    s = cfg.distance_scale_m
    if cfg.distance_kernel == "gauss":
        return np.exp(-(d * d) / (2 * s * s))
    return np.exp(-d / s)


def distances(objects: list[SceneObject], cfg: FeatureConfig) -> list[tuple[str, str, float]]:
    """DISTANCE atoms for every ordered pair of objects with known positions."""
    if len(objects) < 2:
        return []
    pos = np.array([o.position for o in objects], np.float64)
    d = np.hypot(pos[:, None, 0] - pos[None, :, 0], pos[:, None, 1] - pos[None, :, 1])
    k = closeness(d, cfg)
    np.fill_diagonal(k, np.nan)
    ii, jj = np.nonzero(np.isfinite(k) & (k >= max(cfg.distance_min, 1e-12)))
    return [(objects[i].id, objects[j].id, float(k[i, j])) for i, j in zip(ii, jj)]


def extract_features(rgb: np.ndarray, objects: list[SceneObject], seg: Segmentation,
                     config: FeatureConfig | None = None) -> FrameFeatures:
    """All observed atoms of one frame.

    Args:
        rgb: uint8 (H, W, 3) RGB image (corrupted, when measuring under corruption).
        objects: Oracle objects whose ``position`` the depth provider has set.
        seg: The segmentation the region features are read from.
        config: Feature parameters.
    """
    cfg = config or FeatureConfig()
    shape = seg.labels.shape
    out = FrameFeatures(white_level=white_level(rgb))
    background = {"bckgr": tuple(group13_id(c) for c in cfg.background)}
    for obj in objects:
        rr, cc = under_band(obj, shape, cfg)
        out.under[obj.id] = seg.fractions(rr, cc, REGIONS)
        rr, cc = ring(obj, shape, cfg)
        out.behind[obj.id] = seg.fractions(rr, cc, background)
        out.colour[obj.id] = has_colour(obj, rgb, cfg.colours, out.white_level)
    out.distance = distances(objects, cfg)
    return out


__all__ = [
    "VOID",
    "FrameFeatures",
    "closeness",
    "colour_fractions",
    "distances",
    "extract_features",
    "has_colour",
    "ring",
    "under_band",
    "white_level",
]


@dataclass
class FrameResult:
    """Objects and observed atoms of one frame."""

    frame_id: str
    objects: list[SceneObject]
    features: FrameFeatures
    shape: tuple[int, int]
    meta: dict = field(default_factory=dict)
