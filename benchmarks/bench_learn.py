"""Weight-learning benchmark (issue 4): pslc's learners against the reference PSL on
the paper model, trained on generated data of one seed and evaluated on another.

For each learner it reports, on the training data (100x10 by default):

* the learning time in-process (the program is grounded once beforehand; median of
  ``--repeat`` runs), and the load + ground time before it;
* the wall time of ``pslc learn`` as a fresh process (start to learned file written);
* the held-out categorical accuracy (``ISTYPE:1``, argmax of the class per object) of
  MAP inference with the learned weights on the test data (pslc's exact inference).

The reference's figures come from ``tests/fixtures/reference/paper_learning.json`` (its
StructuredPerceptron run on the same split: learned weights, held-out accuracy with its
own ADMM inference, timings); its learned weights are also evaluated with pslc's
inference, so that the learners are compared on the same inference. With
``--reference`` (java and ../shared needed) the reference is run again here.

Data come from the reference's generator (``../shared/tools/refpsl/gen_paper_data.py``)
when it is present, else from ``pslc.data.synthetic`` (then the reference figures are
for other data and are shown for orientation only). Figures only; nothing is asserted.

    python benchmarks/bench_learn.py [--size 100x10] [--repeat 3] [--methods ...] [--reference] [--json]
"""

from __future__ import annotations

import argparse
import hashlib
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
SHARED = ROOT.parent / "shared" / "tools" / "refpsl"
if not SHARED.exists():
    SHARED = Path("/work/shared/tools/refpsl")
GEN = SHARED / "gen_paper_data.py"
REFPSL = SHARED / "refpsl.py"
FIXTURE = ROOT / "tests" / "fixtures" / "reference" / "paper_learning.json"
RULES = ROOT / "rules" / "street" / "paper.psl"
METHODS = ["bilevel-mse", "bilevel-bce", "mle", "mple", "perceptron"]


def generate(out: Path, images: int, objects: int, seed: int) -> str:
    if GEN.exists():
        subprocess.run([sys.executable, str(GEN), "--images", str(images), "--objects", str(objects),
                        "--seed", str(seed), "--out", str(out)], check=True, stdout=subprocess.DEVNULL)
        return "gen_paper_data.py"
    from pslc.data.synthetic import generate_paper_data

    generate_paper_data(out, images, objects, seed)
    return "pslc.data.synthetic"


def sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def accuracy(compiled, weights) -> float:
    from pslc.learn.evaluate import evaluate_solution

    sol = compiled.with_weights(weights).solve()
    return evaluate_solution(sol, category="ISTYPE:1")["categorical_accuracy"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--size", default="100x10")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--methods", nargs="*", default=METHODS)
    ap.add_argument("--reference", action="store_true", help="run the reference again (java)")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    images, objects = (int(v) for v in args.size.split("x"))

    from pslc.api import load
    from pslc.data.load import load_database
    from pslc.learn import LearnConfig, learn
    from pslc.pipeline import compile as compile_program

    tmp = Path(tempfile.mkdtemp(prefix="pslc-bench-learn-"))
    train, test = tmp / "train", tmp / "test"
    source = generate(train, images, objects, 0)
    generate(test, images, objects, 1)

    t0 = time.perf_counter()
    model = load(RULES)
    db = load_database(str(train), model=model, partition="learn").infer
    t1 = time.perf_counter()
    compiled = compile_program(model, db)
    t2 = time.perf_counter()
    test_db = load_database(str(test), model=model).infer
    test_compiled = compile_program(model, test_db)
    rows = []
    initial_acc = accuracy(test_compiled, compiled.weights)
    for method in args.methods:
        times, res = [], None
        for _ in range(args.repeat):
            res = learn(compiled, config=LearnConfig(method=method))
            times.append(res.seconds)
        acc = accuracy(test_compiled, res.weights)
        out = tmp / f"learned-{method}.psl"
        tw = time.perf_counter()
        subprocess.run([sys.executable, "-m", "pslc", "learn", str(RULES), "--data", str(train), "-o", str(out),
                        "--method", method, "-q", "--force"], check=True, stdout=subprocess.DEVNULL)
        wall = time.perf_counter() - tw
        rows.append({"method": method, "learn_s": statistics.median(times), "learn_s_min": min(times),
                     "steps": len(res.history), "map_solves": res.stats.get("map_solves", 0),
                     "stop": res.stop_reason, "cli_wall_s": wall, "heldout_accuracy": acc})

    ref = {}
    if FIXTURE.exists():
        fx = json.loads(FIXTURE.read_text())
        same = GEN.exists() and all(sha(train / k) == v for k, v in fx["data"]["train"]["sha256"].items()) and \
            all(sha(test / k) == v for k, v in fx["data"]["infer"]["sha256"].items())
        run = fx["runs"]["default"]

        def weights_of(r):
            w = np.array([np.nan if x["learned_weight"] is None else x["learned_weight"]
                          for x in sorted(r["learned_weights"], key=lambda x: x["position"])], dtype=float)
            return w if len(w) == len(model.rules) else None

        mapped = weights_of(run)
        others = {name: r for name, r in fx["runs"].items() if name != "default"}
        ref = {"same_data": bool(same), "heldout_accuracy_reference_inference": run["held_out"].get(
            "categorical_accuracy_arg1"), "heldout_accuracy_pslc_inference": accuracy(test_compiled, mapped),
            "learning_s": run["timing"].get("learning_s"), "wall_s": run["timing"].get("wall_s"),
            "other_runs": {name: {"heldout_accuracy_reference_inference": r["held_out"].get("categorical_accuracy_arg1"),
                                  "heldout_accuracy_pslc_inference": accuracy(test_compiled, weights_of(r))
                                  if weights_of(r) is not None else None,
                                  "learning_s": r.get("timing", {}).get("learning_s")}
                           for name, r in others.items()}}
    if args.reference and REFPSL.exists():
        out = tmp / "ref"
        tw = time.perf_counter()
        subprocess.run([sys.executable, str(REFPSL), "learn", str(SHARED / "models" / "paper.psl"), str(train),
                        "--infer-data", str(test), "--category", "ISTYPE:1", "-o", str(out)], check=True,
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        rr = json.loads((out / "result.json").read_text())
        ref["rerun"] = {"wall_s": time.perf_counter() - tw, "metrics": rr.get("metrics"),
                        "timings": rr.get("timings")}

    doc = {"size": args.size, "data": source, "load_s": t1 - t0, "ground_compile_s": t2 - t1,
           "initial_weights_heldout_accuracy": initial_acc, "pslc": rows, "reference": ref}
    if args.json:
        print(json.dumps(doc, indent=2))
        return
    print(f"paper model, train {args.size} seed 0, test seed 1 ({source}); load {t1 - t0:.3f} s, "
          f"ground + compile {t2 - t1:.3f} s (once, before learning)")
    print(f"held-out accuracy with the written weights (pslc inference): {initial_acc:.3f}\n")
    print("| learner | learn s (median) | steps | MAP solves | stop | `pslc learn` wall s | held-out acc |")
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['method']} | {r['learn_s']:.3f} | {r['steps']} | {r['map_solves']} | {r['stop']} | "
              f"{r['cli_wall_s']:.2f} | {r['heldout_accuracy']:.3f} |")
    if ref:
        note = "" if ref["same_data"] else " (other data: orientation only)"
        print(f"\nreference StructuredPerceptron{note}: held-out acc {ref['heldout_accuracy_reference_inference']} "
              f"with its ADMM inference, {ref['heldout_accuracy_pslc_inference']:.3f} with pslc's inference; "
              f"learning {ref['learning_s']} s, wall {ref['wall_s']} s")
        for name, o in ref["other_runs"].items():
            print(f"reference ({name}): held-out acc {o['heldout_accuracy_reference_inference']} (ADMM), "
                  f"{o['heldout_accuracy_pslc_inference']:.3f} (pslc inference); learning {o['learning_s']} s")
        if "rerun" in ref:
            print(f"reference rerun here: wall {ref['rerun']['wall_s']:.1f} s, metrics {ref['rerun']['metrics']}")


if __name__ == "__main__":
    main()
