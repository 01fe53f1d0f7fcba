"""Every number of the experiment as CSV and JSON, and the aggregates the figures show.

Files (in the output folder):

``objects.csv``       one row per (condition, object): the network's fraction of the
                      object's pixels predicted as each class (``network_<c>``), its mean
                      probability of each class (``prob_<c>``, the prior), the MAP value
                      of ISTYPE for each class with the rules alone (``rules_<c>``) and
                      with the prior (``combined_<c>``); ``network_score``,
                      ``rules_score``, ``combined_score`` are those of the true class.
``scores.csv``        the same in long form: one row per (condition, object, class) with
                      ``right`` = whether the class is the object's true class.
``summary.csv``       mean scores (and accuracy: argmax = true class) per condition and
                      true class (``all`` = every object).
``segmentation.csv``  the network's IoU per class and condition, and the mIoU.
``weights.csv``       every rule with its initial and learned weight.
``summary.json``      all aggregates, the paper-claim checks, network and learning facts.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np

from pslc.scenes.classes import NAMES, PSL_CLASSES

METHODS = ("network", "rules", "combined")
SCORE_COLUMNS = ("condition", "corruption", "severity", "image", "object", "true_class",
                 "class", "right", "network", "rules", "combined")
SUMMARY_COLUMNS = ("condition", "corruption", "severity", "class", "objects",
                   "network_mean", "rules_mean", "combined_mean",
                   "network_wrong_mean", "rules_wrong_mean", "combined_wrong_mean",
                   "network_accuracy", "rules_accuracy", "combined_accuracy")


def object_columns() -> list[str]:
    cols = ["condition", "corruption", "severity", "image", "object", "true_class", "pixels"]
    for m in ("network", "prob", "rules", "combined"):
        cols += [f"{m}_{c}" for c in PSL_CLASSES]
    cols += ["network_score", "rules_score", "combined_score",
             "network_pred", "rules_pred", "combined_pred"]
    return cols


def _argmax(rec: dict, method: str) -> str:
    vals = [rec.get(f"{method}_{c}", float("nan")) for c in PSL_CLASSES]
    if all(v is None or np.isnan(v) for v in vals):
        return ""
    if method == "network" and max(vals) <= 0:
        return "none"          # no pixel of the object predicted as any object class
    return PSL_CLASSES[int(np.nanargmax(np.asarray(vals, dtype=np.float64)))]


def complete(records: list[dict]) -> list[dict]:
    """Add the true-class scores and the argmax predictions to each object record."""
    out = []
    for r in records:
        r = dict(r)
        for m in ("rules", "combined"):
            for c in PSL_CLASSES:
                r.setdefault(f"{m}_{c}", float("nan"))
        for m in METHODS:
            r[f"{m}_score"] = r[f"{m}_{r['true_class']}"]
            r[f"{m}_pred"] = _argmax(r, m)
        out.append(r)
    return out


def long_rows(records: list[dict]) -> list[dict]:
    rows = []
    for r in records:
        for c in PSL_CLASSES:
            rows.append({"condition": r["condition"], "corruption": r["corruption"],
                         "severity": r["severity"], "image": r["image"], "object": r["object"],
                         "true_class": r["true_class"], "class": c,
                         "right": int(c == r["true_class"]),
                         **{m: r[f"{m}_{c}"] for m in METHODS}})
    return rows


def _mean(values) -> float:
    v = np.asarray([x for x in values if x is not None and not np.isnan(x)], dtype=np.float64)
    return float(v.mean()) if v.size else float("nan")


def aggregate(records: list[dict], conditions: list[str]) -> list[dict]:
    """Mean scores per condition and true class (and ``all``)."""
    from pslc.experiment.config import parse_condition

    out = []
    for cond in conditions:
        corr, sev = parse_condition(cond)
        recs = [r for r in records if r["condition"] == cond]
        for cls in (*PSL_CLASSES, "all"):
            sel = [r for r in recs if cls == "all" or r["true_class"] == cls]
            row = {"condition": cond, "corruption": corr, "severity": sev, "class": cls,
                   "objects": len(sel)}
            for m in METHODS:
                row[f"{m}_mean"] = _mean(r[f"{m}_score"] for r in sel)
                row[f"{m}_wrong_mean"] = _mean(r[f"{m}_{c}"] for r in sel for c in PSL_CLASSES
                                               if c != r["true_class"])
                row[f"{m}_accuracy"] = (float(np.mean([r[f"{m}_pred"] == r["true_class"]
                                                       for r in sel])) if sel else float("nan"))
            out.append(row)
    return out


def segmentation_rows(confusions: dict[str, np.ndarray]) -> list[dict]:
    from pslc.experiment.measure import iou_per_class

    rows = []
    for cond, conf in confusions.items():
        iou = iou_per_class(conf)
        row = {"condition": cond, "miou": float(np.nanmean(iou)) if np.isfinite(iou).any()
               else float("nan"),
               "pixel_accuracy": float(np.trace(conf) / max(conf.sum(), 1))}
        for name, v in zip(NAMES, iou):
            row[f"iou_{name}"] = float(v)
        rows.append(row)
    return rows


OBJECT_SEGMENTS = {"ped": "pedestrian", "tr_sign": "traffic_sign", "tr_signal": "traffic_signal"}


def quality_gate(seg: list[dict], gate) -> dict:
    """Whether the network reaches ``gate`` (a QualityGate) on the clean test split.

    Returns ``{"passed", "failures": [text...], "clean_miou", "object_iou": {class: iou},
    "min_miou", "min_object_iou"}``; a NaN IoU (a class absent from the test split) fails."""
    clean = next((r for r in seg if r["condition"] == "clean"), None)
    failures: list[str] = []
    miou = clean["miou"] if clean else float("nan")
    ious = {c: (clean.get(f"iou_{n}", float("nan")) if clean else float("nan"))
            for c, n in OBJECT_SEGMENTS.items()
            if c in getattr(gate, "object_classes", OBJECT_SEGMENTS)}
    if clean is None:
        failures.append("the conditions do not include `clean`, so the gate cannot be checked")
    else:
        if gate.min_miou is not None and not miou >= gate.min_miou:
            failures.append(f"clean mIoU {miou:.3f} is below {gate.min_miou:g}")
        if gate.min_object_iou is not None:
            for c, v in ious.items():
                if not v >= gate.min_object_iou:
                    failures.append(f"clean IoU of {OBJECT_SEGMENTS[c].replace('_', ' ')} "
                                    f"{v:.3f} is below {gate.min_object_iou:g}")
    return {"passed": not failures, "failures": failures, "clean_miou": miou,
            "object_iou": ious, "min_miou": gate.min_miou, "min_object_iou": gate.min_object_iou}


def _fmt(v):
    if isinstance(v, float):
        return "" if np.isnan(v) else f"{v:.6g}"
    if isinstance(v, bool):
        return int(v)
    return v


def write_csv(path: Path, rows: list[dict], columns) -> None:
    """Write a table in one step (pslc.outputs.write_atomic)."""
    import io

    from pslc.outputs import write_atomic

    fh = io.StringIO(newline="")
    w = csv.DictWriter(fh, fieldnames=list(columns), extrasaction="ignore")
    w.writeheader()
    for r in rows:
        w.writerow({k: _fmt(r.get(k)) for k in columns})
    write_atomic(path, fh.getvalue(), what="table")


# ------------------------------------------------------------------ the claims ----
def claims(summary_rows: list[dict], config) -> list[dict]:
    """Check the paper's three claims on the measured means (per object class).

    1. Rules are nearly unaffected by corruptions: the rules' mean score falls by
       less than half as much as the network's from clean to the strongest severity
       (averaged over the corruptions).
    2. The network's score drops under corruption (by at least 0.05 at the strongest).
    3. Rules + prior beat the network alone: the combined mean exceeds the network's
       in most corrupted conditions (and on average).
    """
    by = {(r["condition"], r["class"]): r for r in summary_rows}
    top = max(config.conditions.severities)
    corrs = list(config.conditions.corruptions)
    out = []
    for cls in (*PSL_CLASSES, "all"):
        clean = by.get(("clean", cls))
        if clean is None or not clean["objects"]:
            continue
        sev = [by[(f"{c}-{top}", cls)] for c in corrs if (f"{c}-{top}", cls) in by]
        if not sev:
            continue
        d_net = clean["network_mean"] - _mean(r["network_mean"] for r in sev)
        d_rules = clean["rules_mean"] - _mean(r["rules_mean"] for r in sev)
        d_comb = clean["combined_mean"] - _mean(r["combined_mean"] for r in sev)
        corrupted = [r for (cond, c), r in by.items() if c == cls and cond != "clean"]
        wins = sum(r["combined_mean"] > r["network_mean"] for r in corrupted)
        out.append({
            "class": cls, "objects": clean["objects"], "severity": top,
            "network_clean": clean["network_mean"], "rules_clean": clean["rules_mean"],
            "combined_clean": clean["combined_mean"],
            "network_drop": d_net, "rules_drop": d_rules, "combined_drop": d_comb,
            "network_drops": bool(d_net >= 0.05),
            "rules_nearly_unaffected": bool(abs(d_rules) < 0.5 * max(d_net, 1e-9)
                                            or abs(d_rules) < 0.02),
            "combined_beats_network": f"{wins}/{len(corrupted)}",
            "combined_beats_network_majority": bool(wins * 2 > len(corrupted)),
            "combined_beats_network_clean": bool(clean["combined_mean"] >
                                                 clean["network_mean"]),
        })
    return out


# -------------------------------------------------------------------- writing ----
def write_all(out: Path, config, records: list[dict], confusions: dict, info: dict, cache,
              timings: dict) -> dict:
    """Write every table, the figures and the report; returns the summary dict."""
    from pslc.experiment import figures, report
    from pslc.outputs import write_atomic

    records = complete(records)
    conds = config.conditions.names()
    write_csv(out / "objects.csv", records, object_columns())
    write_csv(out / "scores.csv", long_rows(records), SCORE_COLUMNS)
    summ = aggregate(records, conds)
    write_csv(out / "summary.csv", summ, SUMMARY_COLUMNS)
    seg = segmentation_rows(confusions)
    seg_cols = ["condition", "miou", "pixel_accuracy"] + [f"iou_{n}" for n in NAMES]
    write_csv(out / "segmentation.csv", seg, seg_cols)
    w = info["weights"]
    wrows = [{"rule": i + 1, "initial": a, "learned": b, "text": " ".join(t.split())}
             for i, (t, a, b) in enumerate(zip(w["rules"], w["initial"], w["weights"]))]
    for r in wrows:
        for k in ("initial", "learned"):
            r[k] = float("nan") if r[k] is None else r[k]
    write_csv(out / "weights.csv", wrows, ("rule", "initial", "learned", "text"))
    if w.get("learned_text"):
        write_atomic(out / "learned.psl", w["learned_text"], what="learned rules")
    checks = claims(summ, config)
    gate = quality_gate(seg, config.network.quality)
    fig_dir = out / "figures"
    fig_dir.mkdir(exist_ok=True)
    for old in fig_dir.glob("*"):
        if old.suffix in (".png", ".json"):
            old.unlink()
    from pslc.experiment import robust_report

    robust, intervals = robust_report.summarise(records, confusions, config)
    figs = figures.make_all(fig_dir, records, config, intervals)
    figs += robust_report.make_figures(fig_dir, records, robust, config)
    summary = {"summary": summ, "segmentation": seg, "claims": checks, "quality": gate,
               "figures": figs,
               "info": info, "timings_s": {k: round(v, 2) for k, v in timings.items()},
               "robustness": robust,
               "stages": cache.summary(), "stages_cached": cache.hits(),
               "stages_computed": cache.misses(),
               "objects_per_class": {c: sum(1 for r in records if r["condition"] == "clean"
                                            and r["true_class"] == c) for c in PSL_CLASSES}}
    write_atomic(out / "summary.json", json.dumps(_jsonable(summary), indent=1) + "\n",
                 what="summary")
    report.write_report(out / "report.html", config, summary, fig_dir)
    return summary


def _jsonable(obj):
    if isinstance(obj, dict):
        return {k: _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, float) and np.isnan(obj):
        return None
    if isinstance(obj, np.generic):
        return obj.item()
    return obj
