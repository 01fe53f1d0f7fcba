"""The comparison of experiment runs that differ only in ``network.train_through_rules``.

``python -m pslc.experiment.through_rules_compare BASE RUN...`` reads the output folders
of finished runs (``objects.csv``, ``summary.json``) and prints, per run: the network's
mIoU clean, mPC and rPC, and for network / rules + prior the mean true-class score over
the objects, clean and averaged over the corrupted conditions, each with a bootstrap 95 %
interval over objects; then every run against ``BASE`` (paired over the same objects):
the difference of the means, its interval and a sign-flip p-value
(:mod:`pslc.experiment.robustness`). The runs must have the same test objects.
"""

from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path

import numpy as np

from pslc.experiment.robustness import (
    bootstrap_weights,
    interval,
    score_matrix,
    sign_flip_p,
    weighted_means,
)

METHODS = ("network", "combined")
LABEL = {"network": "network", "combined": "rules + prior"}


def read_run(folder: str | Path) -> dict:
    """A finished run: its name, robustness summary, conditions and object records."""
    folder = Path(folder)
    summary = json.loads((folder / "summary.json").read_text(encoding="utf-8"))
    with open(folder / "objects.csv", encoding="utf-8", newline="") as fh:
        records = list(csv.DictReader(fh))
    conds = list(dict.fromkeys(r["condition"] for r in records))
    tr = (summary.get("info", {}).get("network", {}) or {}).get("through_rules")
    return {"folder": str(folder), "name": folder.name, "summary": summary, "records": records,
            "conditions": conds, "through_rules": tr}


def _columns(records, conds, method: str) -> np.ndarray:
    """``(objects, 2)``: the true-class score clean, and its mean over the corrupted conditions."""
    m = score_matrix(records, conds, method)
    corrupted = [j for j, c in enumerate(conds) if c != "clean"]
    clean = m[:, conds.index("clean")] if "clean" in conds else np.full(len(m), np.nan)
    with np.errstate(invalid="ignore"):
        corr = np.nanmean(m[:, corrupted], axis=1) if corrupted else np.full(len(m), np.nan)
    return np.stack([clean, corr], axis=1)


def compare(runs: list[dict], draws: int = 2000, seed: int = 0) -> dict:
    """Per run and against ``runs[0]``: network robustness and object scores with intervals."""
    base = runs[0]
    keys = sorted({(r["image"], r["object"]) for r in base["records"]})
    out = {"draws": draws, "seed": seed, "objects": len(keys), "runs": []}
    w = bootstrap_weights(len(keys), draws, seed)
    cols0 = {m: _columns(base["records"], base["conditions"], m) for m in METHODS}
    for run in runs:
        mine = sorted({(r["image"], r["object"]) for r in run["records"]})
        if mine != keys or run["conditions"] != base["conditions"]:
            raise ValueError(f"{run['folder']}: other test objects or conditions than {base['folder']}")
        rob = run["summary"]["robustness"]["network"]
        row = {"name": run["name"], "loss": (run["through_rules"] or {}).get("loss", "off"),
               "miou_clean": rob.get("clean"), "mpc": rob.get("mpc"), "rpc": rob.get("rpc"),
               "scores": {}, "vs_base": {}}
        for m in METHODS:
            cols = _columns(run["records"], run["conditions"], m)
            boots = weighted_means(cols, w)
            diff = cols - cols0[m]
            bd = weighted_means(diff, w)
            row["scores"][m] = {part: {"mean": float(np.nanmean(cols[:, j])),
                                       "ci": interval(boots[:, j])}
                                for j, part in enumerate(("clean", "corrupted"))}
            row["vs_base"][m] = {part: {"mean": float(np.nanmean(diff[:, j])), "ci": interval(bd[:, j]),
                                        "p": sign_flip_p(diff[:, j], draws, seed)}
                                 for j, part in enumerate(("clean", "corrupted"))}
        out["runs"].append(row)
    return out


def _ci(d: dict) -> str:
    lo, hi = d["ci"]
    return f"{d['mean']:.3f} [{lo:.3f}, {hi:.3f}]" if lo is not None else f"{d['mean']:.3f}"


def format_table(result: dict) -> str:
    """The comparison as Markdown tables (what ``main`` prints)."""
    lines = [(f"{result['objects']} test objects; 95 % bootstrap intervals over objects "
             f"({result['draws']} resamples, seed {result['seed']}); corrupted = the mean over "
             "every corruption and severity"), "",
             ("| run | loss | mIoU clean | mPC | rPC | network clean | network corrupted "
             "| rules + prior clean | rules + prior corrupted |"), "|---|---|---|---|---|---|---|---|---|"]
    for r in result["runs"]:
        s = r["scores"]
        lines.append(f"| {r['name']} | {r['loss']} | {r['miou_clean']:.3f} | {r['mpc']:.3f} | {r['rpc']:.3f} "
                     f"| {_ci(s['network']['clean'])} | {_ci(s['network']['corrupted'])} "
                     f"| {_ci(s['combined']['clean'])} | {_ci(s['combined']['corrupted'])} |")
    base = result["runs"][0]["name"]
    lines += ["", f"Paired differences against {base} (mean [95 % interval], sign-flip p):", "",
              "| run | network clean | network corrupted | rules + prior clean | rules + prior corrupted |",
              "|---|---|---|---|---|"]
    for r in result["runs"][1:]:
        v = r["vs_base"]
        cells = [f"{_ci(v[m][p])}, p {v[m][p]['p']:.3g}" for m in METHODS for p in ("clean", "corrupted")]
        lines.append(f"| {r['name']} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("runs", nargs="+", help="output folders of finished runs; the first is the base")
    ap.add_argument("--draws", type=int, default=2000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", help="also write the numbers to this file")
    args = ap.parse_args(argv)
    result = compare([read_run(r) for r in args.runs], args.draws, args.seed)
    print(format_table(result))
    if args.json:
        from pslc.outputs import write_atomic

        write_atomic(args.json, json.dumps(result, indent=1) + "\n", what="comparison")


if __name__ == "__main__":  # pragma: no cover
    main()
