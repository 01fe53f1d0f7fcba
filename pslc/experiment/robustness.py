"""Robustness measures, computed from the experiment's records and confusion matrices.

The way robustness papers measure: the network's mIoU per condition, its mean under
corruption mPC and the relative rPC = mPC / clean (Michaelis et al. 2019, Kamann &
Rother 2020); and, for the objects, bootstrap 95 % intervals over objects (seeded) and a
paired sign-flip test of rules + prior against the network.

Kept apart from :mod:`pslc.experiment.measure` (the per-frame measures, whose code is
hashed into the cached stages' keys): these run on the records when the outputs are
written, so changing them recomputes no stage.
"""

from __future__ import annotations

import numpy as np

from pslc.experiment.measure import iou_per_class


def present_classes(confusions: dict[str, np.ndarray]) -> list[int]:
    """Class ids with ground-truth pixels in the clean condition (else in any): the
    classes an mIoU averages over (CamVid: its 11 of the 13 group13 classes)."""
    conf = confusions.get("clean")
    if conf is None:
        conf = sum(confusions.values())
    return [int(k) for k in np.flatnonzero(np.asarray(conf).sum(axis=1) > 0)]


def corruption_robustness(confusions: dict[str, np.ndarray]) -> dict:
    """mIoU per condition over the present classes, mPC, rPC, per-class IoU and per-class
    mPC/rPC. Conditions are ``clean`` and ``<corruption>-<severity>``."""
    from pslc.scenes.classes import NAMES

    classes = present_classes(confusions)
    per = {}
    for cond, conf in confusions.items():
        iou = iou_per_class(np.asarray(conf))[classes]
        per[cond] = {"miou": float(np.nanmean(iou)) if np.isfinite(iou).any() else None,
                     "iou": {NAMES[k]: (None if np.isnan(v) else float(v))
                             for k, v in zip(classes, iou)}}
    corrupted = [c for c in per if c != "clean"]
    clean = per.get("clean", {}).get("miou")
    mpc = _nanmean([per[c]["miou"] for c in corrupted])
    by_corr: dict[str, list] = {}
    for c in corrupted:
        by_corr.setdefault(c.rsplit("-", 1)[0], []).append(per[c]["miou"])
    classes_out = {}
    for k in classes:
        name = NAMES[k]
        cl = per.get("clean", {}).get("iou", {}).get(name)
        pc = _nanmean([per[c]["iou"][name] for c in corrupted])
        classes_out[name] = {"clean": cl, "mpc": pc,
                             "rpc": (pc / cl) if (cl and pc is not None) else None}
    return {"classes": [NAMES[k] for k in classes], "conditions": per, "clean": clean,
            "mpc": mpc, "rpc": (mpc / clean) if (clean and mpc is not None) else None,
            "mpc_by_corruption": {k: _nanmean(v) for k, v in by_corr.items()},
            "per_class": classes_out}


def _nanmean(values) -> float | None:
    v = np.asarray([x for x in values if x is not None], np.float64)
    v = v[np.isfinite(v)]
    return float(v.mean()) if v.size else None


def score_matrix(records: list[dict], conditions: list[str], method: str,
                 cls: str = "all") -> np.ndarray:
    """``(objects, conditions)`` true-class scores of ``method`` (NaN where missing); the
    objects (image, object id) of ``cls`` in sorted order, the same in every condition."""
    keys = sorted({(r["image"], r["object"]) for r in records
                   if cls == "all" or r["true_class"] == cls})
    row = {k: i for i, k in enumerate(keys)}
    col = {c: j for j, c in enumerate(conditions)}
    out = np.full((len(keys), len(conditions)), np.nan)
    for r in records:
        i, j = row.get((r["image"], r["object"])), col.get(r["condition"])
        v = r.get(f"{method}_score")
        if i is not None and j is not None and v is not None:
            out[i, j] = float(v)
    return out


def bootstrap_weights(n: int, draws: int, seed: int) -> np.ndarray:
    """``(draws, n)`` multiplicities of a resampling of n objects with replacement."""
    rng = np.random.default_rng([seed, n])
    idx = rng.integers(0, n, (draws, n))
    w = np.zeros((draws, n), np.float64)
    np.add.at(w, (np.repeat(np.arange(draws), n), idx.ravel()), 1.0)
    return w


def weighted_means(m: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Means of each column of ``m`` (NaN ignored) under each row of weights ``w``."""
    ok = np.isfinite(m)
    with np.errstate(invalid="ignore", divide="ignore"):
        return (w @ np.where(ok, m, 0.0)) / (w @ ok.astype(np.float64))


def interval(samples: np.ndarray, level: float = 0.95) -> tuple[float | None, float | None]:
    """Percentile interval of bootstrap samples (NaN samples left out)."""
    s = np.asarray(samples, np.float64)
    s = s[np.isfinite(s)]
    if not s.size:
        return None, None
    a = (1 - level) / 2 * 100
    lo, hi = np.percentile(s, [a, 100 - a])
    return float(lo), float(hi)


def sign_flip_p(d: np.ndarray, draws: int, seed: int) -> float | None:
    """Two-sided p-value of a paired sign-flip (permutation) test that the mean of the
    differences ``d`` (NaN left out) is 0: (1 + #|flipped mean| >= |mean|) / (1 + draws)."""
    d = np.asarray(d, np.float64)
    d = d[np.isfinite(d)]
    if not d.size:
        return None
    obs = abs(d.mean())
    rng = np.random.default_rng([seed, d.size, 7])
    signs = rng.integers(0, 2, (draws, d.size)) * 2.0 - 1.0
    flipped = np.abs(signs @ d) / d.size
    return float((1 + np.sum(flipped >= obs - 1e-12)) / (1 + draws))


def object_intervals(records: list[dict], conditions: list[str], classes: tuple[str, ...],
                     draws: int = 2000, seed: int = 0) -> dict:
    """Mean true-class scores of network / rules / rules + prior per class and condition
    with bootstrap 95 % intervals over objects, and the paired difference rules + prior
    minus network (mean, interval, sign-flip p). ``records`` as in objects.csv."""
    out = {"draws": draws, "seed": seed, "classes": {}}
    for cls in (*classes, "all"):
        mats = {m: score_matrix(records, conditions, m, cls)
                for m in ("network", "rules", "combined")}
        n = mats["network"].shape[0]
        if n == 0:
            continue
        w = bootstrap_weights(n, draws, seed)
        res = {"objects": n, "conditions": {}}
        boots = {m: weighted_means(x, w) for m, x in mats.items()}
        diff = mats["combined"] - mats["network"]
        bd = weighted_means(diff, w)
        for j, cond in enumerate(conditions):
            row = {}
            for m, x in mats.items():
                lo, hi = interval(boots[m][:, j])
                row[m] = {"mean": _nanmean(x[:, j]), "lo": lo, "hi": hi}
            lo, hi = interval(bd[:, j])
            row["combined_minus_network"] = {"mean": _nanmean(diff[:, j]), "lo": lo, "hi": hi,
                                             "p": sign_flip_p(diff[:, j], draws, seed)}
            res["conditions"][cond] = row
        res["_boot"] = {"mats": mats, "boots": boots, "diff": bd}
        out["classes"][cls] = res
    return out


def claims_with_intervals(intervals: dict, conditions: list[str], top: int) -> list[dict]:
    """The paper's three claims per class, each as an estimate with its bootstrap 95 %
    interval (same resampled objects for every quantity of a class):

    * network drop: clean mean minus the mean over the corruptions at severity ``top``;
    * rules drop: the same for the rules alone (the paper: nearly unaffected), and the
      network's drop minus the size of the rules' change (paired; above 0: the rules move
      less than the network drops);
    * rules + prior minus network, averaged over every corrupted condition, with the
      sign-flip p-value of the per-object averages.
    """
    top_cols = [j for j, c in enumerate(conditions) if c.endswith(f"-{top}")]
    corr_cols = [j for j, c in enumerate(conditions) if c != "clean"]
    if "clean" not in conditions or not top_cols:
        return []
    cj = conditions.index("clean")
    out = []
    for cls, res in intervals["classes"].items():
        b = res["_boot"]
        row = {"class": cls, "objects": res["objects"]}
        for m in ("network", "rules", "combined"):
            x = b["mats"][m]
            est = _nanmean(x[:, cj]), _nanmean(np.nanmean(x[:, top_cols], axis=0))
            drop = None if None in est else est[0] - est[1]
            samples = b["boots"][m][:, cj] - np.nanmean(b["boots"][m][:, top_cols], axis=1)
            lo, hi = interval(samples)
            row[f"{m}_drop"] = {"mean": drop, "lo": lo, "hi": hi}
            row[f"_{m}_samples"] = samples
        # "nearly unaffected": the rules move less than the network drops, either way
        gap = row["_network_samples"] - np.abs(row["_rules_samples"])
        lo, hi = interval(gap)
        est = (None if None in (row["network_drop"]["mean"], row["rules_drop"]["mean"])
               else row["network_drop"]["mean"] - abs(row["rules_drop"]["mean"]))
        row["network_minus_rules_drop"] = {"mean": est, "lo": lo, "hi": hi}
        for m in ("network", "rules", "combined"):
            del row[f"_{m}_samples"]
        d = b["mats"]["combined"] - b["mats"]["network"]
        with np.errstate(invalid="ignore"):
            per_obj = np.nanmean(d[:, corr_cols], axis=1) if corr_cols else np.zeros(0)
        lo, hi = interval(np.nanmean(b["diff"][:, corr_cols], axis=1)) if corr_cols else (None,
                                                                                         None)
        row["combined_minus_network"] = {"mean": _nanmean(per_obj), "lo": lo, "hi": hi,
                                         "p": sign_flip_p(per_obj, intervals["draws"],
                                                          intervals["seed"])}
        out.append(row)
    return out


def strip_boot(intervals: dict) -> dict:
    """``intervals`` without the bootstrap arrays (for JSON)."""
    return {**intervals, "classes": {c: {k: v for k, v in r.items() if k != "_boot"}
                                     for c, r in intervals["classes"].items()}}
