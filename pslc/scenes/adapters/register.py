"""Checking that a label lines up with its image, and lens remapping of labels.

The A2D2 sample frames in ``shared/data/real/a2d2`` pair *undistorted* camera
images (A2D2's ``CamMatrix``) with labels drawn in the *raw* lens geometry
(``CamMatrixOriginal`` + distortion): signs sit 20-30 px off their masks near
the image edges. Remapping the label through the lens model aligns them to
about 2 px. :func:`alignment_score` measures how well label boundaries fall on
image edges, so the adapter can pick the geometry that fits each frame.
"""

from __future__ import annotations

import numpy as np

from pslc.scenes.classes import VOID


def gradient_magnitude(rgb: np.ndarray, step: int = 2) -> np.ndarray:
    """Smoothed grey-level gradient magnitude on a ``step`` grid."""
    import cv2

    g = cv2.cvtColor(np.ascontiguousarray(rgb[::step, ::step]), cv2.COLOR_RGB2GRAY)
    g = cv2.GaussianBlur(g.astype(np.float32), (5, 5), 1.0)
    return cv2.magnitude(cv2.Sobel(g, cv2.CV_32F, 1, 0), cv2.Sobel(g, cv2.CV_32F, 0, 1))


def boundaries(labels: np.ndarray) -> np.ndarray:
    """Pixels where the label changes to its right or below (void excluded)."""
    e = np.zeros(labels.shape, bool)
    e[:, :-1] |= labels[:, 1:] != labels[:, :-1]
    e[:-1, :] |= labels[1:, :] != labels[:-1, :]
    e &= labels != VOID
    return e


def alignment_score(grad: np.ndarray, labels: np.ndarray, step: int = 2) -> float:
    """Mean image gradient on the label's boundaries (higher = better aligned)."""
    e = boundaries(labels[::step, ::step])
    return float(grad[e].mean()) if e.any() else 0.0


def lens_remap(labels: np.ndarray, raw_matrix: np.ndarray, distortion: np.ndarray,
               rect_matrix: np.ndarray) -> np.ndarray:
    """Move a label from the raw (distorted) geometry to the undistorted one.

    Nearest-neighbour sampling keeps class ids exact; pixels that fall outside
    the raw image become void.
    """
    import cv2

    h, w = labels.shape
    m1, m2 = cv2.initUndistortRectifyMap(raw_matrix, distortion, None, rect_matrix, (w, h),
                                         cv2.CV_16SC2)
    return cv2.remap(labels, m1, m2, cv2.INTER_NEAREST, borderMode=cv2.BORDER_CONSTANT,
                     borderValue=VOID)


def shift_gain(grad: np.ndarray, labels: np.ndarray, shift_fracs: tuple[float, ...] = (0.02, 0.045),
               step: int = 2) -> float:
    """Best score of the label shifted by +-``shift_fracs`` of the width, over its own score.

    A well registered label scores highest where it is (ratio < 1); a label that
    belongs to a neighbouring moment of the drive scores higher shifted.
    """
    base = alignment_score(grad, labels, step)
    best = 0.0
    for frac in shift_fracs:
        s = max(1, round(frac * labels.shape[1]))
        for dy, dx in ((0, s), (0, -s), (s, 0), (-s, 0), (s, s), (-s, -s), (s, -s), (-s, s)):
            moved = np.roll(labels, (dy, dx), axis=(0, 1))
            best = max(best, alignment_score(grad, moved, step))
    return best / base if base > 0 else float("inf")
