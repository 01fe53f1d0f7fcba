"""Peak memory of grounding, chunked (the default) against one piece (issue 13, item 14).

The issue's rule ``1: L(X, K) & L(Y, K) >> T(K)`` with N rows sharing one K (N² bindings),
in two variants: every ``L`` observed at 1 (all N² ground rules are kept: the output is
as large as the join) and 95 % of ``L`` observed at 0 (the body is false there: the join
is N² rows, the output 0.25 % of it). Each run grounds in a fresh process and prints

* the peak traced allocation during ``ground`` (tracemalloc: every numpy array, whether
  its pages were touched or not),
* the growth of the peak resident set during ``ground`` (ru_maxrss, what the machine gave),
* the bytes of the ground program's arrays (the output, which any method must hold),
* the CPU (process) and wall time of ``ground``.

With chunks the memory above the output stays near the chunk size
(``GroundConfig.chunk_bytes``, 64 MiB by default); in one piece it grows with the join.

    python benchmarks/bench_ground_chunks.py --rows 2000 4000
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path

ONE_PIECE = 1 << 50


def _child(rows: int, zeros: bool, chunk_bytes: int, traced: bool) -> dict:
    from pslc.data.database import ObjectDatabase
    from pslc.front import model_from_text
    from pslc.ground.grounder import GroundConfig, ground

    model = model_from_text("1: L(X, K) & L(Y, K) >> T(K) ^2")
    db = ObjectDatabase()
    db.add_observations("L", [(f"x{i}", "k") for i in range(rows)],
                        [0.0 if zeros and i % 20 else 1.0 for i in range(rows)])
    db.add_targets("T", [("k",)])
    cfg = GroundConfig(chunk_bytes=chunk_bytes, max_memory=1 << 42, max_ground_rules=1 << 40)
    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    if traced:
        tracemalloc.start()
    c0, w0 = time.process_time(), time.perf_counter()
    prog = ground(model, db, cfg)
    cpu, wall = time.process_time() - c0, time.perf_counter() - w0
    peak = tracemalloc.get_traced_memory()[1] if traced else None
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024 - rss0
    out = sum(a.nbytes for a in (prog.pot_matrix.data, prog.pot_matrix.indices, prog.pot_matrix.indptr,
                                 prog.pot_constant, prog.pot_rule, prog.pot_power, prog.pot_hinge,
                                 prog.pot_binding, *prog.bindings))
    return {"rules": int(prog.pot_matrix.shape[0]), "traced": peak, "rss": rss, "output": out,
            "cpu": cpu, "wall": wall}


def _run(rows: int, zeros: bool, chunk_bytes: int, traced: bool) -> dict:
    code = (f"import json, sys; sys.path.insert(0, {str(Path(__file__).parent)!r}); "
            f"import bench_ground_chunks as b; "
            f"print(json.dumps(b._child({rows}, {zeros}, {chunk_bytes}, {traced})))")
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rows", type=int, nargs="+", default=[2000, 4000])
    ap.add_argument("--chunk-mib", type=int, default=64)
    args = ap.parse_args()
    mib = 2**20
    print("| N | L at 0 | grounding | ground rules | output MiB | traced peak MiB | peak − output MiB | "
          "RSS growth MiB | CPU s | wall s |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory():
        for rows in args.rows:
            for zeros in (False, True):
                for label, cb in (("one piece", ONE_PIECE), (f"chunks {args.chunk_mib} MiB", args.chunk_mib * mib)):
                    t = _run(rows, zeros, cb, traced=True)
                    r = _run(rows, zeros, cb, traced=False)  # RSS and times without tracemalloc's cost
                    print(f"| {rows:,} | {'95 %' if zeros else 'none'} | {label} | {t['rules']:,} | "
                          f"{t['output'] / mib:.0f} | {t['traced'] / mib:.0f} | "
                          f"{(t['traced'] - t['output']) / mib:.0f} | {r['rss'] / mib:.0f} | "
                          f"{r['cpu']:.2f} | {r['wall']:.2f} |", flush=True)


if __name__ == "__main__":
    main()
