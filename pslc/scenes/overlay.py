"""Overlays: the image with every object outlined, labelled and its foot marked."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from pslc.scenes.imageio import write_png

if TYPE_CHECKING:
    from pslc.scenes.pipeline import FrameResult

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
    labels = []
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
        labels.append((obj, col, text))
    placed: list[tuple[int, int, int, int]] = []
    for obj, col, text in labels:
        _draw_label(img, obj, col, text, scale, thick, placed)
    return img


def _overlaps(box, boxes) -> bool:
    x0, y0, x1, y1 = box
    return any(x0 < b[2] and b[0] < x1 and y0 < b[3] and b[1] < y1 for b in boxes)


def _draw_label(img: np.ndarray, obj, col, text: list[str], scale: float, thick: int,
                placed: list[tuple[int, int, int, int]]) -> None:
    """Draw a label block where it overlaps no label drawn before: above the object, else
    below it, else further up or down (with a leader line); the id alone if nowhere fits."""
    import cv2

    h_img, w_img = img.shape[:2]
    font = cv2.FONT_HERSHEY_SIMPLEX
    (_, text_h), base = cv2.getTextSize("Ay", font, scale, thick)
    line_h = text_h + base + 2

    def box_for(lines, top):
        width = max(cv2.getTextSize(t, font, scale, thick)[0][0] for t in lines) + 4
        x0 = int(min(max(0, obj.x0), max(0, w_img - width - 1)))
        return (x0, top, x0 + width, top + line_h * len(lines))

    bottom = int(obj.y1)
    for lines in (text, text[:1]):
        block = line_h * len(lines)
        tops = [obj.y0 - 2 - block, bottom + 2]
        for k in range(1, 12):
            tops += [obj.y0 - 2 - block - k * line_h, bottom + 2 + k * line_h]
        for top in tops:
            if top < 0 or top + block > h_img:
                continue
            box = box_for(lines, top)
            if _overlaps(box, placed):
                continue
            placed.append(box)
            if top not in (obj.y0 - 2 - block, bottom + 2):  # displaced: a leader line
                anchor = (box[0] + 2, box[3] if top < obj.y0 else box[1])
                cv2.line(img, anchor, (int(obj.x0), int(obj.y0 if top < obj.y0 else bottom)),
                         col, 1, cv2.LINE_AA)
            # a dark panel under the text (readable on any background; no fat outline)
            panel = img[box[1]:box[3], box[0]:box[2]]
            panel[:] = (panel.astype(np.float32) * 0.3).astype(np.uint8)
            y = top + text_h + 1
            for line in lines:
                cv2.putText(img, line, (box[0] + 2, y), font, scale, col, thick, cv2.LINE_AA)
                y += line_h
            return


def write_overlay(path: str | Path, rgb: np.ndarray, result: FrameResult,
                  labels13: np.ndarray | None = None) -> None:
    """Render and write an overlay PNG."""
    write_png(path, render_overlay(rgb, result, labels13))
