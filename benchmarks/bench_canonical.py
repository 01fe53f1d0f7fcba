"""What the canonical optimum costs (issue 13 item 10): ``pslc infer`` with
``--canonical on`` (the default) against ``--canonical off``, end to end, each in a
fresh process, the two alternating so that machine load hits both alike.

Prints, per size, the median wall time, CPU time (user + system of the ``pslc infer``
process and its block-solving workers, from ``getrusage(RUSAGE_CHILDREN)``: what machine
load does not inflate) and solve time of each, the relative cost of both, and
the speed-up against the reference PSL's wall time at that size (the figures of
docs/benchmarks.md, measured the same way: 27.25 s at 100x30 and 62.63 s at 500x20).
Figures only; nothing is asserted.

    python benchmarks/bench_canonical.py --sizes 100x30 --repeat 5
"""

from __future__ import annotations

import argparse
import json
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_infer import MODEL, generate

REFERENCE_WALL_S = {"100x30": 27.25, "500x20": 62.63, "100x10": 3.17, "10x10": 1.42}


def _children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def run(data: Path, out: Path, canonical: str) -> tuple[float, float, dict]:
    shutil.rmtree(out, ignore_errors=True)
    c0, t0 = _children_cpu(), time.perf_counter()
    subprocess.run([sys.executable, "-m", "pslc", "infer", str(MODEL), "--data", str(data), "-o", str(out),
                    "-q", "--canonical", canonical], check=True)
    wall, cpu = time.perf_counter() - t0, _children_cpu() - c0
    return wall, cpu, json.loads((out / "summary.json").read_text())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", nargs="+", default=["100x30"])
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    print("| size | off wall s | on wall s | wall cost | off CPU s | on CPU s | CPU cost | off solve s | "
          "on solve s | objective off / on | speed-up vs reference (on, wall) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory(prefix="pslc-canon-") as tmp:
        for size in args.sizes:
            data = Path(tmp) / f"data-{size}"
            generate(size, data)
            walls: dict[str, list[float]] = {"off": [], "on": []}
            cpus: dict[str, list[float]] = {"off": [], "on": []}
            solves: dict[str, list[float]] = {"off": [], "on": []}
            objective = {}
            for _ in range(args.repeat):
                for mode in ("off", "on"):
                    wall, cpu, s = run(data, Path(tmp) / f"out-{mode}", mode)
                    walls[mode].append(wall)
                    cpus[mode].append(cpu)
                    solves[mode].append(s["timings"]["solve_s"])
                    objective[mode] = s["objective"]
            w = {m: statistics.median(v) for m, v in walls.items()}
            c = {m: statistics.median(v) for m, v in cpus.items()}
            sv = {m: statistics.median(v) for m, v in solves.items()}
            ref = REFERENCE_WALL_S.get(size)
            speedup = f"{ref / w['on']:.1f}x" if ref else "-"
            print(f"| {size} | {w['off']:.2f} | {w['on']:.2f} | {100 * (w['on'] / w['off'] - 1):+.0f} % | "
                  f"{c['off']:.2f} | {c['on']:.2f} | {100 * (c['on'] / c['off'] - 1):+.0f} % | "
                  f"{sv['off']:.2f} | {sv['on']:.2f} | {objective['off']:.9g} / {objective['on']:.9g} | "
                  f"{speedup} |", flush=True)
            print(json.dumps({"size": size, "walls": walls, "cpus": cpus, "solves": solves}), file=sys.stderr)


if __name__ == "__main__":
    main()
