"""The figures (PNG, matplotlib's Agg canvas, no pyplot state), each with its data.

* ``hist_<condition>_<class>.png``: the paper's Fig. 4 and appendix: for the objects
  of one class, histograms of the scores of the true class ("right") and of the two
  other classes ("wrong"), for the network, the rules and rules + prior, with the
  means in the legend.
* ``severity_<corruption>_<class>.png``: the paper's Fig. 5 and appendix: the mean
  score of the true class against the severity (0 = clean) for the three methods.
* ``severity_grid.png``: all corruptions x classes in one figure.

Every PNG has a ``.json`` beside it with exactly the numbers it draws (histogram
counts, means), so that a test can recompute them from ``scores.csv``.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from pslc.scenes.classes import PSL_CLASSES

METHODS = ("network", "rules", "combined")
LABELS = {"network": "network", "rules": "rules", "combined": "rules + prior"}
COLOURS = {"network": "#d62728", "rules": "#1f77b4", "combined": "#2ca02c"}
CLASS_NAMES = {"ped": "pedestrian", "tr_sign": "traffic sign", "tr_signal": "traffic signal",
               "all": "all objects"}


def _finite(values) -> np.ndarray:
    v = np.asarray([x for x in values if x is not None], dtype=np.float64)
    return v[np.isfinite(v)]


def histogram_data(records: list[dict], condition: str, cls: str, bins: int) -> dict:
    """Counts per bin over [0, 1] and means, for the right and the wrong classes."""
    edges = np.linspace(0.0, 1.0, bins + 1)
    sel = [r for r in records if r["condition"] == condition and r["true_class"] == cls]
    panels = {}
    for panel in ("right", "wrong"):
        panels[panel] = {}
        for m in METHODS:
            if panel == "right":
                vals = _finite(r[f"{m}_{cls}"] for r in sel)
            else:
                vals = _finite(r[f"{m}_{c}"] for r in sel for c in PSL_CLASSES if c != cls)
            counts, _ = np.histogram(np.clip(vals, 0.0, 1.0), bins=edges)
            panels[panel][m] = {"counts": counts.astype(int).tolist(), "n": int(vals.size),
                                "mean": float(vals.mean()) if vals.size else None}
    return {"kind": "histogram", "condition": condition, "class": cls,
            "objects": len(sel), "bins": edges.round(6).tolist(), "panels": panels}


def severity_data(records: list[dict], corruption: str, cls: str,
                  severities: tuple[int, ...], intervals: dict | None = None) -> dict:
    """Mean true-class score per severity (0 = clean) for each method, and with
    ``intervals`` (pslc.experiment.robustness.object_intervals) their bootstrap 95 %
    intervals as ``<method>_lo`` / ``<method>_hi``."""
    xs = [0, *severities]
    data = {"kind": "severity", "corruption": corruption, "class": cls, "severity": xs}
    iv = ((intervals or {}).get("classes") or {}).get(cls)
    if iv is not None:
        for m in METHODS:
            for end in ("lo", "hi"):
                data[f"{m}_{end}"] = [
                    iv["conditions"].get("clean" if s == 0 else f"{corruption}-{s}", {})
                    .get(m, {}).get(end) for s in xs]
    counts = []
    for m in METHODS:
        ys = []
        for s in xs:
            cond = "clean" if s == 0 else f"{corruption}-{s}"
            vals = _finite(r[f"{m}_score"] for r in records if r["condition"] == cond
                           and (cls == "all" or r["true_class"] == cls))
            ys.append(float(vals.mean()) if vals.size else None)
            if m == "network":
                counts.append(int(vals.size))
        data[m] = ys
    data["objects"] = counts
    return data


def save_png(fig, path: Path) -> None:
    """Write a figure as PNG in one step (pslc.outputs.write_atomic: a reader never sees
    half a file, an interrupted run leaves the old one)."""
    import io

    from pslc.outputs import write_atomic

    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    write_atomic(path, buf.getvalue(), what="figure")


def save_json(path: Path, data) -> None:
    """Write ``data`` as indented JSON in one step."""
    from pslc.outputs import write_atomic

    write_atomic(path, json.dumps(data, indent=1) + "\n", what="figure data")


def _figure(w: float, h: float, dpi: int):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(w, h), dpi=dpi)
    FigureCanvasAgg(fig)
    return fig


def _mean_label(m: str, d: dict) -> str:
    mean = d["mean"]
    return f"{LABELS[m]} (mean {mean:.2f}, n={d['n']})" if mean is not None else \
        f"{LABELS[m]} (no objects)"


def plot_histogram(data: dict, path: Path, dpi: int) -> None:
    fig = _figure(10, 3.6, dpi)
    edges = np.asarray(data["bins"])
    centres = (edges[:-1] + edges[1:]) / 2
    width = (edges[1] - edges[0]) / (len(METHODS) + 0.5)
    for k, panel in enumerate(("right", "wrong")):
        ax = fig.add_subplot(1, 2, k + 1)
        for j, m in enumerate(METHODS):
            d = data["panels"][panel][m]
            ax.bar(centres + (j - 1) * width, d["counts"], width=width, color=COLOURS[m],
                   alpha=0.85, label=_mean_label(m, d))
        what = "true class" if panel == "right" else "wrong classes"
        ax.set_title(f"{CLASS_NAMES[data['class']]}: score of the {what}", fontsize=10)
        ax.set_xlabel("score")
        ax.set_ylabel("count")
        ax.set_xlim(0, 1)
        ax.legend(fontsize=7, loc="best")
    fig.suptitle(f"{data['condition']}: {data['objects']} {CLASS_NAMES[data['class']]} "
                 f"object(s)", fontsize=11)
    fig.tight_layout()
    save_png(fig, path)


STYLES = {"network": ("-", "o", 5), "rules": ("--", "s", 4), "combined": (":", "^", 6)}
"""Line style, marker and size per method: a curve drawn over an identical one (rules +
prior equal to the rules where the network sees nothing) stays visible beside it."""


def _plot_severity_axes(ax, data: dict, small: bool = False) -> None:
    xs = data["severity"]
    for k, m in enumerate(METHODS):
        ys = [np.nan if y is None else y for y in data[m]]
        ls, marker, size = STYLES[m]
        lo, hi = data.get(f"{m}_lo"), data.get(f"{m}_hi")
        if lo is not None and hi is not None:
            ax.fill_between(xs, [np.nan if v is None else v for v in lo],
                            [np.nan if v is None else v for v in hi], color=COLOURS[m],
                            alpha=0.15, linewidth=0, zorder=1)
        ax.plot(xs, ys, marker=marker, color=COLOURS[m], label=LABELS[m], linewidth=1.5,
                linestyle=ls, markersize=(size - 2) if small else size,
                markerfacecolor="none" if m == "combined" else COLOURS[m], zorder=3 + k)
    ax.set_ylim(-0.02, 1.02)
    ax.set_xticks(xs)
    ax.grid(alpha=0.3)
    ax.set_title(f"{data['corruption']}: {CLASS_NAMES[data['class']]}",
                 fontsize=8 if small else 10)
    if not small:
        ax.set_xlabel("severity (0 = clean)")
        ax.set_ylabel("mean score of the true class")


def plot_severity(data: dict, path: Path, dpi: int) -> None:
    fig = _figure(5, 3.6, dpi)
    ax = fig.add_subplot(1, 1, 1)
    _plot_severity_axes(ax, data)
    ax.legend(fontsize=8)
    fig.tight_layout()
    save_png(fig, path)


def plot_grid(grid: list[dict], corruptions, classes, path: Path, dpi: int) -> None:
    fig = _figure(3 * len(classes), 2.4 * len(corruptions) + 0.5, dpi)
    for i, corr in enumerate(corruptions):
        for j, cls in enumerate(classes):
            d = next(g for g in grid if g["corruption"] == corr and g["class"] == cls)
            ax = fig.add_subplot(len(corruptions), len(classes), i * len(classes) + j + 1)
            _plot_severity_axes(ax, d, small=True)
            if i == len(corruptions) - 1:
                ax.set_xlabel("severity (0 = clean)", fontsize=7)
            if j == 0:
                ax.set_ylabel("mean true-class score", fontsize=7)
            ax.tick_params(labelsize=6)
    handles, labels = fig.axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="upper center", ncol=len(labels), fontsize=8,
               frameon=False)
    fig.tight_layout(rect=(0, 0, 1, 1 - 0.35 / (2.4 * len(corruptions) + 0.5)))
    save_png(fig, path)


def make_all(folder: Path, records: list[dict], config, intervals: dict | None = None
             ) -> list[dict]:
    """Draw every figure into ``folder``; returns [{name, png, json, title}]. With
    ``intervals`` the severity curves carry their bootstrap 95 % bands."""
    dpi = config.figures.dpi
    out = []

    def save(name: str, data: dict, title: str, draw) -> None:
        png, js = folder / f"{name}.png", folder / f"{name}.json"
        save_json(js, data)
        draw(data, png, dpi)
        out.append({"name": name, "png": png.name, "json": js.name, "title": title,
                    "kind": data["kind"]})

    present = [c for c in PSL_CLASSES if any(r["true_class"] == c for r in records)]
    for cond in config.figures.histograms:
        for cls in present:
            d = histogram_data(records, cond, cls, config.figures.bins)
            save(f"hist_{cond}_{cls}", d, f"Scores of {CLASS_NAMES[cls]} objects, {cond}",
                 plot_histogram)
    grid = []
    classes = (*present, "all")                 # classes without objects are left out
    for corr in config.conditions.corruptions:
        for cls in classes:
            d = severity_data(records, corr, cls, config.conditions.severities, intervals)
            grid.append(d)
            save(f"severity_{corr}_{cls}", d,
                 f"Mean score against severity: {corr}, {CLASS_NAMES[cls]}", plot_severity)
    gdata = {"kind": "grid", "panels": grid}
    save("severity_grid", gdata, "Mean score against severity, every corruption and class",
         lambda d, p, dpi: plot_grid(d["panels"], config.conditions.corruptions, classes, p,
                                     dpi))
    return out
