#!/usr/bin/env python3
"""Experiment benchmark: the whole `pslc experiment` run, stage by stage.

Runs the quick preset (default) or the default experiment (``--default``) into a
fresh folder, then reruns it with ``--resume`` (every stage from the cache), and
prints the wall-clock seconds of each phase (network, train-data, weights, predict,
infer, outputs), the CPU seconds of the process, and the cold and warm totals.

Usage:
    python benchmarks/bench_experiment.py [--default] [--out DIR] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def run(cfg, out: Path, resume: bool) -> dict:
    from pslc.experiment.run import run_experiment

    t_wall, t_cpu = time.perf_counter(), time.process_time()
    res = run_experiment(cfg, out, resume=resume, quiet=True)
    marker = json.loads((out / "experiment.json").read_text())
    return {"wall_s": round(time.perf_counter() - t_wall, 2),
            "cpu_s": round(time.process_time() - t_cpu, 2),
            "phases_s": marker["timings_s"], "stages_cached": res.cache.hits(),
            "stages_computed": res.cache.misses(), "objects": len(res.records)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--default", action="store_true", help="the default experiment (~10 min)")
    ap.add_argument("--out", type=Path, default=None, help="output folder (default: a temp dir)")
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args()

    from pslc.experiment.config import ExperimentConfig

    cfg = ExperimentConfig() if args.default else ExperimentConfig.quick()
    tmp = None
    out = args.out
    if out is None:
        tmp = Path(tempfile.mkdtemp(prefix="bench-experiment-"))
        out = tmp / "out"
    try:
        cold = run(cfg, out, resume=False)
        warm = run(cfg, out, resume=True)
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
    result = {"preset": "default" if args.default else "quick", "cold": cold, "warm": warm}
    print(f"preset {result['preset']}: cold {cold['wall_s']:.1f} s wall "
          f"({cold['cpu_s']:.1f} s CPU), {cold['stages_computed']} stages; "
          f"resume {warm['wall_s']:.1f} s, {warm['stages_cached']} stages from the cache")
    for k, v in cold["phases_s"].items():
        print(f"  {k:12s} {v:8.1f} s")
    if args.json:
        args.json.write_text(json.dumps(result, indent=1) + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()
