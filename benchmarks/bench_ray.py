"""The Ray executor against the local one: overhead, per-task cost, and 1 -> 2 workers.

On a real local Ray cluster (``tests/helpers_ray.py``: a head and further node processes
on 127.0.0.1, ``num_cpus=1`` each), in one driver process (start-up excluded):

* per-task cost: the round trip of an empty task, and of one that reads an 8 MB array
  from the object store (put once);
* the paper model at 500 x 20 (the reference's generator when ../shared is present),
  grounded once, solved by blocks (``--blocks split``) and streamed (``--stream``, 0.25 MiB
  batches), with the local executor (1 and 2 forked workers) and with Ray on 1 and on 2
  nodes; objectives compared with the local one-process solve.

Prints a markdown table (wall and CPU seconds, the load average before each figure), Ray's
overhead against the local executor, and the 1 -> 2 worker speed-up with the model
T(N) = s + p / N fitted to it; figures only, nothing is asserted.

    nice -n 19 python benchmarks/bench_ray.py [--size 500x20] [--repeat 3]
"""

from __future__ import annotations

import argparse
import os
import resource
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


def _tree_cpu(roots: list[int]) -> float:
    """User + system seconds of the live processes under ``roots`` (the Ray nodes' workers)."""
    kids: dict[int, list[int]] = {}
    stats: dict[int, list[bytes]] = {}
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                with open(f"/proc/{d}/stat", "rb") as f:
                    st = f.read()
            except OSError:
                continue
            fields = st[st.rfind(b")") + 2:].split()
            stats[int(d)] = fields
            kids.setdefault(int(fields[1]), []).append(int(d))
    tick, total, todo = os.sysconf("SC_CLK_TCK"), 0.0, list(roots)
    while todo:
        pid = todo.pop()
        if pid in stats:
            total += (int(stats[pid][11]) + int(stats[pid][12])) / tick
        todo.extend(kids.get(pid, ()))
    return total


def _cpu(cluster_roots: list[int]) -> float:
    r = resource.getrusage(resource.RUSAGE_SELF)
    c = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime + c.ru_utime + c.ru_stime + _tree_cpu(cluster_roots)


def timed(fn, repeat: int, roots: list[int] | None = None):
    """Median wall time, median CPU time (this process, its reaped children and the
    cluster's processes), the load average before, and the last result."""
    times, cpus, out = [], [], None
    load = os.getloadavg()[0]
    for _ in range(repeat):
        c0, t0 = _cpu(roots or []), time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
        cpus.append(_cpu(roots or []) - c0)
    return statistics.median(times), statistics.median(cpus), load, out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", default="500x20")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    # Ray starts its workers at niceness 15: on a shared machine they would get a fraction of
    # the CPU the local executor's workers get, which is not what the comparison measures
    # (the tests keep Ray's default; with 0 the loopback cluster's scheduler packed the
    # test's six short tasks on one node)
    os.environ.setdefault("RAY_worker_niceness", "0")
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

        base_t, base_cpu, base_load, base = timed(lambda: blocks("local", 1), args.repeat)
        for w in (1, 2):
            b = timed(lambda w=w: blocks("local", w), args.repeat)
            st = timed(lambda w=w: stream("local", w), args.repeat)
            rows.append({"kind": "local", "n": w, "blocks": b, "stream": st, "empty": None, "array": None})
        for nodes in (1, 2):
            c = LocalCluster(nodes=nodes, cpus_per_node=1).start()
            roots = [p.pid for p in c.procs]
            try:
                empty, with_array = per_task(Executor("ray"))
                b = timed(lambda n=nodes: blocks("ray", n), args.repeat, roots)
                st = timed(lambda n=nodes: stream("ray", n), args.repeat, roots)
                rows.append({"kind": "ray", "n": nodes, "blocks": b, "stream": st, "empty": empty,
                             "array": with_array, "start_s": c.start_s})
            finally:
                c.stop()
    report(args, source, n_rules, (base_t, base_cpu, base_load, base), rows)


def report(args, source, n_rules, base, rows) -> None:
    base_t, base_cpu, base_load, base_sol = base
    print(f"{args.size} ({source}), {n_rules:,} ground rules; one-process block solve {base_t:.2f} s wall, "
          f"{base_cpu:.2f} s CPU (load average {base_load:.1f}); medians of {args.repeat}")
    print("| executor | workers / nodes | block solve s wall / CPU | stream end to end s wall / CPU | "
          "load avg | blocks / batches | rel. diff (blocks, stream) | per empty task ms | per task reading 8 MB ms |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        (bt, bc, bl, sol), (st, sc, sl, doc) = r["blocks"], r["stream"]
        rd = abs(sol.objective - base_sol.objective) / abs(base_sol.objective)
        rs = abs(doc["objective"] - base_sol.objective) / abs(base_sol.objective)
        e = f"{r['empty'] * 1e3:.2f}" if r["empty"] is not None else "-"
        a = f"{r['array'] * 1e3:.2f}" if r["array"] is not None else "-"
        print(f"| {r['kind']} | {r['n']} | {bt:.2f} / {bc:.2f} | {st:.2f} / {sc:.2f} | {bl:.1f}, {sl:.1f} | "
              f"{sol.blocks} / {doc['stream']['batches']} | {rd:.1e}, {rs:.1e} | {e} | {a} |")
    by = {(r["kind"], r["n"]): r for r in rows}
    print()
    print("Ray against the local executor (same number of workers; + is slower):")
    for n in (1, 2):
        lo, ra = by[("local", n)], by[("ray", n)]
        for what in ("blocks", "stream"):
            lw, lc = lo[what][0], lo[what][1]
            rw, rc = ra[what][0], ra[what][1]
            print(f"  {what:6s} {n} worker(s): wall {100 * (rw / lw - 1):+.1f} %, CPU {100 * (rc / lc - 1):+.1f} % "
                  f"(load {lo[what][2]:.1f} / {ra[what][2]:.1f})")
    print()
    print("Scaling 1 -> 2 workers and the model T(N) = s + p / N + tasks * t_task (s: the driver's serial "
          "part, p: the parallel part, fitted from the 1- and 2-worker wall times):")
    for kind in ("local", "ray"):
        for what in ("blocks", "stream"):
            t1, t2 = by[(kind, 1)][what][0], by[(kind, 2)][what][0]
            p = max(0.0, 2 * (t1 - t2))
            s = max(0.0, t1 - p)
            model = ", ".join(f"N={n}: {s + p / n:.2f} s" for n in (4, 8, 16))
            print(f"  {kind:5s} {what:6s}: speed-up {t1 / t2:.2f}x; s = {s:.2f} s, p = {p:.2f} s; {model}")


if __name__ == "__main__":
    main()
