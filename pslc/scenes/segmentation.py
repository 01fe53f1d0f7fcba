"""The segmentation that features are measured on: ground truth or a prediction.

A :class:`Segmentation` holds hard group13 labels and, optionally, per-pixel
class probabilities. Features use the probabilities when present (a soft
fraction is the mean probability mass of the classes), otherwise the labels.

Prediction folder layout (``pslc extract --segmentation DIR``), per frame id:

* ``DIR/<id>.png``: uint8 group13 label map (255 void), or
* ``DIR/<id>.npy``: float probabilities (H, W, 13) or (13, H, W), or integer labels (H, W), or
* ``DIR/<id>.npz``: with an array ``probs`` (as above) or ``labels``.

Predictions of another size than the frame are resized to it (nearest for
labels, bilinear for probabilities).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pslc.scenes.classes import NUM_CLASSES, VOID
from pslc.scenes.imageio import data_error, read_index


@dataclass
class Segmentation:
    """Group13 labels (uint8 H x W, 255 void) and optional probabilities (H x W x 13)."""

    labels: np.ndarray
    probs: np.ndarray | None = None
    source: str = "gt"

    def fraction(self, rows: np.ndarray, cols: np.ndarray, classes: tuple[int, ...]) -> float:
        """Soft fraction of the pixels ``(rows, cols)`` that belong to ``classes``.

        Void pixels are left out of the denominator; an empty set gives 0.
        """
        if rows.size == 0:
            return 0.0
        lab = self.labels[rows, cols]
        valid = lab != VOID
        n = int(valid.sum())
        if n == 0:
            return 0.0
        if self.probs is not None:
            p = self.probs[rows[valid], cols[valid]][:, list(classes)].sum(axis=1)
            return float(np.clip(p.mean(), 0.0, 1.0))
        return float(np.isin(lab[valid], classes).sum() / n)

    def fractions(self, rows: np.ndarray, cols: np.ndarray,
                  groups: dict[str, tuple[int, ...]]) -> dict[str, float]:
        """:meth:`fraction` for several class groups at once."""
        if rows.size == 0:
            return {k: 0.0 for k in groups}
        lab = self.labels[rows, cols]
        valid = lab != VOID
        n = int(valid.sum())
        if n == 0:
            return {k: 0.0 for k in groups}
        if self.probs is not None:
            p = self.probs[rows[valid], cols[valid]]
            return {k: float(np.clip(p[:, list(c)].sum(axis=1).mean(), 0, 1))
                    for k, c in groups.items()}
        counts = np.bincount(lab[valid], minlength=256)
        return {k: float(counts[list(c)].sum() / n) for k, c in groups.items()}


def ground_truth(labels13: np.ndarray) -> Segmentation:
    return Segmentation(labels13, None, "gt")


def _resize(arr: np.ndarray, shape: tuple[int, int], nearest: bool) -> np.ndarray:
    import cv2

    interp = cv2.INTER_NEAREST if nearest else cv2.INTER_LINEAR
    if arr.ndim == 2:
        return cv2.resize(arr, (shape[1], shape[0]), interpolation=interp)
    chans = [cv2.resize(np.ascontiguousarray(arr[:, :, c]), (shape[1], shape[0]),
                        interpolation=interp) for c in range(arr.shape[2])]
    return np.stack(chans, axis=2)


def from_probs(probs: np.ndarray, path: str, shape: tuple[int, int]) -> Segmentation:
    """A segmentation from (H, W, 13) or (13, H, W) probabilities."""
    p = np.asarray(probs, np.float32)
    if p.ndim != 3 or NUM_CLASSES not in (p.shape[0], p.shape[2]):
        raise data_error("PSL611", f"prediction has shape {p.shape}; expected (H, W, 13) or "
                                   "(13, H, W) probabilities", path)
    if p.shape[2] != NUM_CLASSES:
        p = np.moveaxis(p, 0, 2)
    if p.shape[:2] != shape:
        p = _resize(p, shape, nearest=False)
    p = np.clip(p, 0, None)
    s = p.sum(axis=2, keepdims=True)
    p = np.divide(p, s, out=np.full_like(p, 1.0 / NUM_CLASSES), where=s > 0)
    return Segmentation(p.argmax(axis=2).astype(np.uint8), p, path)


def from_labels(labels: np.ndarray, path: str, shape: tuple[int, int]) -> Segmentation:
    lab = np.asarray(labels)
    if lab.ndim != 2:
        raise data_error("PSL611", f"prediction labels have shape {lab.shape}; expected (H, W)",
                         path)
    bad = (lab != VOID) & ((lab < 0) | (lab >= NUM_CLASSES))
    if bad.any():
        vals = sorted(int(v) for v in np.unique(lab[bad]))[:8]
        raise data_error("PSL604", f"prediction holds ids outside 0..12 and 255: {vals}", path)
    lab = lab.astype(np.uint8)
    if lab.shape != shape:
        lab = _resize(lab, shape, nearest=True)
    return Segmentation(lab, None, path)


def load_prediction(pred_dir: str | Path, frame_id: str, shape: tuple[int, int],
                    image_stem: str | None = None) -> Segmentation:
    """Load the prediction of one frame from a prediction folder (see module doc).

    Files are looked up by frame id, then by the image file's stem (the convention
    of :mod:`pslc.vision.predictions`), each as ``.npz``, ``.npy``, ``.png``.

    Raises:
        DataError: PSL611 if no file exists for the frame, PSL601/PSL604 if it is bad.
    """
    d = Path(pred_dir)
    names = [frame_id] + ([image_stem] if image_stem and image_stem != frame_id else [])
    cands = [d / f"{n}{ext}" for n in names for ext in (".npz", ".npy", ".png")]
    p = next((c for c in cands if c.is_file()), None)
    ext = p.suffix if p is not None else ""
    if p is None:
        raise data_error("PSL611", f"no prediction for frame {frame_id!r} "
                                   f"(looked for {frame_id}.npz, .npy, .png)", d)
    if ext == ".png":
        return from_labels(read_index(p, "prediction"), str(p), shape)
    try:
        data = np.load(p, allow_pickle=False)
    except Exception as e:  # noqa: BLE001 - ValueError, OSError, zipfile errors
        raise data_error("PSL601", f"cannot read prediction: {e}", p) from None
    if ext == ".npz":
        keys = set(data.files)
        if "probs" in keys:
            return from_probs(data["probs"], str(p), shape)
        if "labels" in keys:
            return from_labels(data["labels"], str(p), shape)
        raise data_error("PSL611", f"prediction archive has arrays {sorted(keys)}; expected "
                                   "'probs' or 'labels'", p)
    if np.issubdtype(data.dtype, np.floating) and data.ndim == 3:
        return from_probs(data, str(p), shape)
    return from_labels(data, str(p), shape)
