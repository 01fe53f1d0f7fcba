"""Cityscapes (gtFine labelIds or labelTrainIds). CamVid lives in :mod:`pslc.scenes.adapters.camvid`."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Literal

import numpy as np

from pslc.scenes.classes import apply_lut, cityscapes_lut
from pslc.scenes.frame import Frame, Intrinsics
from pslc.scenes.imageio import check_size, data_error, read_image, read_index

# Typical Cityscapes camera (camera/*.json of the data set), used when a frame has none.
CITYSCAPES_DEFAULT = {"fx": 2262.52, "fy": 2265.30, "u0": 1096.98, "v0": 513.14,
                      "width": 2048, "height": 1024, "camera_height": 1.22, "pitch": 0.038,
                      "baseline": 0.209313}


def _swap(path: Path, old_dir: str, new_dir: str, old: str, new: str) -> Path:
    parts = list(path.parts)
    for i in range(len(parts) - 2, -1, -1):
        if parts[i] == old_dir:
            parts[i] = new_dir
            break
    return Path(*parts).with_name(path.name.replace(old, new))


class CityscapesSource:
    """Frames of a Cityscapes tree (``leftImg8bit/`` with ``gtFine/``) or a flat folder.

    Args:
        root: Directory to search for ``*_leftImg8bit.png``.
        ids: ``labelIds``, ``trainIds``, or ``auto`` (labelIds if present).
    """

    name = "cityscapes"

    def __init__(self, root: str | Path, ids: Literal["auto", "labelIds", "trainIds"] = "auto"):
        self.root = Path(root)
        if not self.root.exists():
            raise data_error("PSL606", "Cityscapes path does not exist", self.root)
        self.kind = ids
        self._images = {p.name[:-len("_leftImg8bit.png")]: p
                        for p in sorted(self.root.rglob("*_leftImg8bit.png"))}
        if not self._images:
            raise data_error("PSL606", "no Cityscapes images (*_leftImg8bit.png) found", self.root)

    def ids(self) -> list[str]:
        return list(self._images)

    def path_of(self, frame_id: str) -> str:
        return str(self._images[frame_id])

    def _label(self, frame_id: str) -> tuple[Path, str]:
        img = self._images[frame_id]
        kinds = ("labelIds", "trainIds") if self.kind == "auto" else (self.kind,)
        tried = []
        for kind in kinds:
            suffix = "_gtFine_labelIds.png" if kind == "labelIds" else "_gtFine_labelTrainIds.png"
            for cand in (img.with_name(frame_id + suffix),
                         _swap(img, "leftImg8bit", "gtFine", "_leftImg8bit.png", suffix)):
                tried.append(cand)
                if cand.is_file():
                    return cand, kind
        raise data_error("PSL605", f"no label for this image (looked for {tried[0].name})", img)

    def _intrinsics(self, frame_id: str, shape: tuple[int, int]) -> tuple[Intrinsics, dict]:
        img = self._images[frame_id]
        cam_file = _swap(img, "leftImg8bit", "camera", "_leftImg8bit.png", "_camera.json")
        c = dict(CITYSCAPES_DEFAULT)
        if cam_file.is_file():
            try:
                d = json.loads(cam_file.read_text(encoding="utf-8"))
                c.update({k: d["intrinsic"][k] for k in ("fx", "fy", "u0", "v0")})
                c["baseline"] = d["extrinsic"].get("baseline", c["baseline"])
                c["pitch"] = d["extrinsic"].get("pitch", c["pitch"])
                c["camera_height"] = d["extrinsic"].get("z", c["camera_height"])
            except (OSError, ValueError, KeyError, TypeError) as e:
                raise data_error("PSL609", f"cannot read Cityscapes camera file: {e}", cam_file)
        intr = Intrinsics(c["fx"], c["fy"], c["u0"], c["v0"], c["width"], c["height"],
                          c["camera_height"], c["pitch"])
        if (c["height"], c["width"]) != shape:
            intr = intr.scaled(*shape)
        return intr, c

    def load(self, frame_id: str) -> Frame:
        img_path = self._images[frame_id]
        rgb = read_image(img_path)
        lab_path, kind = self._label(frame_id)
        raw = read_index(lab_path, "label")
        check_size(raw.shape, rgb.shape, lab_path, "label", img_path)
        if raw.max() > 255:
            raise data_error("PSL604", f"label values reach {int(raw.max())}; expected 8-bit "
                                       f"{kind} (an instanceIds file?)", lab_path)
        labels, unknown = apply_lut(raw.astype(np.int64), cityscapes_lut(kind))
        if unknown.size:
            raise data_error("PSL604", f"{kind} label holds ids that Cityscapes does not define: "
                                       f"{unknown[:8].tolist()}", lab_path)
        intr, cam = self._intrinsics(frame_id, rgb.shape[:2])
        depth = None
        disp = _swap(img_path, "leftImg8bit", "disparity", "_leftImg8bit.png", "_disparity.png")
        if disp.is_file():
            p = read_index(disp, "disparity").astype(np.float32)
            check_size(p.shape, rgb.shape, disp, "disparity", img_path)
            d = (p - 1) / 256.0
            with np.errstate(divide="ignore", invalid="ignore"):
                depth = np.where(p > 1, intr.fx * cam["baseline"] / d, np.nan).astype(np.float32)
        return Frame(frame_id, rgb, labels, intr, depth,
                     {"dataset": "cityscapes", "label_kind": kind,
                      "paths": {"image": str(img_path), "label": str(lab_path)}})
