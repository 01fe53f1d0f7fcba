"""A2D2 LiDAR point files (``*_lidar_frontcenter_*.npz``).

Each file holds the points of one frame in the camera's frame (x forward,
y left, z up, metres) with their pixel position in the *undistorted* image
(``row = cy - fy z / x``, ``col = cx - fx y / x`` with A2D2's ``CamMatrix``)
and their depth ``x``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pslc.scenes.frame import Frame
from pslc.scenes.imageio import data_error


@dataclass
class LidarPoints:
    """LiDAR points of one frame.

    Attributes:
        col: Pixel column in the undistorted pinhole image.
        row: Pixel row in the undistorted pinhole image.
        depth: Depth along the optical axis (metres).
        points: (N, 3) points in the camera frame (x forward, y left, z up), if stored.
        path: The file they came from.
    """

    col: np.ndarray
    row: np.ndarray
    depth: np.ndarray
    points: np.ndarray | None = None
    path: str = ""

    def pixels_for(self, frame: Frame) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(u, v, depth)`` in the stored image of ``frame`` (distorting if it is raw)."""
        intr = frame.intrinsics
        if intr is None or not (intr.distortion and any(intr.distortion)):
            return self.col, self.row, self.depth
        import cv2

        fx, fy, cx, cy = intr.pinhole
        xn = (self.col - cx) / fx
        yn = (self.row - cy) / fy
        obj = np.stack([xn, yn, np.ones_like(xn)], axis=1).reshape(-1, 1, 3)
        img, _ = cv2.projectPoints(obj, np.zeros(3), np.zeros(3), intr.matrix,
                                   np.array(intr.distortion, np.float64))
        img = img.reshape(-1, 2)
        return img[:, 0], img[:, 1], self.depth


def load_a2d2_lidar(path: str | Path) -> LidarPoints:
    """Read an A2D2 LiDAR ``.npz`` (no pickles).

    Raises:
        DataError: PSL613 if the file is unreadable or lacks ``row``/``col``/``depth``.
    """
    p = Path(path)
    try:
        data = np.load(p, allow_pickle=False)
        keys = set(data.files)
    except Exception as e:  # noqa: BLE001 - OSError, ValueError, BadZipFile
        raise data_error("PSL613", f"cannot read LiDAR file: {e}", p) from None
    missing = {"row", "col"} - keys
    if missing or not ({"depth", "points"} & keys):
        raise data_error("PSL613", "LiDAR file lacks arrays "
                                   f"{sorted(missing | ({'depth'} - keys))}; has {sorted(keys)}", p)
    points = np.asarray(data["points"], np.float64) if "points" in keys else None
    depth = np.asarray(data["depth"], np.float64) if "depth" in keys else points[:, 0]
    return LidarPoints(np.asarray(data["col"], np.float64), np.asarray(data["row"], np.float64),
                       depth, points, str(p))
