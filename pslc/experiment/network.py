"""Training crops and prediction sizes for the experiment's ERFNet.

ERFNet has no skip connections, so objects a few pixels wide at the network's
input are lost. Instead of shrinking whole frames to the training input size, the
experiment (``network.train.crops``) cuts crops of that size from the frames at
their own resolution, half of them centred (with jitter) on a pedestrian, traffic
sign or traffic signal, and the fully convolutional network then predicts whole
frames at their own resolution.
"""

from __future__ import annotations

import numpy as np

from pslc.scenes.classes import PEDESTRIAN, TRAFFIC_SIGN, TRAFFIC_SIGNAL

OBJECT_IDS = (PEDESTRIAN, TRAFFIC_SIGN, TRAFFIC_SIGNAL)


def training_crops(images, labels, size: tuple[int, int],
                   per_frame: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """``per_frame`` crops of ``size`` from each frame: even-numbered ones centred near
    a random pixel of a pedestrian, traffic sign or traffic signal (when the frame has
    one), the others uniform. (Drawing the class first, uniformly, so that the small
    signals are seen as often as pedestrians, was tried: pedestrian IoU fell from 0.28
    to 0.12 while signals rose only from 0.00 to 0.03.) Frames smaller than
    ``size`` are padded (image 0, label 255 = void)."""
    ch, cw = int(size[0]), int(size[1])
    rng = np.random.default_rng(seed)
    xs, ys = [], []
    for img, lab in zip(images, labels):
        h, w = lab.shape
        if h < ch or w < cw:
            ph, pw = max(0, ch - h), max(0, cw - w)
            img = np.pad(img, ((0, ph), (0, pw), (0, 0)))
            lab = np.pad(lab, ((0, ph), (0, pw)), constant_values=255)
            h, w = lab.shape
        obj = np.argwhere(np.isin(lab[::2, ::2], OBJECT_IDS)) * 2
        for k in range(per_frame):
            if k % 2 == 0 and len(obj):
                y, x = obj[rng.integers(len(obj))]
                y0 = y - ch // 2 + int(rng.integers(-ch // 3, ch // 3 + 1))
                x0 = x - cw // 2 + int(rng.integers(-cw // 3, cw // 3 + 1))
            else:
                y0 = int(rng.integers(0, h - ch + 1))
                x0 = int(rng.integers(0, w - cw + 1))
            y0 = int(np.clip(y0, 0, h - ch))
            x0 = int(np.clip(x0, 0, w - cw))
            xs.append(img[y0:y0 + ch, x0:x0 + cw])
            ys.append(lab[y0:y0 + ch, x0:x0 + cw])
    return np.ascontiguousarray(np.stack(xs)), np.ascontiguousarray(np.stack(ys))


def round8(n: float) -> int:
    return max(8, round(n / 8.0) * 8)


def predict_input(frame_shape: tuple[int, int], explicit: tuple[int, int] | None,
                  scale: float | None, trained: tuple[int, int] | None) -> tuple[int, int]:
    """The network input size for a frame: ``explicit`` if given; else the frame's size
    times ``scale`` (1 for a network trained on crops), rounded to multiples of 8; else
    the size the network was trained at."""
    if explicit is not None:
        return int(explicit[0]), int(explicit[1])
    if scale is not None:
        return round8(frame_shape[0] * scale), round8(frame_shape[1] * scale)
    if trained is not None:
        return int(trained[0]), int(trained[1])
    return round8(frame_shape[0]), round8(frame_shape[1])
