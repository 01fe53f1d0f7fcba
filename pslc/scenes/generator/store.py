"""Writing generated scenes to a directory that the ``generated`` adapter reads.

Layout::

    DIR/scenes.json            generator version, seed, size, configuration, and per frame:
                               id, file names, intrinsics, ground-truth objects
    DIR/rgb/<id>.png           RGB image
    DIR/label/<id>.png         group13 ids (uint8, 255 void)
    DIR/depth/<id>.png         camera depth, uint16 = round(metres * 256), 0 = none (sky)
    DIR/instance/<id>.png      uint16 instance ids of people, signs, signals (0 = none)

Depth uses KITTI's 16-bit convention (1/256 m steps, up to 255.99 m).
"""

from __future__ import annotations

import json
from collections.abc import Callable, Iterable
from pathlib import Path

import numpy as np

from pslc.scenes.frame import Frame
from pslc.scenes.generator.config import GeneratorConfig
from pslc.scenes.imageio import write_png

FORMAT_VERSION = 1
DEPTH_SCALE = 256.0


def encode_depth(depth: np.ndarray) -> np.ndarray:
    """Metres (NaN = none) -> uint16 KITTI depth."""
    d = np.where(np.isfinite(depth), depth, 0.0)
    return np.clip(np.round(d * DEPTH_SCALE), 0, 65535).astype(np.uint16)


def decode_depth(raw: np.ndarray) -> np.ndarray:
    """uint16 KITTI depth -> metres (NaN where 0)."""
    d = raw.astype(np.float32) / DEPTH_SCALE
    d[raw == 0] = np.nan
    return d


def write_scenes(frames: Iterable[Frame], outdir: str | Path, seed: int | None = None,
                 config: GeneratorConfig | None = None, force: bool = False,
                 progress: Callable | None = None) -> Path:
    """Write frames (from :func:`generate_scenes`) as a generated-scenes directory.

    Raises:
        DataError: PSL608 if ``outdir`` is not empty and ``force`` is not set.
    """
    from pslc.scenes.writer import check_outdir

    check_outdir(outdir, force)
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    entries = []
    for f in (progress(frames) if progress else frames):
        names = {k: f"{k}/{f.id}.png" for k in ("rgb", "label", "depth", "instance")}
        write_png(out / names["rgb"], f.rgb)
        write_png(out / names["label"], f.labels13)
        if f.depth is not None:
            write_png(out / names["depth"], encode_depth(f.depth))
        inst = f.meta.get("instances")
        if inst is not None:
            write_png(out / names["instance"], inst.astype(np.uint16))
        entries.append({"id": f.id, **names,
                        "intrinsics": f.intrinsics.to_dict() if f.intrinsics else None,
                        "objects": f.meta.get("objects", []),
                        "street": f.meta.get("street", {})})
    index = {"format": "pslc-generated-scenes", "version": FORMAT_VERSION, "seed": seed,
             "config": (config or GeneratorConfig()).model_dump(mode="json"),
             "depth_scale": DEPTH_SCALE, "frames": entries}
    (out / "scenes.json").write_text(json.dumps(index, indent=1) + "\n", encoding="utf-8")
    return out
