"""Reading a generated-scenes directory (see :mod:`pslc.scenes.generator.store`)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from pslc.scenes.classes import NUM_CLASSES, VOID
from pslc.scenes.frame import Frame, Intrinsics
from pslc.scenes.imageio import check_size, data_error, read_image, read_index


class GeneratedSource:
    """Frames of a directory written by ``pslc generate`` / :func:`write_scenes`."""

    name = "generated"

    def __init__(self, root: str | Path):
        self.root = Path(root)
        index = self.root / "scenes.json"
        if not index.is_file():
            raise data_error("PSL606", "not a generated-scenes directory (no scenes.json)",
                             self.root, help="create one with: pslc generate -n 50 -o DIR")
        try:
            self.index = json.loads(index.read_text(encoding="utf-8"))
            self._frames = {e["id"]: e for e in self.index["frames"]}
        except (ValueError, KeyError, TypeError) as e:
            raise data_error("PSL601", f"cannot read scenes.json: {e}", index) from None
        if not self._frames:
            raise data_error("PSL606", "scenes.json lists no frames", index)

    def ids(self) -> list[str]:
        return sorted(self._frames)

    def path_of(self, frame_id: str) -> str:
        return str(self.root / self._frames[frame_id]["rgb"])

    def load(self, frame_id: str) -> Frame:
        from pslc.scenes.generator.store import decode_depth

        e = self._frames[frame_id]
        img_path = self.root / e["rgb"]
        rgb = read_image(img_path)
        lab_path = self.root / e["label"]
        labels = read_index(lab_path, "label")
        check_size(labels.shape, rgb.shape, lab_path, "label", img_path)
        bad = (labels != VOID) & (labels >= NUM_CLASSES)
        if bad.any():
            vals = sorted(int(v) for v in np.unique(labels[bad]))[:8]
            raise data_error("PSL604", f"label holds ids outside 0..12 and 255: {vals}", lab_path)
        depth = None
        dpath = self.root / e.get("depth", "")
        if e.get("depth") and dpath.is_file():
            raw = read_index(dpath, "depth map")
            check_size(raw.shape, rgb.shape, dpath, "depth map", img_path)
            depth = decode_depth(raw)
        meta = {"dataset": "generated", "objects": e.get("objects", []),
                "paths": {"image": str(img_path), "label": str(lab_path)}}
        ipath = self.root / e.get("instance", "")
        if e.get("instance") and ipath.is_file():
            meta["instances"] = read_index(ipath, "instance map")
        intr = None
        if e.get("intrinsics"):
            try:
                intr = Intrinsics.from_dict(e["intrinsics"])
            except (TypeError, ValueError) as err:
                raise data_error("PSL609", f"bad intrinsics of frame {frame_id}: {err}",
                                 self.root / "scenes.json") from None
        return Frame(frame_id, rgb, labels.astype(np.uint8), intr, depth, meta)
