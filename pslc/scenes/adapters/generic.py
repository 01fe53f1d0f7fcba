"""Any labelled images: an image folder, a label folder and a class-map JSON.

Layout under the root: images in ``images/`` (or ``rgb/``, ``camera/``, ``img/``),
labels in ``labels/`` (or ``label/``, ``annot/``, ``gt/``) with the same file
stem (optionally ``_label``/``_gt`` appended), and ``classmap.json``. Optional
``intrinsics.json`` (all frames) or ``intrinsics/<stem>.json`` (one frame), in
the keys of :class:`~pslc.scenes.frame.Intrinsics`.

``classmap.json``::

    {"format": "index",                      # or "colour" for RGB labels
     "classes": [{"id": 7, "group13": "road"},          # index labels
                 {"colour": "#ff00ff", "group13": 0}],  # colour labels
     "unlisted": "error"}                    # or "void": unlisted values become void
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from pslc.scenes.classes import apply_lut, colour_key, group13_id, hex_to_rgb
from pslc.scenes.frame import Frame, Intrinsics
from pslc.scenes.imageio import (
    check_size,
    data_error,
    decode_colours,
    read_colour_label,
    read_image,
    read_index,
)

IMAGE_DIRS = ("images", "rgb", "camera", "img")
LABEL_DIRS = ("labels", "label", "annot", "gt")
_EXTS = {".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff"}


def load_classmap(path: str | Path) -> dict:
    """Parse and check a class-map JSON; returns ``{"format", "map", "unlisted"}``."""
    p = Path(path)
    try:
        d = json.loads(p.read_text(encoding="utf-8"))
        fmt = d.get("format", "index")
        fmt = "colour" if fmt in ("colour", "color") else fmt
        if fmt not in ("index", "colour"):
            raise ValueError(f"format must be 'index' or 'colour', not {fmt!r}")
        unlisted = d.get("unlisted", "error")
        if unlisted not in ("error", "void"):
            raise ValueError(f"unlisted must be 'error' or 'void', not {unlisted!r}")
        mapping: dict[int, int] = {}
        for i, c in enumerate(d["classes"]):
            g = group13_id(c["group13"])
            if fmt == "index":
                v = int(c["id"])
                if not 0 <= v < 65536:
                    raise ValueError(f"classes[{i}]: id {v} outside 0..65535")
                mapping[v] = g
            else:
                col = c.get("colour", c.get("color"))
                rgb = hex_to_rgb(col) if isinstance(col, str) else tuple(int(x) for x in col)
                mapping[int(colour_key(np.array(rgb)))] = g
    except (OSError, ValueError, KeyError, TypeError) as e:
        raise data_error("PSL607", f"invalid class map: {e}", p) from None
    return {"format": fmt, "map": mapping, "unlisted": unlisted}


class GenericSource:
    """Image + index or colour label + class map."""

    name = "generic"

    def __init__(self, root: str | Path, classmap: str | Path | None = None):
        self.root = Path(root)
        if not self.root.is_dir():
            raise data_error("PSL606", "generic data set path is not a directory", self.root)
        self.classmap_path = Path(classmap) if classmap else self.root / "classmap.json"
        if not self.classmap_path.is_file():
            raise data_error("PSL606", "no classmap.json (give one with --classmap)",
                             self.classmap_path)
        self.cmap = load_classmap(self.classmap_path)
        img_dir = next((self.root / d for d in IMAGE_DIRS if (self.root / d).is_dir()), None)
        lab_dir = next((self.root / d for d in LABEL_DIRS if (self.root / d).is_dir()), None)
        if img_dir is None or lab_dir is None:
            raise data_error("PSL606", f"expected an image folder ({'/'.join(IMAGE_DIRS)}) and a "
                                       f"label folder ({'/'.join(LABEL_DIRS)})", self.root)
        labels = {p.stem: p for p in lab_dir.iterdir() if p.suffix.lower() in _EXTS}
        self._pairs: dict[str, tuple[Path, Path | None]] = {}
        for img in sorted(p for p in img_dir.iterdir() if p.suffix.lower() in _EXTS):
            lab = next((labels[k] for k in (img.stem, img.stem + "_label", img.stem + "_gt",
                                            img.stem + "_labels") if k in labels), None)
            self._pairs[img.stem] = (img, lab)
        if not self._pairs:
            raise data_error("PSL606", "no images found", img_dir)
        self._lut = None
        if self.cmap["format"] == "index":
            size = max(256, max(self.cmap["map"], default=0) + 1)
            lut = np.full(size, 255 if self.cmap["unlisted"] == "void" else -1, np.int16)
            for k, g in self.cmap["map"].items():
                lut[k] = g
            self._lut = lut

    def ids(self) -> list[str]:
        return list(self._pairs)

    def path_of(self, frame_id: str) -> str:
        return str(self._pairs[frame_id][0])

    def _intrinsics(self, frame_id: str, shape: tuple[int, int]) -> Intrinsics | None:
        for p in (self.root / "intrinsics" / f"{frame_id}.json", self.root / "intrinsics.json"):
            if p.is_file():
                try:
                    intr = Intrinsics.from_dict(json.loads(p.read_text(encoding="utf-8")))
                except (OSError, ValueError, TypeError) as e:
                    raise data_error("PSL609", f"invalid intrinsics: {e}", p) from None
                return intr if (intr.height, intr.width) == shape else intr.scaled(*shape)
        return None

    def load(self, frame_id: str) -> Frame:
        img_path, lab_path = self._pairs[frame_id]
        rgb = read_image(img_path)
        if lab_path is None:
            raise data_error("PSL605", "no label with this image's name in the label folder",
                             img_path)
        if self.cmap["format"] == "colour":
            lab_rgb = read_colour_label(lab_path)
            check_size(lab_rgb.shape, rgb.shape, lab_path, "label", img_path)
            cmap = self.cmap["map"]
            if self.cmap["unlisted"] == "void":
                keys = np.unique(colour_key(lab_rgb))
                cmap = {**{int(k): 255 for k in keys}, **cmap}
            labels = decode_colours(lab_rgb, cmap, lab_path, str(self.classmap_path))
        else:
            raw = read_index(lab_path, "label")
            check_size(raw.shape, rgb.shape, lab_path, "label", img_path)
            if raw.max() >= len(self._lut):
                raise data_error("PSL604", f"label holds ids up to {int(raw.max())}, which the "
                                           "class map does not list", lab_path)
            labels, unknown = apply_lut(raw.astype(np.int64), self._lut)
            if unknown.size:
                raise data_error("PSL604", f"label holds ids the class map does not list: "
                                           f"{unknown[:8].tolist()}", lab_path,
                                 help='list them in classmap.json, or set "unlisted": "void"')
        return Frame(frame_id, rgb, labels, self._intrinsics(frame_id, rgb.shape[:2]), None,
                     {"dataset": "generic",
                      "paths": {"image": str(img_path), "label": str(lab_path)}})
