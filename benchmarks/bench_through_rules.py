"""What training through the rules buys: the experiment with each `network.train_through_rules` arm.

Usage::

    python benchmarks/bench_through_rules.py -o runs/through-rules [--steps 100]
        [--frames-per-step 1] [--severities 1 3 5] [--arms off segmentation map energy]
        [--config FILE] [--quick]

Runs ``pslc experiment`` once per arm into ``OUT/<arm>``, all with one cache
(``OUT/cache``, resumable: rerun the same command after an interruption), so the arms
share the network stage (the start network), the training observations and the learned
weights; ``off`` is the post-hoc baseline, ``segmentation`` the fine-tune with the
segmentation loss alone (same start, frames, steps and seeds), ``map`` and ``energy``
the fine-tunes through the rules. Then prints each arm's wall and CPU seconds and the
comparison of ``python -m pslc.experiment.through_rules_compare`` (the network's mIoU,
mPC, rPC; network and rules + prior object scores with bootstrap intervals, clean and
corrupted; paired differences against the ``off`` arm).
"""

from __future__ import annotations

import argparse
import resource
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # run from a checkout

from pslc.experiment import through_rules_compare as cmp
from pslc.experiment.config import load_config, merge, validate
from pslc.experiment.run import run_experiment


def _cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("-o", "--out", required=True)
    ap.add_argument("--config", help="experiment configuration merged over the preset")
    ap.add_argument("--quick", action="store_true", help="start from the quick preset")
    ap.add_argument("--arms", nargs="+", default=["off", "segmentation", "map", "energy"])
    ap.add_argument("--steps", type=int, default=100)
    ap.add_argument("--frames-per-step", type=int, default=1)
    ap.add_argument("--severities", type=int, nargs="+", default=[1, 3, 5])
    ap.add_argument("--rules-weight", type=float, default=1.0)
    args = ap.parse_args()
    out = Path(args.out)
    base = load_config(args.config, quick=args.quick).model_dump(mode="json")
    base = merge(base, {"conditions": {"severities": args.severities},
                        "figures": {"histograms": ["clean"]},
                        "runtime": {"cache_dir": str((out / "cache").resolve())}})
    folders = []
    for arm in args.arms:
        cfg = validate(merge(base, {"name": f"through-rules-{arm}", "network": {"train_through_rules": {
            "loss": arm, "steps": args.steps, "frames_per_step": args.frames_per_step,
            "rules_weight": args.rules_weight}}}))
        t0, c0 = time.perf_counter(), _cpu()
        res = run_experiment(cfg, out / arm, resume=True, quiet=True,
                             log=lambda s: print(f"  {s}", flush=True))
        print(f"{arm}: {time.perf_counter() - t0:.0f} s wall, {_cpu() - c0:.0f} s CPU; "
              f"stages computed {res.cache.misses()}, cached {res.cache.hits()}", flush=True)
        folders.append(out / arm)
    print()
    print(cmp.format_table(cmp.compare([cmp.read_run(f) for f in folders])))


if __name__ == "__main__":
    main()
