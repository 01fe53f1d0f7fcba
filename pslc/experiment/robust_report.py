"""The robustness part of the report: measures, figures and HTML (issue 15).

* :func:`summarise`: the network's mIoU per condition, mPC and rPC, per-class IoU
  (:func:`pslc.experiment.robustness.corruption_robustness`); the object scores with
  bootstrap 95 % intervals over objects, the paired test of rules + prior against the
  network, and the claims with intervals (:mod:`pslc.experiment.robustness`). Bootstrap:
  :data:`DRAWS` resamples, seeded with ``conditions.seed``.
* :func:`make_figures`: a histogram grid per class over corruptions x severities
  (``histgrid_<class>.png``) and the network's mIoU against severity
  (``miou_severity.png``), each with its data as JSON beside it.
* :func:`html`: the report's sections for them, with the paper's stated values beside ours.
"""

from __future__ import annotations

import html as _html
from pathlib import Path

import numpy as np

from pslc.experiment.figures import save_json, save_png
from pslc.scenes.classes import PSL_CLASSES

DRAWS = 2000
"""Bootstrap resamples of the objects (and sign flips of the paired test)."""
PAPER = {"source": "Adilova et al. 2021, Evaluation: ERFNet on A2D2 (13 classes, 200 epochs)",
         "miou": 0.59, "iou": {"pedestrian": 0.26, "traffic_sign": 0.63,
                               "traffic_signal": 0.63}}
"""What the paper states in numbers (its figures give no values)."""
METHODS = ("network", "rules", "combined")
LABELS = {"network": "network", "rules": "rules", "combined": "rules + prior"}
STYLE = {"network": ("#d62728", "-", "o"), "rules": ("#1f77b4", "--", "s"),
         "combined": ("#2ca02c", ":", "^")}


def summarise(records: list[dict], confusions: dict, config) -> tuple[dict, dict]:
    """(JSON-able robustness summary, intervals with the bootstrap arrays)."""
    from pslc.experiment.robustness import (
        claims_with_intervals,
        corruption_robustness,
        object_intervals,
        strip_boot,
    )

    conds = config.conditions.names()
    classes = tuple(c for c in PSL_CLASSES if any(r["true_class"] == c for r in records))
    iv = object_intervals(records, conds, classes, DRAWS, config.conditions.seed)
    claims = claims_with_intervals(iv, conds, max(config.conditions.severities))
    out = {"network": corruption_robustness(confusions), "objects": strip_boot(iv),
           "claims": claims, "paper": PAPER}
    return out, iv


# ------------------------------------------------------------------- figures ----
def _figure(w: float, h: float, dpi: int):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(w, h), dpi=dpi)
    FigureCanvasAgg(fig)
    return fig


def histgrid_data(records: list[dict], cls: str, config) -> dict:
    """Counts of the true-class scores per method for every condition (one class)."""
    bins = config.figures.bins
    edges = np.linspace(0.0, 1.0, bins + 1)
    panels = {}
    for cond in config.conditions.names():
        sel = [r for r in records if r["condition"] == cond and r["true_class"] == cls]
        panels[cond] = {}
        for m in METHODS:
            v = np.asarray([r[f"{m}_score"] for r in sel if r.get(f"{m}_score") is not None],
                           np.float64)
            v = v[np.isfinite(v)]
            counts, _ = np.histogram(np.clip(v, 0, 1), bins=edges)
            panels[cond][m] = {"counts": counts.tolist(), "n": int(v.size),
                               "mean": float(v.mean()) if v.size else None}
    return {"kind": "histgrid", "class": cls, "bins": edges.round(6).tolist(),
            "corruptions": list(config.conditions.corruptions),
            "severities": list(config.conditions.severities), "panels": panels}


def plot_histgrid(data: dict, path: Path, dpi: int) -> None:
    corrs, sevs = data["corruptions"], data["severities"]
    cols = ["clean", *(str(s) for s in sevs)]
    fig = _figure(1.9 * len(cols) + 0.6, 1.55 * len(corrs) + 0.9, dpi)
    edges = np.asarray(data["bins"])
    handles = {}
    for i, corr in enumerate(corrs):
        for j, col in enumerate(cols):
            cond = "clean" if col == "clean" else f"{corr}-{col}"
            ax = fig.add_subplot(len(corrs), len(cols), i * len(cols) + j + 1)
            text = []
            for m in METHODS:
                d = data["panels"][cond][m]
                colour, ls, _ = STYLE[m]
                handles[m] = ax.stairs(d["counts"], edges, color=colour, linestyle=ls,
                                       linewidth=1.3, label=LABELS[m])
                text.append("–" if d["mean"] is None else f"{d['mean']:.2f}")
            ax.text(0.5, 0.97, " / ".join(text), transform=ax.transAxes, ha="center",
                    va="top", fontsize=6.5)
            ax.set_xlim(0, 1)
            ax.tick_params(labelsize=6)
            if i == 0:
                ax.set_title("clean" if col == "clean" else f"severity {col}", fontsize=8)
            if j == 0:
                ax.set_ylabel(f"{corr}\nobjects", fontsize=7)
            if i == len(corrs) - 1:
                ax.set_xlabel("true-class score", fontsize=7)
    fig.legend([handles[m] for m in METHODS],
               [f"{LABELS[m]}" for m in METHODS], loc="upper center", ncol=3, fontsize=8,
               frameon=False, bbox_to_anchor=(0.5, 1.0))
    fig.suptitle(f"{data['class']}: true-class scores, means network / rules / rules + prior "
                 f"in each panel", fontsize=9, y=0.955)
    fig.tight_layout(rect=(0, 0, 1, 0.93))
    save_png(fig, path)


def miou_data(rob: dict, config) -> dict:
    sevs = list(config.conditions.severities)
    per = rob["conditions"]
    lines = {c: [per.get(f"{c}-{s}", {}).get("miou") for s in sevs]
             for c in config.conditions.corruptions}
    return {"kind": "miou", "severities": [0, *sevs], "clean": rob["clean"], "lines": lines,
            "mpc": rob["mpc"], "rpc": rob["rpc"], "paper_clean": PAPER["miou"]}


def plot_miou(data: dict, path: Path, dpi: int) -> None:
    fig = _figure(6.2, 3.6, dpi)
    ax = fig.add_subplot(1, 1, 1)
    markers = "osD^v"
    for k, (corr, ys) in enumerate(data["lines"].items()):
        y = [data["clean"], *ys]
        ax.plot(data["severities"], [np.nan if v is None else v for v in y],
                marker=markers[k % 5], linewidth=1.4, markersize=4, label=corr)
    if data["mpc"] is not None:
        ax.axhline(data["mpc"], color="#555", linestyle="--", linewidth=1,
                   label=f"mPC {data['mpc']:.3f} (rPC {data['rpc']:.2f})")
    ax.axhline(data["paper_clean"], color="#999", linestyle=":", linewidth=1,
               label=f"paper, clean (A2D2) {data['paper_clean']:.2f}")
    ax.set_xlabel("severity (0 = clean)")
    ax.set_ylabel("network mIoU")
    ax.set_xticks(data["severities"])
    ax.set_ylim(0, 1)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    save_png(fig, path)


def make_figures(folder: Path, records: list[dict], robustness: dict, config) -> list[dict]:
    """Draw the histogram grids and the mIoU curve into ``folder``."""
    dpi = config.figures.dpi
    out = []

    def save(name, data, title, draw):
        png, js = folder / f"{name}.png", folder / f"{name}.json"
        save_json(js, data)
        draw(data, png, dpi)
        out.append({"name": name, "png": png.name, "json": js.name, "title": title,
                    "kind": data["kind"]})

    for cls in PSL_CLASSES:
        if any(r["true_class"] == cls for r in records):
            save(f"histgrid_{cls}", histgrid_data(records, cls, config),
                 f"True-class scores of {cls} objects, every corruption and severity",
                 plot_histgrid)
    save("miou_severity", miou_data(robustness["network"], config),
         "Network mIoU against severity", plot_miou)
    return out


# ---------------------------------------------------------------------- html ----
def _f(v, d: int = 3) -> str:
    if v is None or (isinstance(v, float) and not np.isfinite(v)):
        return "–"
    return f"{v:.{d}f}"


def _ci(d: dict | None, digits: int = 2) -> str:
    if not d or d.get("mean") is None:
        return "–"
    lo, hi = d.get("lo"), d.get("hi")
    band = f" <span class='ci'>[{_f(lo, digits)}, {_f(hi, digits)}]</span>" if lo is not None \
        else ""
    return f"{_f(d['mean'], digits)}{band}"


def _p(p: float | None) -> str:
    if p is None:
        return "–"
    return f"{p:.1e}" if p < 0.001 else f"{p:.3f}"


def _table(header: list[str], rows: list[list[str]], left: int = 1) -> str:
    h = "".join(f"<th class='{'l' if i < left else ''}'>{x}</th>" for i, x in enumerate(header))
    body = "".join("<tr>" + "".join(f"<td class='{'l' if i < left else ''}'>{c}</td>"
                                    for i, c in enumerate(r)) + "</tr>" for r in rows)
    return f"<div class='tw'><table><tr>{h}</tr>{body}</table></div>"


def _verdict(ok: bool | None, yes: str, no: str) -> str:
    if ok is None:
        return "–"
    return f"<span class='ok'>{yes}</span>" if ok else f"<span class='no'>{no}</span>"


def _network_html(rob: dict, config) -> list[str]:
    sevs = list(config.conditions.severities)
    per = rob["conditions"]
    parts = ["<h2>The network under corruption (mPC, rPC)</h2>",
             (f"<p>mIoU over the {len(rob['classes'])} classes with test labels "
             f"({_html.escape(', '.join(rob['classes']))}). mPC: the mean mIoU over every "
             "corruption and severity; rPC = mPC / clean (Michaelis et al. 2019; Kamann &amp; "
             f"Rother 2020). The paper's network: mIoU {PAPER['miou']:.2f} clean on A2D2, "
             "no corrupted mIoU stated. No interval on the mIoU (the confusion matrices "
             "are summed over frames).</p>")]
    rows = [[_html.escape(c), *(_f(per.get(f"{c}-{s}", {}).get("miou")) for s in sevs),
             _f(rob["mpc_by_corruption"].get(c))] for c in config.conditions.corruptions]
    rows.append(["<b>clean</b>", _f(rob["clean"]), *([""] * len(sevs))])
    rows.append(["<b>mPC / rPC</b>", _f(rob["mpc"]), _f(rob["rpc"]), *([""] * (len(sevs) - 1))])
    parts.append(_table(["corruption", *(f"sev {s}" for s in sevs), "mean"], rows))
    crow = []
    for name, d in rob["per_class"].items():
        paper = PAPER["iou"].get(name)
        crow.append([_html.escape(name), _f(d["clean"]), _f(d["mpc"]), _f(d["rpc"], 2),
                     _f(paper, 2) if paper is not None else ""])
    parts.append("<p>Per class: IoU clean, mean over the corrupted conditions (mPC) and "
                 "their ratio (rPC); the paper's IoU where it states one (A2D2; its 0.63 is "
                 "for traffic signs and signals together).</p>")
    parts.append(_table(["class", "IoU clean", "mPC", "rPC", "paper, clean"], crow))
    return parts


def _objects_html(objects: dict, config) -> list[str]:
    top = max(config.conditions.severities)
    conds = ["clean", *(f"{c}-{top}" for c in config.conditions.corruptions)]
    parts = [(f"<h2>Object scores with 95 % intervals</h2><p>Mean score of the true class "
              f"with a bootstrap 95 % interval over objects ({objects['draws']} resamples, "
              f"seed {objects['seed']}).</p>")]
    rows = []
    for cls, res in objects["classes"].items():
        for m in METHODS:
            rows.append([_html.escape(cls) if m == "network" else "", LABELS[m],
                         str(res["objects"]) if m == "network" else "",
                         *(_ci(res["conditions"][c][m]) for c in conds if c in
                           res["conditions"])])
    parts.append(_table(["class", "method", "objects", *conds], rows, left=2))
    prow = []
    for cond in config.conditions.names():
        row = [_html.escape(cond)]
        for cls, res in objects["classes"].items():
            d = res["conditions"][cond]["combined_minus_network"]
            row.append(f"{_ci(d)} p {_p(d['p'])}")
        prow.append(row)
    parts.append("<details><summary>Rules + prior minus network, paired, every condition "
                 "(mean difference of the true-class score, 95 % interval, sign-flip "
                 "p)</summary>")
    parts.append(_table(["condition", *(_html.escape(c) for c in objects["classes"])], prow))
    parts.append("</details>")
    return parts


def _claims_html(claims: list[dict], config) -> list[str]:
    top = max(config.conditions.severities)
    parts = ["<h2>The paper's claims, with intervals</h2>",
             (f"<p>Drop = clean mean minus the mean over the corruptions at severity {top}, "
              "with its 95 % interval over objects. <i>Network drops</i> holds when the "
              "network's interval lies above 0; <i>rules nearly unaffected</i> when the "
              "network's drop minus the size of the rules' change (paired, same resampled "
              "objects) has its interval above 0; <i>rules + prior beat the network</i> when the paired "
              "difference averaged over every corrupted condition has its interval above "
              "0.</p>")]
    rows = []
    for c in claims:
        nd, rd, cd = c["network_drop"], c["rules_drop"], c["combined_minus_network"]
        gap = c["network_minus_rules_drop"]
        drops = None if nd["lo"] is None else nd["lo"] > 0
        steady = None if gap["lo"] is None else gap["lo"] > 0
        beats = None if cd["lo"] is None else cd["lo"] > 0
        rows.append([_html.escape(c["class"]), str(c["objects"]), _ci(nd),
                     _verdict(drops, "holds", "not shown"), _ci(rd), _ci(gap),
                     _verdict(steady, "holds", "not shown"), _ci(c["combined_drop"]),
                     _ci(cd), _p(cd["p"]), _verdict(beats, "holds", "not shown")])
    parts.append(_table(["class", "objects", "network drop", "network drops", "rules drop",
                         "network drop − |rules drop|", "rules nearly unaffected", "rules+prior drop",
                         "rules+prior − network", "p", "rules+prior beat network"], rows))
    return parts


def html(robustness: dict, config, figures: list[dict], img) -> str:
    """The report's robustness sections; ``img(png_name, title)`` embeds a figure."""
    parts = _network_html(robustness["network"], config)
    for f in figures:
        if f["kind"] == "miou":
            parts.append(img(f["png"], f["title"]))
    parts += _claims_html(robustness["claims"], config)
    parts += _objects_html(robustness["objects"], config)
    ex = [f for f in figures if f["kind"] == "example"]
    if ex:
        parts.append("<h2>Example frames</h2><p>The test frames with the most objects, clean "
                     "and at the strongest severity: the image the network saw, its "
                     "prediction, and the oracle objects filled with the class rules + prior "
                     "give them.</p>")
        parts += [img(f["png"], f["title"]) for f in ex]
    grids = [f for f in figures if f["kind"] == "histgrid"]
    if grids:
        parts.append("<h2>Score histograms, every corruption and severity</h2><p>Rows: "
                     "corruptions; columns: clean and severities 1–5. Each panel: the "
                     "true-class scores of the objects (network solid red, rules dashed "
                     "blue, rules + prior dotted green), their means at the top.</p>")
        for f in grids:
            parts.append(img(f["png"], f["title"]))
    return "\n".join(parts)
