"""Frames, camera intrinsics, and the interface every data-set adapter implements."""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np


@dataclass(frozen=True)
class Intrinsics:
    """A pinhole camera over a flat ground, in the pixel frame of the stored image.

    Attributes:
        fx: Focal length in pixels along x.
        fy: Focal length in pixels along y.
        cx: Principal point x (pixels).
        cy: Principal point y (pixels).
        width: Image width the parameters belong to.
        height: Image height the parameters belong to.
        camera_height: Height of the optical centre above the ground (metres), or None.
        pitch: Downward pitch of the optical axis (radians; positive looks down).
        distortion: OpenCV distortion coefficients of the stored image (empty: none).
        rectified: ``(fx, fy, cx, cy)`` of the undistorted pinhole that ``distortion``
            maps to (A2D2's ``CamMatrix``); None means the same as the stored matrix.
    """

    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int
    camera_height: float | None = None
    pitch: float = 0.0
    distortion: tuple[float, ...] = ()
    rectified: tuple[float, float, float, float] | None = None

    def __post_init__(self) -> None:
        if not (self.fx > 0 and self.fy > 0 and self.width > 0 and self.height > 0):
            raise ValueError(f"invalid intrinsics: fx={self.fx} fy={self.fy} "
                             f"size={self.width}x{self.height}")

    @property
    def matrix(self) -> np.ndarray:
        """The 3x3 camera matrix of the stored image."""
        return np.array([[self.fx, 0, self.cx], [0, self.fy, self.cy], [0, 0, 1]], np.float64)

    @property
    def pinhole(self) -> tuple[float, float, float, float]:
        """``(fx, fy, cx, cy)`` of the undistorted pinhole (used by flat-ground depth)."""
        if self.distortion and any(self.distortion):
            return self.rectified or (self.fx, self.fy, self.cx, self.cy)
        return (self.fx, self.fy, self.cx, self.cy)

    @property
    def horizon(self) -> float:
        """Image row of the horizon of a level ground plane (in the pinhole frame)."""
        _, fy, _, cy = self.pinhole
        return cy - fy * float(np.tan(self.pitch))

    def scaled(self, height: int, width: int) -> Intrinsics:
        """The same camera for the image resized to ``height`` x ``width``."""
        kx, ky = width / self.width, height / self.height
        rect = None
        if self.rectified is not None:
            f1, f2, c1, c2 = self.rectified
            rect = (f1 * kx, f2 * ky, c1 * kx, c2 * ky)
        return replace(self, fx=self.fx * kx, fy=self.fy * ky, cx=self.cx * kx,
                       cy=self.cy * ky, width=width, height=height, rectified=rect)

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["distortion"] = list(self.distortion)
        d["rectified"] = list(self.rectified) if self.rectified is not None else None
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Intrinsics:
        keys = {"fx", "fy", "cx", "cy", "width", "height", "camera_height", "pitch",
                "distortion", "rectified"}
        unknown = set(d) - keys
        if unknown:
            raise ValueError(f"unknown intrinsics keys: {', '.join(sorted(unknown))}")
        args = dict(d)
        args["distortion"] = tuple(float(x) for x in d.get("distortion") or ())
        if d.get("rectified") is not None:
            args["rectified"] = tuple(float(x) for x in d["rectified"])
        return cls(**args)

    def write(self, path: str | Path) -> None:
        Path(path).write_text(json.dumps(self.to_dict(), indent=1) + "\n", encoding="utf-8")


@dataclass
class Frame:
    """One labelled camera frame.

    Attributes:
        id: Stable identifier, used as the PSL image constant (file-name safe).
        rgb: uint8 H x W x 3 RGB image.
        labels13: uint8 H x W ground-truth group13 ids, 255 = void (None if unlabelled).
        intrinsics: Camera of this image, or None when unknown (CamVid).
        depth: float32 H x W depth along the optical axis in metres, NaN = unknown.
        meta: Adapter-specific facts: source paths (``paths``), generated
            ground truth (``objects``, ``instances``), registration decisions, ...
    """

    id: str
    rgb: np.ndarray
    labels13: np.ndarray | None
    intrinsics: Intrinsics | None = None
    depth: np.ndarray | None = None
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def shape(self) -> tuple[int, int]:
        return int(self.rgb.shape[0]), int(self.rgb.shape[1])

    @property
    def source(self) -> str:
        """The frame's main file (for messages), or its id."""
        paths = self.meta.get("paths") or {}
        return str(paths.get("image") or self.id)


@runtime_checkable
class SceneSource(Protocol):
    """What every data-set adapter provides.

    Frames are loaded one at a time by id, so that a bad file fails only its
    own frame (``pslc extract --keep-going`` continues with the others).
    """

    name: str

    def ids(self) -> list[str]:
        """The frame ids, in a stable (sorted) order."""
        ...

    def load(self, frame_id: str) -> Frame:
        """Load one frame; raises :class:`pslc.errors.DataError` naming the bad file."""
        ...

    def path_of(self, frame_id: str) -> str:
        """The main file of a frame (for messages before it is loaded)."""
        ...

