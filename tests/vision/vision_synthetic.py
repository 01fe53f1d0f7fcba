"""A tiny synthetic segmentation data set for the vision tests (numpy only)."""

from __future__ import annotations

import numpy as np

CLASS_NAMES = ["background", "red_box", "blue_box"]
COLOURS = {0: (90, 90, 90), 1: (220, 30, 30), 2: (30, 40, 220)}


def make_scenes(n: int, height: int = 32, width: int = 64, seed: int = 0):
    """Images of coloured rectangles on grey, with their label maps (255 = void rim)."""
    rng = np.random.default_rng(seed)
    images = np.empty((n, height, width, 3), dtype=np.uint8)
    labels = np.zeros((n, height, width), dtype=np.int64)
    for i in range(n):
        images[i] = COLOURS[0]
        for cls in (1, 2):
            h, w = rng.integers(6, height // 2), rng.integers(8, width // 2)
            y, x = rng.integers(0, height - h), rng.integers(0, width - w)
            images[i, y : y + h, x : x + w] = COLOURS[cls]
            labels[i, y : y + h, x : x + w] = cls
        labels[i, 0, :] = 255  # a void row, ignored by the loss
    noise = rng.integers(-12, 13, size=images.shape)
    images = np.clip(images.astype(np.int64) + noise, 0, 255).astype(np.uint8)
    return images, labels
