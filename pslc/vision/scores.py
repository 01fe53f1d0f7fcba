"""Per-object network scores and PSL priors from a segmentation output.

The paper compares each object (a connected region given by the oracle) with the
network's prediction for the same region: "We refer to the ratio of correctly
classified pixels as the network score for this object." The same predictions,
summarised per candidate class, are the prior of the ``isType`` predicate.

All functions take a boolean object mask ``(H, W)`` and either per-pixel class
probabilities ``probs (C, H, W)`` or a predicted label map ``labels (H, W)``.
Numpy only (no torch).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Literal

import numpy as np

__all__ = [
    "DEFAULT_PSL_CLASS_MAP",
    "PSL_CLASSES",
    "class_priors",
    "network_score",
    "network_scores",
]

PSL_CLASSES = ("ped", "tr_sign", "tr_signal")
"""The object classes the PSL program reasons about."""

DEFAULT_PSL_CLASS_MAP: Mapping[str, str] = {
    "ped": "pedestrian",
    "tr_sign": "traffic_sign",
    "tr_signal": "traffic_signal",
}
"""PSL class → network class name, for the group13 class map."""


def _check_mask(mask: np.ndarray, shape: tuple[int, ...]) -> np.ndarray:
    mask = np.asarray(mask)
    if mask.dtype != np.bool_:
        raise ValueError(f"mask must be boolean, got dtype {mask.dtype}")
    if mask.shape != tuple(shape):
        raise ValueError(f"mask shape {mask.shape} does not match the prediction's {tuple(shape)}")
    if not mask.any():
        raise ValueError("mask is empty: an object needs at least one pixel")
    return mask


def _inputs(
    mask: np.ndarray, probs: np.ndarray | None, labels: np.ndarray | None
) -> tuple[np.ndarray, np.ndarray | None, np.ndarray]:
    """Validate; returns (mask, probs or None, labels predicted inside the mask)."""
    if (probs is None) == (labels is None):
        raise ValueError("pass exactly one of probs (C, H, W) or labels (H, W)")
    if probs is not None:
        probs = np.asarray(probs)
        if probs.ndim != 3:
            raise ValueError(f"probs must be (C, H, W), got shape {probs.shape}")
        mask = _check_mask(mask, probs.shape[1:])
        return mask, probs, probs[:, mask].argmax(axis=0)
    labels = np.asarray(labels)
    if labels.ndim != 2 or not np.issubdtype(labels.dtype, np.integer):
        raise ValueError(f"labels must be a 2-D integer array, got {labels.dtype} {labels.shape}")
    mask = _check_mask(mask, labels.shape)
    return mask, None, labels[mask]


def _class_index(cls: int | str, class_names: Sequence[str] | None, n: int | None) -> int:
    if isinstance(cls, str):
        if class_names is None:
            raise ValueError(f"class {cls!r} given by name but no class_names passed")
        names = list(class_names)
        if cls not in names:
            raise ValueError(f"unknown class {cls!r}; classes are {names}")
        return names.index(cls)
    index = int(cls)
    if index < 0 or (n is not None and index >= n):
        raise ValueError(f"class id {index} out of range 0..{(n or 0) - 1}")
    return index


def network_score(
    mask: np.ndarray,
    true_class: int | str,
    *,
    probs: np.ndarray | None = None,
    labels: np.ndarray | None = None,
    class_names: Sequence[str] | None = None,
) -> float:
    """Fraction of the object's pixels predicted as its true class.

    With ``probs`` the prediction of a pixel is its argmax class (ties go to the
    lower id).

    Args:
        mask: Boolean ``(H, W)`` object mask (at least one pixel).
        true_class: The object's class id, or its name (needs ``class_names``).
        probs: Class probabilities ``(C, H, W)``.
        labels: Predicted class ids ``(H, W)``.
        class_names: Names of the class ids (only for a named ``true_class``).

    Returns:
        The score in [0, 1].

    Raises:
        ValueError: On shape mismatches, an empty mask, or an unknown class.
    """
    mask, probs, predicted = _inputs(mask, probs, labels)
    n = probs.shape[0] if probs is not None else None
    k = _class_index(true_class, class_names, n)
    return float(np.count_nonzero(predicted == k)) / predicted.size


def network_scores(
    masks: Sequence[np.ndarray],
    true_classes: Sequence[int | str],
    *,
    probs: np.ndarray | None = None,
    labels: np.ndarray | None = None,
    class_names: Sequence[str] | None = None,
) -> np.ndarray:
    """:func:`network_score` of several objects of one image.

    Args:
        masks: One boolean ``(H, W)`` mask per object.
        true_classes: The objects' classes (ids or names), same order.
        probs: Class probabilities ``(C, H, W)``.
        labels: Predicted class ids ``(H, W)``.
        class_names: Names of the class ids.

    Returns:
        float64 array of scores, one per object.
    """
    if len(masks) != len(true_classes):
        raise ValueError(f"{len(masks)} masks but {len(true_classes)} true classes")
    if probs is not None and labels is None:
        labels = np.asarray(probs).argmax(axis=0)  # argmax once for all objects
    return np.array(
        [
            network_score(m, c, labels=labels, class_names=class_names)
            for m, c in zip(masks, true_classes)
        ],
        dtype=np.float64,
    )


def class_priors(
    mask: np.ndarray,
    class_names: Sequence[str],
    psl_classes: Mapping[str, str | Sequence[str]] = DEFAULT_PSL_CLASS_MAP,
    *,
    probs: np.ndarray | None = None,
    labels: np.ndarray | None = None,
    method: Literal["mean", "fraction"] = "mean",
) -> dict[str, float]:
    """Prior of each PSL candidate class for one object.

    For a PSL class mapped to network class(es) S:

    * ``method="mean"`` (needs ``probs``): the mean over the object's pixels of the
      predicted probability of S (summed over S);
    * ``method="fraction"``: the fraction of the object's pixels whose predicted
      (argmax) class is in S. With ``labels`` only this method is possible.

    Args:
        mask: Boolean ``(H, W)`` object mask (at least one pixel).
        class_names: The network's class names, in id order.
        psl_classes: PSL class → network class name, or a list of names whose
            probabilities are added (e.g. a network with one class for signs and
            signals).
        probs: Class probabilities ``(C, H, W)``.
        labels: Predicted class ids ``(H, W)``.
        method: "mean" or "fraction".

    Returns:
        PSL class → prior in [0, 1], in the order of ``psl_classes``.

    Raises:
        ValueError: On shape mismatches, an empty mask, an unknown class name, or
            ``method="mean"`` without ``probs``.
    """
    if method not in ("mean", "fraction"):
        raise ValueError(f"method must be 'mean' or 'fraction', got {method!r}")
    if method == "mean" and probs is None:
        raise ValueError("method='mean' needs probs; use method='fraction' with labels")
    mask, probs, predicted = _inputs(mask, probs, labels)
    names = list(class_names)
    if probs is not None and probs.shape[0] != len(names):
        raise ValueError(f"probs has {probs.shape[0]} classes but {len(names)} class names given")
    priors: dict[str, float] = {}
    for psl, members in psl_classes.items():
        group = [members] if isinstance(members, str) else list(members)
        ids = [_class_index(m, names, len(names)) for m in group]
        if method == "mean":
            value = float(probs[ids][:, mask].sum(axis=0).mean())
        else:
            value = float(np.count_nonzero(np.isin(predicted, ids))) / predicted.size
        priors[psl] = min(max(value, 0.0), 1.0)
    return priors
