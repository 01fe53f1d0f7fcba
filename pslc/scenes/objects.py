"""Oracle objects: smoothed connected components of the ground-truth masks.

As in the paper, the objects the rules reason about come from the ground
truth, not from the network: for each of pedestrian, traffic sign and traffic
signal, the class mask is closed (so that a pole or a thin occluder does not
cut one object in two), split into connected components, and components
smaller than the minimum area are dropped. An object's pixels are the
original (unclosed) mask pixels of its component, so that colours are read
from the object only.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from pslc.scenes.classes import OBJECT_CLASSES, PSL_CLASSES
from pslc.scenes.config import ObjectConfig


@dataclass
class SceneObject:
    """One object of a frame.

    Attributes:
        id: Zero-padded id within its frame (``o00``, ``o01``, ...), so that the
            string order that PSL's ``%`` uses is the numeric order.
        cls: PSL class constant: ``ped``, ``tr_sign`` or ``tr_signal``.
        group13: The group13 class id of its mask.
        x0, y0, x1, y1: Bounding box, half-open (``x1``/``y1`` exclusive).
        mask: bool mask of the object's pixels inside the bounding box.
        area: Number of object pixels.
        foot: ``(u, v)`` image point where the object meets the ground (or its
            fallback), set by the depth provider; None until then.
        position: ``(X, Z)`` ground-plane position in metres (lateral, forward);
            NaN where unknown.
        depth_source: How the position was found (``flat``, ``size-prior``, ``map``, ...).
    """

    id: str
    cls: str
    group13: int
    x0: int
    y0: int
    x1: int
    y1: int
    mask: np.ndarray
    area: int
    foot: tuple[float, float] | None = None
    position: tuple[float, float] = (float("nan"), float("nan"))
    depth_source: str = ""
    extra: dict = field(default_factory=dict)

    @property
    def bbox(self) -> tuple[int, int, int, int]:
        """``(x, y, width, height)``."""
        return self.x0, self.y0, self.x1 - self.x0, self.y1 - self.y0

    @property
    def height(self) -> int:
        return self.y1 - self.y0

    def full_mask(self, shape: tuple[int, int]) -> np.ndarray:
        """The object's mask at full image size."""
        m = np.zeros(shape, bool)
        m[self.y0:self.y1, self.x0:self.x1] = self.mask
        return m

    def to_dict(self, image: str) -> dict:
        u, v = self.foot if self.foot is not None else (None, None)
        x, z = self.position
        return {
            "id": self.id, "image": image, "class": self.cls, "group13": self.group13,
            "bbox": list(self.bbox), "pixels": self.area,
            "foot": None if u is None else [round(float(u), 2), round(float(v), 2)],
            "depth": None if not np.isfinite(z) else round(float(z), 3),
            "lateral": None if not np.isfinite(x) else round(float(x), 3),
            "depth_source": self.depth_source,
        }


def id_width(n: int) -> int:
    """Digits of the zero-padded ids for ``n`` objects (at least 2, as the reference)."""
    return max(2, len(str(max(n - 1, 0))))


def _kernel_side(cfg: ObjectConfig, height: int) -> int:
    k = max(cfg.closing_min_px, round(cfg.closing_frac * height))
    return k if k % 2 else k + 1          # odd: a centred kernel keeps closing extensive


def _class_components(mask: np.ndarray, kernel, connectivity: int, min_area: int,
                      pad: int) -> list[tuple[int, int, int, int, np.ndarray, int]]:
    """Components of one class mask: ``(x0, y0, x1, y1, crop mask, area)`` each.

    Works on the mask's bounding region only; areas count original pixels.
    """
    import cv2
    from scipy import ndimage

    rows = np.flatnonzero(mask.any(axis=1))
    if rows.size == 0:
        return []
    cols = np.flatnonzero(mask.any(axis=0))
    h, w = mask.shape
    ry0, ry1 = max(0, rows[0] - pad), min(h, rows[-1] + 1 + pad)
    rx0, rx1 = max(0, cols[0] - pad), min(w, cols[-1] + 1 + pad)
    m = np.ascontiguousarray(mask[ry0:ry1, rx0:rx1])
    closed = cv2.morphologyEx(m, cv2.MORPH_CLOSE, kernel) if kernel is not None else m
    n, cc = cv2.connectedComponents(closed, connectivity=connectivity)
    counts = np.bincount(cc[m > 0], minlength=n)
    slices = ndimage.find_objects(cc)
    out = []
    for i in np.flatnonzero(counts >= min_area):
        if i == 0 or slices[i - 1] is None:
            continue
        sy, sx = slices[i - 1]
        crop = (cc[sy, sx] == i) & (m[sy, sx] > 0)
        rr = np.flatnonzero(crop.any(axis=1))
        kk = np.flatnonzero(crop.any(axis=0))
        sub = np.ascontiguousarray(crop[rr[0]:rr[-1] + 1, kk[0]:kk[-1] + 1])
        y0, x0 = int(ry0 + sy.start + rr[0]), int(rx0 + sx.start + kk[0])
        out.append((x0, y0, x0 + sub.shape[1], y0 + sub.shape[0], sub, int(counts[i])))
    return out


def find_objects(labels13: np.ndarray, config: ObjectConfig | None = None) -> list[SceneObject]:
    """The oracle objects of a ground-truth group13 label image.

    Args:
        labels13: uint8 (H, W) group13 ids (255 void).
        config: Closing, minimum area, connectivity and classes.

    Returns:
        Objects sorted by bounding-box left edge, then top edge, then class, with
        ids ``o00``, ``o01``, ... in that order.
    """
    import cv2

    cfg = config or ObjectConfig()
    h, w = labels13.shape
    min_area = max(cfg.min_area_px, int(np.ceil(cfg.min_area_frac * h * w)))
    k = _kernel_side(cfg, h)
    kernel = cv2.getStructuringElement(cv2.MORPH_RECT, (k, k)) if k > 1 else None
    found: list[tuple[int, int, int, SceneObject]] = []
    gid_of = {v: g for g, v in OBJECT_CLASSES.items()}
    present = np.bincount(labels13[::2, ::2].ravel(), minlength=256) > 0
    for cls in cfg.classes:
        gid = gid_of[cls]
        if not present[gid] and not (labels13 == gid).any():
            continue
        mask = (labels13 == gid).view(np.uint8)
        for x0, y0, x1, y1, sub, area in _class_components(mask, kernel, cfg.connectivity,
                                                           min_area, k):
            obj = SceneObject("", cls, gid, x0, y0, x1, y1, sub, area)
            found.append((x0, y0, PSL_CLASSES.index(cls), obj))
    found.sort(key=lambda t: t[:3])
    width = id_width(len(found))
    objects = [t[3] for t in found]
    for j, obj in enumerate(objects):
        obj.id = f"o{j:0{width}d}"
    return objects


def component_partition(labels13: np.ndarray, objects: list[SceneObject]
                        ) -> dict[str, list[int]]:
    """Which raw (unclosed) label components each object is made of.

    Used by tests and diagnostics: every raw component of an object class lies in
    at most one object, and every object is a union of whole raw components.

    Returns:
        object id -> sorted raw component indices (per class, 8-connected).
    """
    import cv2

    out: dict[str, list[int]] = {}
    gid_of = {v: g for g, v in OBJECT_CLASSES.items()}
    for cls in PSL_CLASSES:
        mask = (labels13 == gid_of[cls]).astype(np.uint8)
        _, cc = cv2.connectedComponents(mask, connectivity=8)
        for obj in objects:
            if obj.cls != cls:
                continue
            ids = cc[obj.y0:obj.y1, obj.x0:obj.x1][obj.mask]
            out[obj.id] = sorted(int(v) for v in np.unique(ids) if v > 0)
    return out
