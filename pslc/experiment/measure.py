"""Per frame: oracle objects, their features from a segmentation, network scores, priors.

As in the paper, the objects and their positions come from an oracle (the
ground-truth masks and the frame's depth) and are not affected by corruptions;
the region features (INTERSECTIONUNDER/BEHIND) are read from the segmentation
(ground truth for weight learning, the network's prediction on the corrupted
image at test time) and the colours (HASCOLOR) from the (corrupted) image.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pslc.scenes.classes import NUM_CLASSES, OBJECT_CLASSES, PSL_CLASSES
from pslc.scenes.config import SceneConfig
from pslc.scenes.features import FrameFeatures, extract_features
from pslc.scenes.frame import Frame
from pslc.scenes.objects import SceneObject, find_objects
from pslc.scenes.segmentation import Segmentation, ground_truth

GROUP_OF = {psl: gid for gid, psl in OBJECT_CLASSES.items()}
"""PSL class constant -> group13 id (ped -> pedestrian, ...)."""


@dataclass
class OracleFrame:
    """A frame's oracle objects, placed in 3-D (computed once per frame)."""

    frame: Frame
    objects: list[SceneObject]


def oracle(frame: Frame, cfg: SceneConfig) -> OracleFrame:
    """Objects from the ground-truth masks, positions from the depth provider on the
    ground truth (the oracle sensor)."""
    from pslc.scenes.depth import make_depth_provider

    if frame.labels13 is None:
        from pslc.scenes.imageio import data_error

        raise data_error("PSL605", "frame has no ground-truth label (oracle objects need one)",
                         frame.source)
    objects = find_objects(frame.labels13, cfg.objects)
    make_depth_provider(frame, cfg.depth).locate(frame, objects, ground_truth(frame.labels13))
    return OracleFrame(frame, objects)


def segmentation_from_probs(probs: np.ndarray, source: str = "network") -> Segmentation:
    """A :class:`Segmentation` from ``(13, H, W)`` probabilities (argmax labels + soft
    fractions)."""
    p = np.ascontiguousarray(np.moveaxis(np.asarray(probs, np.float32), 0, 2))
    return Segmentation(p.argmax(axis=2).astype(np.uint8), p, source)


def features(of: OracleFrame, rgb: np.ndarray, seg: Segmentation, cfg: SceneConfig
             ) -> FrameFeatures:
    """The observed atoms of a frame's oracle objects on an image and a segmentation."""
    return extract_features(rgb, of.objects, seg, cfg.features)


def object_scores(obj: SceneObject, pred: np.ndarray, probs: np.ndarray | None
                  ) -> dict[str, dict[str, float]]:
    """Network scores of one object for each PSL class.

    ``fraction[c]`` is the fraction of the object's pixels whose predicted class is
    the group13 class of ``c`` (the paper's network score when ``c`` is the true
    class); ``mean[c]`` is the mean predicted probability of that class inside the
    object (None without probabilities).

    Args:
        obj: The object (mask inside its bounding box).
        pred: ``(H, W)`` predicted group13 ids.
        probs: ``(H, W, 13)`` probabilities, or None.
    """
    crop = pred[obj.y0:obj.y1, obj.x0:obj.x1][obj.mask]
    n = max(int(crop.size), 1)
    counts = np.bincount(crop.astype(np.int64).ravel(), minlength=256)
    frac = {c: float(counts[GROUP_OF[c]] / n) for c in PSL_CLASSES}
    mean = None
    if probs is not None:
        pc = probs[obj.y0:obj.y1, obj.x0:obj.x1][obj.mask]
        mean = {c: float(pc[:, GROUP_OF[c]].mean()) if pc.size else 0.0 for c in PSL_CLASSES}
    return {"fraction": frac, "mean": mean}


def confusion(labels: np.ndarray, pred: np.ndarray, n: int = NUM_CLASSES) -> np.ndarray:
    """``(n, n)`` pixel counts: rows ground truth, columns prediction (void left out)."""
    valid = labels < n
    idx = labels[valid].astype(np.int64) * n + pred[valid].astype(np.int64)
    return np.bincount(idx, minlength=n * n).reshape(n, n)


def iou_per_class(conf: np.ndarray) -> np.ndarray:
    """IoU of each class from a confusion matrix (NaN where a class never occurs)."""
    tp = np.diag(conf).astype(np.float64)
    denom = conf.sum(axis=0) + conf.sum(axis=1) - tp
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(denom > 0, tp / denom, np.nan)
