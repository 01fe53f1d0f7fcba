"""The self-contained HTML report: figures embedded as base64, tables, weights, config."""

from __future__ import annotations

import base64
import html
from pathlib import Path

import numpy as np

from pslc.scenes.classes import PSL_CLASSES

KEY_CONDITIONS = ("clean", "brightness-5", "frost-5")

CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,Roboto,sans-serif;margin:2em auto;
max-width:1300px;color:#222;line-height:1.45;padding:0 1em}
h1{font-size:1.6em}h2{margin-top:2em;border-bottom:1px solid #ddd;padding-bottom:.2em}
table{border-collapse:collapse;margin:.8em 0;font-size:.88em}
th,td{border:1px solid #ccc;padding:.25em .55em;text-align:right}
th{background:#f4f4f4}td.l,th.l{text-align:left}
.ok{color:#18794e;font-weight:600}.no{color:#b42318;font-weight:600}
img{max-width:100%;border:1px solid #eee;margin:.4em 0}
.figs{display:grid;grid-template-columns:repeat(auto-fill,minmax(340px,1fr));gap:.6em}
pre{background:#f7f7f7;padding:.8em;overflow-x:auto;font-size:.8em}
.small{font-size:.85em;color:#555}
.tw{overflow-x:auto;max-width:100%}td{white-space:nowrap}td code{white-space:normal}
th{white-space:normal;vertical-align:bottom}
.ci{color:#666;font-size:.85em}details{margin:.6em 0}summary{cursor:pointer}
.gate{border:3px solid #b42318;background:#fef3f2;color:#7a271a;padding:.8em 1.1em;margin:1em 0;
border-radius:6px}.gate h2{margin-top:0;border:0;color:#b42318}
"""


def _f(v, digits: int = 3) -> str:
    if v is None:
        return "–"
    if isinstance(v, (float, np.floating)):
        return "–" if np.isnan(v) else f"{v:.{digits}f}"
    return html.escape(str(v))


def _table(header: list[str], rows: list[list], left: int = 1) -> str:
    h = "".join(f"<th class='{'l' if i < left else ''}'>{html.escape(x)}</th>"
                for i, x in enumerate(header))
    body = []
    for r in rows:
        body.append("<tr>" + "".join(f"<td class='{'l' if i < left else ''}'>{c}</td>"
                                     for i, c in enumerate(r)) + "</tr>")
    return f"<div class='tw'><table><tr>{h}</tr>{''.join(body)}</table></div>"


def _img(path: Path, alt: str) -> str:
    data = base64.b64encode(path.read_bytes()).decode("ascii")
    return f"<img alt='{html.escape(alt)}' src='data:image/png;base64,{data}'>"


def _yes(b: bool) -> str:
    return "<span class='ok'>yes</span>" if b else "<span class='no'>no</span>"


def gate_box(gate: dict | None) -> str:
    """The red warning box shown at the top of the report when the network is below the
    quality gate ("" when it passed or was not checked)."""
    if not gate or gate.get("passed", True):
        return ""
    items = "".join(f"<li>{html.escape(t)}</li>" for t in gate["failures"])
    return ("<div class='gate' id='quality-gate'><h2>Warning: the network is below the quality "
            "gate</h2><ul>" + items + "</ul><p>The comparison below is of rules with a network "
            "that has not learned its classes well enough; it does not test the paper's claim. "
            "Train longer (<code>network.train.max_steps</code>) or lower "
            "<code>network.quality</code> deliberately.</p></div>")


def write_report(path: Path, config, summary: dict, fig_dir: Path) -> None:
    """The HTML report, section by section, written in one step (pslc.outputs.write_atomic)."""
    from pslc.outputs import write_atomic

    def img(png: str, title: str) -> str:
        return _img(fig_dir / png, title)

    parts = [_head(config, summary), gate_box(summary.get("quality")),
             _comparison(config, summary), _figures(config, summary, img),
             _every_condition(summary), _network(summary), _weights(config, summary),
             _run(config, summary)]
    write_atomic(path, "\n".join(p for p in parts if p), what="report")


def _head(config, summary: dict) -> str:
    info = summary["info"]
    return (f"<!doctype html><html><head><meta charset='utf-8'>"
            f"<title>pslc experiment: {html.escape(config.name)}</title>"
            f"<style>{CSS}</style></head><body>"
            f"<h1>Plants don't walk on the street: rules vs network under corruptions"
            f"</h1><p class='small'>pslc experiment <b>{html.escape(config.name)}</b>; "
            f"{info['train_frames']} training and {info['test_frames']} test frames "
            f"({html.escape(config.data.train.source)} / "
            f"{html.escape(config.data.test.source)}); "
            f"{sum(summary['objects_per_class'].values())} test objects "
            f"({', '.join(f'{c}: {n}' for c, n in summary['objects_per_class'].items())})"
            f"; {summary['timings_s'].get('total', 0):.0f} s to compute.</p>")


def _comparison(config, summary: dict) -> str:
    """The paper's comparison at the key conditions, and the claims checked per class."""
    by = {(r["condition"], r["class"]): r for r in summary["summary"]}
    parts = ["<h2>The paper's comparison</h2>"
             "<p>Mean score of the objects' true class. <b>Network</b>: the fraction of "
             "the object's pixels the network predicts as its class. <b>Rules</b>: the MAP "
             "value of ISTYPE(object, class) with the learned rules alone, on features "
             "measured from the network's prediction of the (corrupted) image. "
             "<b>Rules + prior</b>: the same with the rule PRIOR(O, C, I) &gt;&gt; "
             "ISTYPE(O, C, I) added, PRIOR being "
             + ("the fraction of the object's pixels the network predicts as the class"
                if config.rules.prior_method == "fraction" else
                "the network's mean probability of the class inside the object")
             + f" (weight {config.rules.prior_weight:g}).</p>"]
    rows = []
    for cls in (*PSL_CLASSES, "all"):
        row = [html.escape(cls)]
        for cond in KEY_CONDITIONS:
            r = by.get((cond, cls))
            row += [_f(r[f"{m}_mean"]) if r else "–" for m in ("network", "rules", "combined")]
        rows.append(row)
    top = "<tr><th class='l'></th>" + "".join(f"<th colspan='3'>{html.escape(c)}</th>"
                                              for c in KEY_CONDITIONS) + "</tr>"
    header = ["class"] + [m for _ in KEY_CONDITIONS for m in ("network", "rules", "rules+prior")]
    parts.append(_table(header, rows).replace("<table>", "<table>" + top, 1))
    crow = [[html.escape(c["class"]), str(c["objects"]), _f(c["network_drop"]),
             _f(c["rules_drop"]), _f(c["combined_drop"]), _yes(c["network_drops"]),
             _yes(c["rules_nearly_unaffected"]), html.escape(c["combined_beats_network"]),
             _yes(c["combined_beats_network_majority"])] for c in summary["claims"]]
    parts.append("<p>The claims, checked per class: drop = clean mean minus the mean over the "
                 f"corruptions at severity {max(config.conditions.severities)}. "
                 "<i>Rules nearly unaffected</i>: the rules drop by less than half the "
                 "network's drop (or by under 0.02). <i>Rules + prior beat the network</i>: in "
                 "how many corrupted conditions its mean is higher.</p>")
    parts.append(_table(["class", "objects", "network drop", "rules drop", "rules+prior drop",
                         "network drops", "rules nearly unaffected",
                         "rules+prior > network", "in most conditions"], crow))
    return "".join(parts)


def _figures(config, summary: dict, img) -> str:
    """The robustness sections, the severity grid, the histograms and the curves."""
    figs = summary["figures"]
    parts = []
    if summary.get("robustness"):
        from pslc.experiment import robust_report

        parts.append(robust_report.html(summary["robustness"], config,
                                        figs + list(summary["info"].get("examples") or []),
                                        img))
    grid = [f for f in figs if f["name"] == "severity_grid"]
    if grid:
        parts.append("<h2>Mean score against severity (Fig. 5 and appendix)</h2>")
        parts.append(img(grid[0]["png"], grid[0]["title"]))
    parts.append("<h2>Score histograms (Fig. 4 and appendix)</h2>")
    parts += [f"<h3>{html.escape(f['title'])}</h3>" + img(f["png"], f["title"])
              for f in figs if f["kind"] == "histogram"]
    parts.append("<h2>Per corruption and class</h2><div class='figs'>")
    parts += [img(f["png"], f["title"]) for f in figs if f["kind"] == "severity"]
    parts.append("</div>")
    return "".join(parts)


def _every_condition(summary: dict) -> str:
    rows = [[html.escape(r["condition"]), html.escape(r["class"]), str(r["objects"]),
             *(_f(r[f"{m}_mean"]) for m in ("network", "rules", "combined")),
             *(_f(r[f"{m}_wrong_mean"]) for m in ("network", "rules", "combined")),
             *(_f(r[f"{m}_accuracy"]) for m in ("network", "rules", "combined"))]
            for r in summary["summary"]]
    return ("<h2>Every condition</h2><p>Means of the true class's score, the mean score "
            "of the wrong classes, and the accuracy (argmax over the three classes = true "
            "class; for the network, an object none of whose pixels is predicted as an "
            "object class counts as wrong).</p>"
            + _table(["condition", "class", "objects", "network", "rules", "rules+prior",
                      "network wrong", "rules wrong", "rules+prior wrong", "network acc",
                      "rules acc", "rules+prior acc"], rows, left=2))


def _network(summary: dict) -> str:
    """The network's training facts, its learning curve and its IoU per condition."""
    seg = summary["segmentation"]
    net = summary["info"]["network"]
    meta = net.get("meta") or {}
    parts = ["<h2>The network</h2>", "<p>" + html.escape(
        f"source: {net['source']}; width {meta.get('width')}, input {meta.get('input_size')}, "
        f"{meta.get('n_params')} parameters, {meta.get('steps')} steps "
        f"({meta.get('epochs_completed')} full epochs) in "
        f"{_f(meta.get('seconds'), 0)} s on {meta.get('device')}, final loss "
        f"{_f(meta.get('final_loss'))}" if meta else f"source: {net['source']}") + "</p>"]
    parts.append(learning_curve(net))
    names = [k[4:] for k in seg[0] if k.startswith("iou_")] if seg else []
    srows = [[html.escape(s["condition"]), _f(s["miou"]), _f(s["pixel_accuracy"]),
              *(_f(s[f"iou_{n}"], 2) for n in names)] for s in seg]
    parts.append(_table(["condition", "mIoU", "pixel acc"] + names, srows))
    return "".join(parts)


def learning_curve(net: dict, rows: int = 12) -> str:
    """The validation curve of a resumable training (about ``rows`` rows: evenly spaced
    epochs, the best one and the last one), or "" without one."""
    curve = net.get("curve") or []
    if not curve:
        return ""
    best = (net.get("best") or {}).get("step")
    keep = set(range(0, len(curve), max(1, len(curve) // rows))) | {len(curve) - 1}
    keep |= {i for i, v in enumerate(curve) if v["step"] == best}
    cols = [c for c in ("pedestrian", "traffic_sign", "car", "road", "sky")
            if c in (curve[0].get("iou") or {})]
    body = [[str(v["step"]) + (" (best)" if v["step"] == best else ""), _f(v["epoch"], 1),
             _f(v["miou"]), *(_f(v["iou"].get(c)) for c in cols), _f(v.get("seconds"), 0)]
            for i, v in enumerate(curve) if i in keep]
    return ("<p>Learning curve (validation split, every epoch; the network is the best "
            f"step, {best}):</p>"
            + _table(["step", "epoch", "val mIoU", *(f"{c} IoU" for c in cols), "seconds"],
                     body))


def _weights(config, summary: dict) -> str:
    w = summary["info"]["weights"]
    parts = [(f"<h2>Rule weights</h2><p>Learned on the training split with ground-truth "
             f"observations: {html.escape(str(w['backend']))}, {w['steps']} steps, "
             f"{_f(w['seconds'], 1)} s. The rules + prior model uses the same weights and "
             f"weight {config.rules.prior_weight:g} on its two PRIOR rules.</p>")]
    wrows = [[str(i + 1), f"<code>{html.escape(' '.join(t.split()))}</code>", _f(a, 4),
              _f(b, 4)] for i, (t, a, b) in enumerate(zip(w["rules"], w["initial"],
                                                          w["weights"]))]
    parts.append(_table(["#", "rule", "initial", "learned"], wrows, left=2))
    hist = w.get("history") or []
    if hist:
        shown = hist[:: max(1, len(hist) // 8)]
        if shown[-1] is not hist[-1]:
            shown.append(hist[-1])
        parts.append("<p class='small'>Learning (every few steps): the objective and how "
                     "far the weights moved.</p>")
        parts.append(_table(["step", "loss", "weight movement"],
                            [[str(h.get("step")), _f(h.get("loss"), 4),
                              _f(h.get("movement"), 4)] for h in shown]))
    return "".join(parts)


def _run(config, summary: dict) -> str:
    from pslc.experiment.config import dump_yaml

    st = summary["stages"]
    return (f"<h2>Run</h2><p>{summary['stages_computed']} stage(s) computed, "
            f"{summary['stages_cached']} loaded from the cache.</p>"
            + _table(["stage", "key", "cached", "seconds"],
                     [[html.escape(s["stage"]), f"<code>{s['key']}</code>",
                       "yes" if s["cached"] else "no", _f(s["seconds"], 1)] for s in st])
            + _table(["phase", "seconds"], [[html.escape(k), _f(v, 1)]
                                            for k, v in summary["timings_s"].items()])
            + "<h2>Configuration</h2><pre>" + html.escape(dump_yaml(config)) + "</pre>"
            "<p class='small'>Numbers: objects.csv, scores.csv, summary.csv, "
            "segmentation.csv, weights.csv, summary.json; each figure's data is the "
            ".json beside its PNG in figures/.</p></body></html>")
