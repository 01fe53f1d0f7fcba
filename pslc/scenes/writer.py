"""The PSL data directory (the layout of the reference's ``gen_paper_data.py``).

Tab-separated, no header; arguments, then the truth value with 4 decimals::

    intersectionunder_obs.tsv   obj  r|pw|gr                 image  value
    intersectionbehind_obs.tsv  obj  bckgr                   image  value
    distance_obs.tsv            obj1 obj2                    image  value  (closeness, both orders)
    hascolor_obs.tsv            obj  white|blue|yellow|red   image  value
    istype_targets.tsv          obj  ped|tr_sign|tr_signal   image         (3 rows per object)
    istype_truth.tsv            obj  ped|tr_sign|tr_signal   image  value  (one-hot)
    objects.json                the objects: id, image, class, bbox, pixels, foot, depth, ...
    meta.json                   source, configuration, counts, skipped frames

Rows are in frame order, then object id order, so that a run is byte-for-byte
reproducible.
"""

from __future__ import annotations

import json
from collections.abc import Iterable
from pathlib import Path
from typing import TYPE_CHECKING

from pslc.diagnostics import Diagnostic
from pslc.errors import DataError
from pslc.scenes.classes import COLOURS, PSL_CLASSES, REGIONS
from pslc.scenes.config import FeatureConfig

if TYPE_CHECKING:
    from pslc.scenes.features import FrameResult

FILES = ("intersectionunder_obs", "intersectionbehind_obs", "distance_obs", "hascolor_obs",
         "istype_targets", "istype_truth")


def _v(x: float) -> str:
    return f"{min(1.0, max(0.0, float(x))):.4f}"


def check_outdir(outdir: str | Path, force: bool = False) -> None:
    """Refuse (PSL608) a non-empty output directory unless ``force``."""
    p = Path(outdir)
    if p.exists() and not p.is_dir():
        raise DataError(Diagnostic("PSL608", "output path exists and is not a directory",
                                   path=str(p)))
    if p.is_dir() and any(p.iterdir()) and not force:
        raise DataError(Diagnostic("PSL608", "output directory is not empty", path=str(p),
                                   help="choose another directory, or pass --force to "
                                        "overwrite its PSL files"))


def rows_of(results: Iterable[FrameResult], cfg: FeatureConfig | None = None
            ) -> dict[str, list[tuple[str, ...]]]:
    """The rows of every file, as tuples of strings."""
    cfg = cfg or FeatureConfig()
    rows: dict[str, list[tuple[str, ...]]] = {k: [] for k in FILES}
    for res in results:
        img = res.frame_id
        f = res.features
        for obj in res.objects:
            for reg in REGIONS:
                v = f.under[obj.id][reg]
                if cfg.write_zeros or round(v, 4) > 0:
                    rows["intersectionunder_obs"].append((obj.id, reg, img, _v(v)))
            v = f.behind[obj.id]["bckgr"]
            if cfg.write_zeros or round(v, 4) > 0:
                rows["intersectionbehind_obs"].append((obj.id, "bckgr", img, _v(v)))
            for col in COLOURS:
                v = f.colour[obj.id][col]
                if cfg.write_zeros or round(v, 4) > 0:
                    rows["hascolor_obs"].append((obj.id, col, img, _v(v)))
            for c in PSL_CLASSES:
                rows["istype_targets"].append((obj.id, c, img))
                rows["istype_truth"].append((obj.id, c, img, _v(1.0 if c == obj.cls else 0.0)))
        for a, b, v in f.distance:
            rows["distance_obs"].append((a, b, img, _v(v)))
    return rows


def write_psl_data(results: Iterable[FrameResult], outdir: str | Path,
                   config: FeatureConfig | None = None, meta: dict | None = None,
                   force: bool = False) -> dict[str, int]:
    """Write the PSL data directory for the given frame results.

    Args:
        results: :class:`~pslc.scenes.features.FrameResult` of each frame, in order.
        outdir: Directory to write (created; must be empty unless ``force``).
        config: Feature settings (``write_zeros``).
        meta: Extra facts for ``meta.json``.
        force: Overwrite the PSL files of a non-empty directory.

    Returns:
        Row count of each file.
    """
    results = list(results)
    check_outdir(outdir, force)
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    rows = rows_of(results, config)
    for name, data in rows.items():
        with open(out / f"{name}.tsv", "w", encoding="utf-8", newline="\n") as fh:
            fh.writelines("\t".join(r) + "\n" for r in data)
    objects = []
    for res in results:
        for obj in res.objects:
            d = obj.to_dict(res.frame_id)
            d["features"] = {
                "under": {k: round(v, 4) for k, v in res.features.under[obj.id].items()},
                "behind": round(res.features.behind[obj.id]["bckgr"], 4),
                "colour": {k: round(v, 4) for k, v in res.features.colour[obj.id].items()},
            }
            objects.append(d)
    (out / "objects.json").write_text(json.dumps({"objects": objects}, indent=1) + "\n",
                                      encoding="utf-8")
    counts = {k: len(v) for k, v in rows.items()}
    info = dict(meta or {})
    info.update({"images": len(results), "objects": len(objects), "rows": counts,
                 "frames": [{"id": r.frame_id, "objects": len(r.objects),
                             "size": list(r.shape), **r.meta} for r in results]})
    (out / "meta.json").write_text(json.dumps(info, indent=1, sort_keys=True, default=str) + "\n",
                                   encoding="utf-8")
    return counts
