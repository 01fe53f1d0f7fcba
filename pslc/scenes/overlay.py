"""Overlays: the image with every object outlined, labelled and its foot marked."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from pslc.scenes.imageio import write_png

if TYPE_CHECKING:
    from pslc.scenes.features import FrameResult

CLASS_COLOURS = {"ped": (255, 40, 200), "tr_sign": (0, 230, 255), "tr_signal": (255, 160, 0)}


def render_overlay(rgb: np.ndarray, result: FrameResult, labels13: np.ndarray | None = None,
                   tint: float = 0.0, details: bool = True) -> np.ndarray:
    """An RGB image with the frame's objects drawn on it.

    Args:
        rgb: The measured image.
        result: Objects and features of the frame.
        labels13: Ground truth, blended in when ``tint > 0``.
        tint: Opacity of the group13 colours (0: none).
        details: Write the under/behind/colour values beside each object taller than
            3 % of the image (smaller ones get their id only).
    """
    import cv2

    from pslc.scenes.classes import palette

    img = rgb.copy()
    if labels13 is not None and tint > 0:
        img = cv2.addWeighted(img, 1 - tint, palette()[labels13], tint, 0)
    scale = max(0.4, rgb.shape[0] / 2600)
    thick = max(1, round(rgb.shape[0] / 700))
    for obj in result.objects:
        col = CLASS_COLOURS[obj.cls]
        m = np.pad(obj.mask, 1).astype(np.uint8)
        contours, _ = cv2.findContours(m, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        for c in contours:
            cv2.polylines(img, [c + np.array([obj.x0 - 1, obj.y0 - 1])], True, col, thick)
        if obj.foot is not None:
            cv2.drawMarker(img, (int(obj.foot[0]), int(obj.foot[1])), col, cv2.MARKER_CROSS,
                           max(5, 4 * thick), thick)
        text = [f"{obj.id} {obj.cls}"]
        if details and obj.height >= 0.03 * rgb.shape[0]:
            f = result.features
            u, c = f.under[obj.id], f.colour[obj.id]
            b = f.behind[obj.id]["bckgr"]
            text.append(f"U r{u['r']:.1f} pw{u['pw']:.1f} gr{u['gr']:.1f} B{b:.1f}")
            text.append(f"W{c['white']:.1f} B{c['blue']:.1f} Y{c['yellow']:.1f} R{c['red']:.1f}")
            z = obj.position[1]
            if np.isfinite(z):
                text.append(f"Z {z:.1f} m")
        y = max(10, obj.y0 - 4 - int(14 * scale) * (len(text) - 1))
        for line in text:
            cv2.putText(img, line, (obj.x0, y), cv2.FONT_HERSHEY_SIMPLEX, scale, (0, 0, 0),
                        thick + 2, cv2.LINE_AA)
            cv2.putText(img, line, (obj.x0, y), cv2.FONT_HERSHEY_SIMPLEX, scale, col, thick,
                        cv2.LINE_AA)
            y += int(16 * scale) + 2
    return img


def write_overlay(path: str | Path, rgb: np.ndarray, result: FrameResult,
                  labels13: np.ndarray | None = None) -> None:
    """Render and write an overlay PNG."""
    write_png(path, render_overlay(rgb, result, labels13))
