"""The frames of a split: generated scenes or any scene adapter, at a working size.

Frames are produced lazily, only when a stage that is not cached needs them. The
split's *identity* (what its cache keys hash) is its configuration plus, for a
data set on disk, the names, sizes and modification times of its files.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

from pslc.experiment.cache import tree_signature
from pslc.experiment.config import SplitConfig
from pslc.scenes.frame import Frame


def resize_frame(frame: Frame, size: tuple[int, int] | None) -> Frame:
    """The frame at ``size`` = (height, width): image area-averaged, labels and depth
    nearest, intrinsics scaled. LiDAR points are dropped (positions then come from
    the depth map or flat ground)."""
    if size is None or tuple(frame.shape) == tuple(size):
        return frame
    import cv2

    h, w = int(size[0]), int(size[1])
    shrink = h < frame.shape[0]
    rgb = cv2.resize(frame.rgb, (w, h), interpolation=cv2.INTER_AREA if shrink
                     else cv2.INTER_LINEAR)
    labels = None
    if frame.labels13 is not None:
        labels = cv2.resize(frame.labels13, (w, h), interpolation=cv2.INTER_NEAREST)
    depth = None
    if frame.depth is not None:
        depth = cv2.resize(frame.depth.astype(np.float32), (w, h),
                           interpolation=cv2.INTER_NEAREST)
    intr = frame.intrinsics.scaled(h, w) if frame.intrinsics is not None else None
    meta = {k: v for k, v in frame.meta.items() if k not in ("lidar", "instances")}
    meta["resized_from"] = list(frame.shape)
    return replace(frame, rgb=np.ascontiguousarray(rgb), labels13=labels, intrinsics=intr,
                   depth=depth, meta=meta)


class Split:
    """One split's frames (loaded on first use) and its identity for cache keys."""

    def __init__(self, name: str, config: SplitConfig):
        self.name = name
        self.config = config
        self._frames: list[Frame] | None = None
        self._source = None

    def _open(self):
        if self._source is None and self.config.source != "generated":
            from pslc.scenes.adapters import open_source

            self._source = open_source(self.config.source, self.config.path,
                                       **self.config.options)
        return self._source

    def identity(self) -> dict:
        """What the split's content depends on (hashed into the cache keys)."""
        cfg = self.config.model_dump(mode="json")
        if self.config.source == "generated":
            from pslc.scenes.generator.config import GeneratorConfig

            cfg["generator"] = GeneratorConfig().model_dump(mode="json")
            return cfg
        src = self._open()
        ids = src.ids()[: self.config.count] if self.config.count else src.ids()
        cfg["ids"] = ids
        cfg["files"] = tree_signature(Path(self.config.path))
        return cfg

    def ids(self) -> list[str]:
        if self.config.source == "generated":
            from pslc.scenes.generator.render import scene_id

            return [scene_id(self.config.seed, i) for i in range(self.config.count or 0)]
        src = self._open()
        return src.ids()[: self.config.count] if self.config.count else src.ids()

    def frames(self, progress=None) -> list[Frame]:
        """Every frame of the split, at the working size (cached in memory)."""
        if self._frames is not None:
            return self._frames
        ids = self.ids()
        it = progress(ids, f"{self.name} frames") if progress else ids
        frames = []
        if self.config.source == "generated":
            from pslc.scenes.generator.config import GeneratorConfig
            from pslc.scenes.generator.render import generate_scene

            h, w = self.config.size or (256, 512)
            gcfg = GeneratorConfig(height=int(h), width=int(w))
            for i, _ in enumerate(it):
                frames.append(generate_scene(self.config.seed, i, gcfg))
        else:
            src = self._open()
            for fid in it:
                frames.append(resize_frame(src.load(fid), self.config.size))
        self._frames = frames
        return frames
