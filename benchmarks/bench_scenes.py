#!/usr/bin/env python3
"""Scene benchmarks: feature extraction, corruptions and the generator.

* extraction: oracle objects + depth + all observed atoms of one 1920x1208 frame,
  given its segmentation (the real A2D2 frames when ``../shared`` is there, else a
  generated scene at that size); loading the files is not timed.
* corruptions: brightness, fog, frost, snow at severities 1, 3, 5, per frame, at
  1208x1920 and at 256x512.
* generator: one 256x512 scene (RGB, labels, depth, instances).

Times are the median and the minimum of ``--repeat`` runs of wall-clock time, and
this process's CPU time (which other load on a shared machine does not inflate).

Usage:
    python benchmarks/bench_scenes.py [--repeat 5] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def timed(fn, repeat: int, cpu: bool = False) -> tuple[float, float]:
    """Median and minimum milliseconds (wall clock, or this process's CPU time)."""
    clock = time.process_time if cpu else time.perf_counter
    fn()                                                   # warm-up (imports, caches)
    ts = []
    for _ in range(repeat):
        t = clock()
        fn()
        ts.append((clock() - t) * 1000)
    return statistics.median(ts), min(ts)


def frames_1208():
    shared = Path(os.environ.get("PSLC_SHARED", ROOT / ".." / "shared"))
    a2d2 = shared / "data" / "real" / "a2d2"
    if a2d2.is_dir():
        from pslc.scenes.adapters.a2d2 import A2D2Source

        src = A2D2Source(a2d2)
        return "A2D2 real", [src.load(fid) for fid in src.ids()[:2]]
    from pslc.scenes.generator.render import generate_scenes

    return "generated", generate_scenes(2, seed=0, size=(1208, 1920))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args()
    from pslc.scenes.corruptions import CORRUPTIONS, corrupt
    from pslc.scenes.generator.render import generate_scene
    from pslc.scenes.pipeline import process_frame

    out: dict = {"repeat": args.repeat}
    kind, frames = frames_1208()
    rows = []
    for f in frames:
        res, _ = process_frame(f)
        med, best = timed(lambda f=f: process_frame(f), args.repeat)
        cpu, _ = timed(lambda f=f: process_frame(f), args.repeat, cpu=True)
        rows.append({"frame": f.id, "source": kind, "objects": len(res.objects),
                     "median_ms": round(med, 1), "min_ms": round(best, 1),
                     "cpu_ms": round(cpu, 1)})
    out["extraction_1920x1208"] = rows
    img = frames[0].rgb
    small = generate_scene(0, 0).rgb
    corr = []
    for name in CORRUPTIONS:
        for sev in (1, 3, 5):
            for label, x in (("1208x1920", img), ("256x512", small)):
                med, best = timed(lambda x=x, name=name, sev=sev: corrupt(x, name, sev, seed=1),
                                  max(2, args.repeat // 2))
                corr.append({"corruption": name, "severity": sev, "size": label,
                             "median_ms": round(med, 1), "min_ms": round(best, 1)})
    out["corruptions"] = corr
    i = iter(range(10_000))
    med, best = timed(lambda: generate_scene(1, next(i)), max(10, args.repeat * 4))
    cpu, _ = timed(lambda: generate_scene(1, next(i)), max(10, args.repeat * 4), cpu=True)
    out["generator_256x512"] = {"median_ms": round(med, 1), "min_ms": round(best, 1),
                                "cpu_median_ms": round(cpu, 1)}

    print(f"## Feature extraction per 1920x1208 frame ({kind}, segmentation given)\n")
    print("| frame | objects | wall median ms | wall min ms | CPU ms |\n|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['frame']} | {r['objects']} | {r['median_ms']} | {r['min_ms']} | "
              f"{r['cpu_ms']} |")
    print("\n## Corruptions per frame (ms, median / min)\n")
    print("| corruption | severity | 1208x1920 | 256x512 |\n|---|---|---|---|")
    for k in range(0, len(corr), 2):
        a, b = corr[k], corr[k + 1]
        print(f"| {a['corruption']} | {a['severity']} | {a['median_ms']} / {a['min_ms']} | "
              f"{b['median_ms']} / {b['min_ms']} |")
    g = out["generator_256x512"]
    print(f"\n## Generator: {g['median_ms']} ms median, {g['min_ms']} ms min wall, "
          f"{g['cpu_median_ms']} ms CPU (median) per 256x512 scene")
    if args.json:
        args.json.write_text(json.dumps(out, indent=1) + "\n")


if __name__ == "__main__":
    main()
