"""Placing objects on the ground plane: flat-ground geometry, depth maps, LiDAR.

A depth provider sets each object's foot point and its ground-plane position
``(X, Z)`` (lateral and forward, metres). DISTANCE uses the distance between
positions. The interface (:class:`DepthProvider`) admits a learned monocular
model later: anything that can fill ``Frame.depth`` works through
:class:`DepthMapDepth`.

Flat ground (data-vision.md §5): a camera at height ``h`` pitched down by
``theta`` sees the ground point of pixel row ``v`` at forward distance
``Z = h / tan(theta + atan((v - cy) / fy))`` and lateral offset
``X = Z (u - cx) / fx`` (exactly: the ray-plane intersection).
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from pslc.scenes.classes import (
    GROUND,
    NATURE,
    OBJECT_CLASSES,
    OTHER_OBJECT,
    POLE,
    ROAD,
    SIDEWALK,
    TRAFFIC_SIGN,
    TRAFFIC_SIGNAL,
)
from pslc.scenes.config import DepthConfig
from pslc.scenes.frame import Frame, Intrinsics
from pslc.scenes.objects import SceneObject
from pslc.scenes.segmentation import Segmentation

PASS_THROUGH = np.zeros(256, bool)
PASS_THROUGH[[POLE, TRAFFIC_SIGN, TRAFFIC_SIGNAL, OTHER_OBJECT]] = True
"""Classes walked through on the way down from an object to the ground (its pole,
signs and signals on the same pole, the backs of signs)."""
GROUND_SURFACE = np.zeros(256, bool)
GROUND_SURFACE[[ROAD, SIDEWALK, GROUND, NATURE]] = True
"""Classes accepted as the ground under a foot for depth (grass verges included)."""


def to_pinhole(u: np.ndarray, v: np.ndarray, intr: Intrinsics) -> tuple[np.ndarray, np.ndarray]:
    """Pixel coordinates of the stored image -> coordinates in its undistorted pinhole."""
    u = np.asarray(u, np.float64)
    v = np.asarray(v, np.float64)
    if not (intr.distortion and any(intr.distortion)):
        return u, v
    import cv2

    fx, fy, cx, cy = intr.pinhole
    p = np.array([[fx, 0, cx], [0, fy, cy], [0, 0, 1]], np.float64)
    pts = np.stack([u.ravel(), v.ravel()], axis=1).reshape(-1, 1, 2)
    und = cv2.undistortPoints(pts, intr.matrix, np.array(intr.distortion, np.float64), P=p)
    und = und.reshape(-1, 2)
    return und[:, 0].reshape(u.shape), und[:, 1].reshape(v.shape)


def ground_position(u: np.ndarray, v: np.ndarray, intr: Intrinsics, camera_height: float,
                    cfg: DepthConfig | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Flat-ground ``(X, Z)`` of image points (vectorised).

    Points at or above the horizon (within ``horizon_margin_px``) get
    ``Z = max_depth_m``; depths are clamped to ``[min_depth_m, max_depth_m]``.
    """
    cfg = cfg or DepthConfig()
    pu, pv = to_pinhole(u, v, intr)
    fx, fy, cx, cy = intr.pinhole
    dx, dy = (pu - cx) / fx, (pv - cy) / fy
    c, s = np.cos(intr.pitch), np.sin(intr.pitch)
    down = dy * c + s                      # ray's downward component in the level frame
    fwd = -dy * s + c
    margin = cfg.horizon_margin_px / fy
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(down > margin, camera_height / down, np.nan)
    z, x = t * fwd, t * dx
    far = ~np.isfinite(z)
    z = np.where(far, cfg.max_depth_m, z)
    x = np.where(far, dx / np.maximum(fwd, 1e-9) * cfg.max_depth_m, x)
    zc = np.clip(z, cfg.min_depth_m, cfg.max_depth_m)
    x, z = x * zc / z, zc
    return x, z


def ground_depth_of_rows(v: np.ndarray, intr: Intrinsics, camera_height: float,
                         cfg: DepthConfig | None = None) -> np.ndarray:
    """Flat-ground forward distance of pinhole rows ``v`` (no undistortion)."""
    cfg = cfg or DepthConfig()
    _, fy, _, cy = intr.pinhole
    dy = (np.asarray(v, np.float64) - cy) / fy
    ang = intr.pitch + np.arctan(dy)
    with np.errstate(divide="ignore"):
        z = np.where(ang > cfg.horizon_margin_px / fy, camera_height / np.tan(ang), np.inf)
    return np.clip(z, cfg.min_depth_m, cfg.max_depth_m)


def find_foot(obj: SceneObject, labels: np.ndarray, cfg: DepthConfig,
              horizon: float | None = None) -> tuple[float, float, str]:
    """Where an object meets the ground: ``(u, v, kind)``.

    Walks down from the middle of the object's lowest pixels, following pole,
    sign and signal pixels in a narrow window, to the first pixel of another
    class. Road, sidewalk or ground there is the foot (``kind = "ground"``);
    nature (a grass verge) counts too when it lies below the horizon. Any other
    class (a car in front of a pedestrian's legs, a wall) makes the foot
    ``"hidden"``; at the image's bottom edge it is ``"edge"``. For hidden and
    edge feet ``v`` is the object's lowest row.
    """
    h_img, w_img = labels.shape
    m = obj.mask
    hh = m.shape[0]
    low = hh - 1 - np.argmax(m[::-1, :], axis=0)          # lowest object row per column
    tol = max(1, int(0.05 * hh))
    cols = np.flatnonzero(m.any(axis=0) & (low >= hh - 1 - tol))
    u = int(obj.x0 + cols[len(cols) // 2])
    v0 = obj.y1                                           # first row below the object
    bottom = float(obj.y1 - 1)
    if v0 >= h_img:
        return float(u), bottom, "edge"
    steps = max(3, int(cfg.pole_walk_factor * obj.height))
    half = max(1, (obj.x1 - obj.x0) // 8)
    xa, xb = max(0, u - half), min(w_img, u + half + 1)
    strip = labels[v0:min(h_img, v0 + steps), xa:xb]
    passing = PASS_THROUGH[strip]
    stop = np.flatnonzero(~passing.any(axis=1))
    if stop.size == 0:
        return float(u), bottom, "edge" if v0 + steps >= h_img else "hidden"
    r = int(stop[0])
    uc = u
    if r > 0:                                             # follow the pole's last pixels
        last = np.flatnonzero(passing[r - 1])
        uc = xa + int(last[len(last) // 2])
    cls = int(labels[v0 + r, uc])
    if GROUND_SURFACE[cls] and (cls != NATURE or horizon is None
                                or v0 + r > horizon + cfg.horizon_margin_px):
        return float(uc), float(v0 + r), "ground"
    return float(u), bottom, "hidden"


def segmented_class(obj: SceneObject, labels: np.ndarray) -> str:
    """The object type that the segmentation gives most of the object's pixels."""
    lab = labels[obj.y0:obj.y1, obj.x0:obj.x1][obj.mask]
    counts = np.bincount(lab, minlength=256)
    gids = list(OBJECT_CLASSES)
    best = gids[int(np.argmax(counts[gids]))]
    return OBJECT_CLASSES[best] if counts[best] > 0 else "other"


class DepthProvider(Protocol):
    """Sets ``foot``, ``position`` and ``depth_source`` of every object of a frame."""

    name: str

    def locate(self, frame: Frame, objects: list[SceneObject], seg: Segmentation) -> None:
        ...


def _camera_height(frame: Frame, cfg: DepthConfig) -> float:
    intr = frame.intrinsics
    return float(intr.camera_height) if intr and intr.camera_height else cfg.camera_height_m


class FlatGroundDepth:
    """Foot points on a flat ground (the default; needs intrinsics)."""

    name = "flat"

    def __init__(self, config: DepthConfig | None = None):
        self.cfg = config or DepthConfig()

    def locate(self, frame: Frame, objects: list[SceneObject], seg: Segmentation) -> None:
        intr = frame.intrinsics
        if intr is None:
            for obj in objects:
                obj.foot = find_foot(obj, seg.labels, self.cfg)[:2]
                obj.position, obj.depth_source = (np.nan, np.nan), "none"
            return
        h = _camera_height(frame, self.cfg)
        for obj in objects:
            u, v, kind = find_foot(obj, seg.labels, self.cfg, intr.horizon)
            obj.foot = (u, v)
            if kind == "ground":
                x, z = ground_position(np.array([u]), np.array([v]), intr, h, self.cfg)
                obj.position, obj.depth_source = (float(x[0]), float(z[0])), "flat"
            else:
                self._size_prior(obj, seg, intr, u, kind)

    def _size_prior(self, obj: SceneObject, seg: Segmentation, intr: Intrinsics, u: float,
                    kind: str) -> None:
        cls = segmented_class(obj, seg.labels)
        real = self.cfg.size_prior_m.get(cls, self.cfg.size_prior_m.get("other", 1.0))
        fx, fy, cx, _ = intr.pinhole
        pu, _ = to_pinhole(np.array([u]), np.array([obj.y1 - 1.0]), intr)
        z = float(np.clip(fy * real / max(obj.height, 1), self.cfg.min_depth_m,
                          self.cfg.max_depth_m))
        obj.position = (float((pu[0] - cx) / fx * z), z)
        obj.depth_source = f"size-prior ({kind} foot)"


class DepthMapDepth:
    """Median depth of each object's pixels in ``frame.depth`` (generated, stereo, learned)."""

    name = "map"

    def __init__(self, config: DepthConfig | None = None):
        self.cfg = config or DepthConfig()
        self.fallback = FlatGroundDepth(self.cfg)

    def locate(self, frame: Frame, objects: list[SceneObject], seg: Segmentation) -> None:
        if frame.depth is None or frame.intrinsics is None:
            self.fallback.locate(frame, objects, seg)
            return
        for obj in objects:
            d = frame.depth[obj.y0:obj.y1, obj.x0:obj.x1][obj.mask]
            d = d[np.isfinite(d) & (d > 0)]
            self._place(frame, obj, seg, d, "map")

    def _place(self, frame: Frame, obj: SceneObject, seg: Segmentation, d: np.ndarray,
               source: str) -> None:
        horizon = frame.intrinsics.horizon if frame.intrinsics is not None else None
        u, v, _ = find_foot(obj, seg.labels, self.cfg, horizon)
        obj.foot = (u, v)
        if d.size == 0:
            self.fallback.locate(frame, [obj], seg)
            return
        intr = frame.intrinsics
        z_cam = float(np.median(d))
        ys, xs = np.nonzero(obj.mask)
        pu, pv = to_pinhole(np.array([obj.x0 + xs.mean()]), np.array([obj.y0 + ys.mean()]), intr)
        fx, fy, cx, cy = intr.pinhole
        dx, dy = (pu[0] - cx) / fx, (pv[0] - cy) / fy
        z = z_cam * (np.cos(intr.pitch) - dy * np.sin(intr.pitch))
        z = float(np.clip(z, self.cfg.min_depth_m, self.cfg.max_depth_m))
        obj.position, obj.depth_source = (float(dx * z_cam), z), source


class LidarDepth(DepthMapDepth):
    """Median depth of the LiDAR points that fall on each object (``frame.meta['lidar']``)."""

    name = "lidar"

    def locate(self, frame: Frame, objects: list[SceneObject], seg: Segmentation) -> None:
        pts = frame.meta.get("lidar")
        if pts is None or frame.intrinsics is None:
            self.fallback.locate(frame, objects, seg)
            return
        import cv2

        u, v, depth = pts.pixels_for(frame)
        k = self.cfg.lidar_dilate_px
        kernel = np.ones((2 * k + 1, 2 * k + 1), np.uint8) if k else None
        for obj in objects:
            x0, y0 = obj.x0 - k, obj.y0 - k
            m = np.pad(obj.mask, k).astype(np.uint8)
            if kernel is not None:
                m = cv2.dilate(m, kernel)
            iu, iv = np.round(u).astype(int) - x0, np.round(v).astype(int) - y0
            ok = (iu >= 0) & (iv >= 0) & (iu < m.shape[1]) & (iv < m.shape[0])
            sel = np.zeros_like(ok)
            sel[ok] = m[iv[ok], iu[ok]] > 0
            self._place(frame, obj, seg, depth[sel], "lidar")


def make_depth_provider(frame: Frame, cfg: DepthConfig) -> DepthProvider:
    """The provider that ``cfg.method`` asks for (``auto`` decides per frame)."""
    method = cfg.method
    if method == "auto":
        if frame.depth is not None:
            method = "map"
        elif frame.meta.get("lidar") is not None:
            method = "lidar"
        else:
            method = "flat"
    return {"flat": FlatGroundDepth, "map": DepthMapDepth, "lidar": LidarDepth}[method](cfg)
