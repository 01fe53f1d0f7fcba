"""The Ray executor against the local one: overhead, per-task cost, and 1 -> 2 workers.

On a real local Ray cluster (``tests/helpers_ray.py``: a head and further node processes
on 127.0.0.1, ``num_cpus=1`` each), in one driver process (start-up excluded):

* per-task cost: the round trip of an empty task, and of one that reads an 8 MB array
  from the object store (put once);
* the paper model at 500 x 20 (the reference's generator when ../shared is present),
  grounded once, solved by blocks (``--blocks split``) and streamed (``--stream``, 0.25 MiB
  batches), with the local executor (1 and 2 forked workers) and with Ray on 1 and on 2
  nodes; objectives compared with the local one-process solve.

Prints a markdown table; figures only, nothing is asserted.

    nice -n 19 python benchmarks/bench_ray.py [--size 500x20] [--repeat 3]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
sys.path.insert(0, str(ROOT / "tests"))

from bench_infer import MODEL, generate


def _noop(shared, k):
    return k


def _touch(shared, k):
    return float(shared[k])


def per_task(ex, n: int = 200) -> tuple[float, float]:
    from pslc.executor import run_map

    list(run_map(_noop, range(8), None, ex))  # workers started
    t0 = time.perf_counter()
    list(run_map(_noop, range(n), None, ex))
    empty = (time.perf_counter() - t0) / n
    big = np.ones(1_000_000)
    t0 = time.perf_counter()
    list(run_map(_touch, range(n), big, ex))
    return empty, (time.perf_counter() - t0) / n


def timed(fn, repeat: int):
    times, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", default="500x20")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    import os

    from helpers_ray import LocalCluster

    import pslc.stream.run as sr
    from pslc.api import load
    from pslc.backend.clarabel_backend import SolverConfig
    from pslc.data.load import load_database
    from pslc.executor import Executor
    from pslc.pipeline import compile as compile_program
    from pslc.stream.partition import detect

    model = load(str(MODEL))
    part, _ = detect(model)
    rows = []
    with tempfile.TemporaryDirectory(prefix="pslc-ray-bench-") as tmp:
        data = Path(tmp) / "data"
        source = generate(args.size, data)
        compiled = compile_program(model, load_database(str(data), model=model).infer)
        n_rules = int(compiled.program.ground_counts().sum())

        def blocks(kind, workers):
            cfg = SolverConfig(blocks="split", threads=workers, executor=kind)
            return compiled.__class__(compiled.program, compiled.inverse, compiled.weights, cfg).solve()

        def stream(kind, workers):
            out = Path(tempfile.mkdtemp(dir=tmp))
            cfg = sr.StreamConfig(batch_bytes=256 << 10, executor=Executor(kind, workers=workers))
            return sr.stream_infer(model, data, out, part, config=cfg)

        base_t, base = timed(lambda: blocks("local", 1), args.repeat)
        load0 = os.getloadavg()[0]
        for kind, nodes_or_workers in (("local", 1), ("local", 2)):
            t, sol = timed(lambda k=kind, w=nodes_or_workers: blocks(k, w), args.repeat)
            ts, doc = timed(lambda k=kind, w=nodes_or_workers: stream(k, w), args.repeat)
            rows.append((kind, nodes_or_workers, t, sol.objective, ts, doc["objective"], sol.blocks, doc["stream"]["batches"],
                         None, None))
        for nodes in (1, 2):
            c = LocalCluster(nodes=nodes, cpus_per_node=1).start()
            try:
                empty, with_array = per_task(Executor("ray"))
                t, sol = timed(lambda n=nodes: blocks("ray", n), args.repeat)
                ts, doc = timed(lambda n=nodes: stream("ray", n), args.repeat)
                rows.append(("ray", nodes, t, sol.objective, ts, doc["objective"], sol.blocks,
                             doc["stream"]["batches"], empty, with_array))
                print(f"ray cluster of {nodes} node(s) started in {c.start_s:.1f} s", file=sys.stderr)
            finally:
                c.stop()
        load1 = os.getloadavg()[0]
    print(f"{args.size} ({source}), {n_rules:,} ground rules; one-process block solve {base_t:.2f} s; "
          f"load average {load0:.1f} -> {load1:.1f}")
    print("| executor | workers / nodes | block solve s | stream end to end s | blocks / batches | "
          "rel. diff (blocks, stream) | per empty task ms | per task reading 8 MB ms |")
    print("|---|---|---|---|---|---|---|---|")
    for kind, w, t, obj, ts, sobj, nb, nbat, empty, arr in rows:
        rd = abs(obj - base.objective) / abs(base.objective)
        rs = abs(sobj - base.objective) / abs(base.objective)
        e = f"{empty * 1e3:.2f}" if empty is not None else "-"
        a = f"{arr * 1e3:.2f}" if arr is not None else "-"
        print(f"| {kind} | {w} | {t:.2f} | {ts:.2f} | {nb} / {nbat} | {rd:.1e}, {rs:.1e} | {e} | {a} |")


if __name__ == "__main__":
    main()
