"""Example frames for the report: the (corrupted) image, the network's prediction, and
the oracle objects coloured by the class that rules + prior give them.

The frames shown are the test frames with the most objects (ties by id), so the choice
is the same in every run; the conditions are clean and the strongest severity of up to
two corruptions. Figures go to ``figures/examples/`` (``example_<i>.png`` with a
``.json`` of what each panel shows).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from pslc.experiment.figures import save_json, save_png
from pslc.scenes.classes import PSL_CLASSES, palette

CLASS_RGB = {"ped": (230, 30, 30), "tr_sign": (250, 220, 0), "tr_signal": (0, 200, 255)}


def choose(oracles, k: int = 2) -> list[int]:
    """Indices of the k test frames with the most objects."""
    order = sorted(range(len(oracles)), key=lambda i: (-len(oracles[i].objects),
                                                       oracles[i].frame.id))
    return order[:k]


def conditions(config) -> list[str]:
    top = max(config.conditions.severities)
    return ["clean", *(f"{c}-{top}" for c in config.conditions.corruptions[:2])]


def _decision(rec: dict) -> str | None:
    vals = [rec.get(f"combined_{c}") for c in PSL_CLASSES]
    if any(v is None for v in vals):
        return None
    return PSL_CLASSES[int(np.argmax(vals))]


def _objects_panel(rgb: np.ndarray, objects, decided: dict) -> np.ndarray:
    import cv2

    out = (rgb.astype(np.float32) * 0.45).astype(np.uint8)
    for obj in objects:
        cls = decided.get(obj.id)
        if cls is None:
            continue
        region = out[obj.y0:obj.y1, obj.x0:obj.x1]
        region[obj.mask] = CLASS_RGB[cls]
        edge = (255, 255, 255) if cls == obj.cls else (0, 255, 0)
        cv2.rectangle(out, (obj.x0 - 1, obj.y0 - 1), (obj.x1, obj.y1), edge, 1)
    return out


def draw(folder: Path, oracles, predict: Callable, corrupted: Callable, records: list[dict],
         config, dpi: int | None = None) -> list[dict]:
    """Draw the example figures; returns [{name, png, json, title, kind}] (png relative to
    the figures folder)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    folder.mkdir(parents=True, exist_ok=True)
    for old in folder.glob("example_*"):
        old.unlink()
    by = {(r["condition"], r["image"], r["object"]): r for r in records}
    conds = conditions(config)
    pal = palette()
    out = []
    for n, idx in enumerate(choose(oracles)):
        of = oracles[idx]
        h, w = of.frame.shape
        fig = Figure(figsize=(11.0, 11.0 / 3 * h / w * len(conds) + 0.5),
                     dpi=dpi or config.figures.dpi)
        FigureCanvasAgg(fig)
        meta = {"kind": "example", "frame": of.frame.id, "conditions": {}}
        for i, cond in enumerate(conds):
            rgb = corrupted(cond, [of.frame])[0]
            prob = predict(cond, [of.frame], [rgb])[0]
            pred = np.asarray(prob).argmax(axis=0).astype(np.uint8)
            decided = {}
            for obj in of.objects:
                rec = by.get((cond, of.frame.id, obj.id))
                decided[obj.id] = _decision(rec) if rec else None
            right = sum(decided[o.id] == o.cls for o in of.objects)
            meta["conditions"][cond] = {o.id: {"true": o.cls, "rules_prior": decided[o.id]}
                                        for o in of.objects}
            panels = ((rgb, f"{cond}: image"), (pal[pred], "network prediction"),
                      (_objects_panel(rgb, of.objects, decided),
                       f"rules + prior: {right}/{len(of.objects)} objects right"))
            for j, (img, title) in enumerate(panels):
                ax = fig.add_subplot(len(conds), 3, i * 3 + j + 1)
                ax.imshow(img)
                ax.set_title(title, fontsize=8)
                ax.set_axis_off()
        fig.suptitle(f"{of.frame.id}: objects filled with the class rules + prior give them "
                     "(red pedestrian, yellow sign, cyan signal); white box right, green "
                     "box wrong", fontsize=8, y=0.995)
        fig.tight_layout(rect=(0, 0, 1, 0.975), h_pad=0.4, w_pad=0.4)
        png = folder / f"example_{n}.png"
        save_png(fig, png)
        save_json(folder / f"example_{n}.json", meta)
        out.append({"name": f"example_{n}", "png": f"{folder.name}/{png.name}",
                    "json": f"{folder.name}/example_{n}.json", "kind": "example",
                    "title": f"Example frame {of.frame.id}"})
    return out


def for_run(ctx, predict: Callable, corrupted: Callable, records: list[dict],
            folder: Path) -> list[dict]:
    """:func:`draw` inside ``pslc experiment`` (its context, network, the function that
    corrupts frames for a condition, and the records)."""
    return draw(folder, ctx.oracle_test(), predict,
                lambda cond, frames: corrupted(ctx, cond, frames), records, ctx.config)
