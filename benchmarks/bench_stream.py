"""Streaming inference against the in-memory path: memory and speed as the data grow.

For each size (images x objects) it generates the paper-model data (the reference's
generator when ../shared is present, as in bench_infer.py; else pslc's synthetic one),
then runs, each in a fresh process and under the same conditions:

* ``pslc infer rules/street/paper.psl --data DIR -o OUT`` (in memory), unless ``--no-memory-path``
  or the size is above ``--memory-max-images``,
* ``pslc infer ... --stream`` (batches of partitions; ``--batch-mb``, ``--workers``).

Memory is the peak, sampled every 20 ms in one run, of the whole process tree (the
command and its worker processes) in two measures: the sum of RSS (counts pages the workers
share with their parent once per process, an upper bound) and the sum of PSS
(shared pages divided among the processes that share them: what the tree really
holds). Rate = ground rules / end-to-end wall time (process start to files written); CPU s = user +
system time of the process and its workers (a figure that machine load changes less); both
the best of ``--timing-runs`` further runs that nothing samples (reading /proc every 20 ms
takes a good part of a core from a 2-core machine: 26.2 s sampled against 17.3 s unwatched
for 5,000x30 on 17 Dec).
The load average is printed before and after each run (the machine may be shared).
It prints a markdown table, and with ``--plot PNG`` draws peak memory against images.
Figures only; nothing is asserted.

    nice -n 19 python benchmarks/bench_stream.py --sizes 500x30 2000x30 5000x30 --memory-max-images 2000 \\
        --plot docs/stream-memory.png
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))

from bench_infer import MODEL, generate

PSLC = [sys.executable, "-c", ("import importlib.util, sys; from pslc.cli import main; sys.argv[0] = 'pslc'; "
                               "sys.exit(main())")]


def _children() -> dict[int, list[int]]:
    kids: dict[int, list[int]] = {}
    for d in os.listdir("/proc"):
        if not d.isdigit():
            continue
        try:
            with open(f"/proc/{d}/stat", "rb") as f:
                stat = f.read()
        except OSError:
            continue
        ppid = int(stat[stat.rfind(b")") + 2:].split()[1])
        kids.setdefault(ppid, []).append(int(d))
    return kids


def _tree(pid: int) -> list[int]:
    kids, out, todo = _children(), [], [pid]
    while todo:
        p = todo.pop()
        out.append(p)
        todo.extend(kids.get(p, ()))
    return out


def _mem(pid: int) -> tuple[int, int]:
    """(RSS, PSS) in bytes of one process (0 when it is gone)."""
    try:
        with open(f"/proc/{pid}/smaps_rollup") as f:
            rss = pss = 0
            for line in f:
                if line.startswith("Rss:"):
                    rss = int(line.split()[1]) * 1024
                elif line.startswith("Pss:"):
                    pss = int(line.split()[1]) * 1024
            return rss, pss
    except OSError:
        return 0, 0


def run_timed(cmd: list[str]) -> dict:
    """Run ``cmd`` with nothing watching it: wall and CPU seconds of the process and its workers."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    err = proc.stderr.read() if proc.stderr else ""
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    if os.waitstatus_to_exitcode(status) != 0:
        raise RuntimeError(f"{' '.join(cmd[-8:])} failed:\n{err[-3000:]}")
    return {"wall": wall, "cpu": usage.ru_utime + usage.ru_stime}


def run_sampled(cmd: list[str]) -> dict:
    """Run ``cmd``; wall time and the peak RSS / PSS sums of its process tree (sampling reads
    /proc every 20 ms, which takes CPU from a 2-core machine: time with :func:`run_timed`)."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    peak = {"rss": 0, "pss": 0, "procs": 0}
    stop = threading.Event()

    def sample():
        while not stop.is_set():
            pids = _tree(proc.pid)
            mems = [_mem(p) for p in pids]
            peak["rss"] = max(peak["rss"], sum(m[0] for m in mems))
            peak["pss"] = max(peak["pss"], sum(m[1] for m in mems))
            peak["procs"] = max(peak["procs"], sum(1 for m in mems if m[0]))
            stop.wait(0.02)

    th = threading.Thread(target=sample, daemon=True)
    th.start()
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    stop.set()
    th.join()
    err = proc.stderr.read() if proc.stderr else ""
    if os.waitstatus_to_exitcode(status) != 0:
        raise RuntimeError(f"{' '.join(cmd[-8:])} failed:\n{err[-3000:]}")
    return {"wall": wall, "rss": peak["rss"], "pss": peak["pss"], "procs": peak["procs"],
            "maxrss": usage.ru_maxrss * 1024, "cpu": usage.ru_utime + usage.ru_stime}


def bench(data: Path, out: Path, stream: bool, args) -> dict:
    shutil.rmtree(out, ignore_errors=True)
    cmd = PSLC + ["infer", str(MODEL), "--data", str(data), "-o", str(out), "-q"]
    if stream:
        cmd += ["--stream", "--batch-mb", str(args.batch_mb)]
    load0 = os.getloadavg()[0]
    r = run_sampled(cmd)
    r["sampled_wall"], r["sampled_cpu"] = r["wall"], r["cpu"]
    for _ in range(args.timing_runs):  # the rate from runs nothing watches (the best of them)
        shutil.rmtree(out, ignore_errors=True)
        t = run_timed(cmd)
        r["wall"], r["cpu"] = min(r["wall"], t["wall"]), min(r["cpu"], t["cpu"])
    r["load"] = (load0, os.getloadavg()[0])
    s = json.loads((out / "summary.json").read_text())
    r.update(ground_rules=s["ground_rules"], objective=s["objective"], rate=s["ground_rules"] / r["wall"],
             cpu_rate=s["ground_rules"] / r["cpu"],
             batches=s.get("stream", {}).get("batches"), timings=s["timings"])
    return r


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", nargs="+", default=["500x30", "2000x30", "5000x30"])
    ap.add_argument("--memory-max-images", type=int, default=2000, help="in-memory runs up to this size")
    ap.add_argument("--no-memory-path", action="store_true")
    ap.add_argument("--batch-mb", type=float, default=1.0)
    ap.add_argument("--timing-runs", type=int, default=2,
                    help="runs without memory sampling per path; wall and CPU are the best of them")
    ap.add_argument("--plot", default=None, help="write the memory curve to this PNG")
    ap.add_argument("--json", default=None, help="also write the rows as JSON here")
    ap.add_argument("--from", dest="sources", nargs="+", default=None, metavar="JSON",
                    help="no runs: table and plot from earlier --json files (rows of one size merged, "
                         "later files' paths winning)")
    args = ap.parse_args()
    rows = merged(args.sources) if args.sources else run_all(args)
    report(rows, args)


def merged(paths: list[str]) -> list[dict]:
    by_size: dict[str, dict] = {}
    for p in paths:
        for r in json.loads(Path(p).read_text()):
            by_size.setdefault(r["size"], {}).update(r)
    rows = sorted(by_size.values(), key=lambda r: r["images"])
    for r in rows:
        if "memory" in r and "stream" in r:
            a, b = r["memory"]["objective"], r["stream"]["objective"]
            r["objective_rel_diff"] = abs(a - b) / max(abs(a), 1e-300)
    return rows


def run_all(args) -> list[dict]:
    rows = []
    with tempfile.TemporaryDirectory(prefix="pslc-stream-bench-") as tmp:
        work = Path(tmp)
        for size in args.sizes:
            n = int(size.split("x")[0])
            data = work / f"data-{size}"
            source = generate(size, data)
            row = {"size": size, "images": n, "data": source,
                   "data_mb": sum(f.stat().st_size for f in data.iterdir()) / 2**20}
            row["stream"] = bench(data, work / "out-stream", True, args)
            if not args.no_memory_path and n <= args.memory_max_images:
                row["memory"] = bench(data, work / "out-memory", False, args)
                a, b = row["memory"]["objective"], row["stream"]["objective"]
                row["objective_rel_diff"] = abs(a - b) / max(abs(a), 1e-300)
            rows.append(row)
            print(json.dumps(row), file=sys.stderr, flush=True)
            shutil.rmtree(data, ignore_errors=True)
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1) + "\n")
    return rows


def report(rows: list[dict], args) -> None:
    mib = 2**20
    print("| size | data MiB | ground rules | path | wall s | ground rules/s (wall) | CPU s | ground rules per CPU s | "
          "peak PSS MiB (tree) | peak RSS MiB (tree, sum) | processes | batches | load avg before/after | objective | "
          "rel. diff |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        for path in ("memory", "stream"):
            if path not in r:
                continue
            m = r[path]
            diff = f"{r['objective_rel_diff']:.1e}" if "objective_rel_diff" in r and path == "stream" else ""
            print(f"| {r['size']} | {r['data_mb']:.1f} | {m['ground_rules']:,} | {path} | {m['wall']:.2f} | "
                  f"{m['rate']:,.0f} | {m['cpu']:.2f} | {m['cpu_rate']:,.0f} | {m['pss'] / mib:.0f} | {m['rss'] / mib:.0f} | {m['procs']} | "
                  f"{m['batches'] or '-'} | {m['load'][0]:.1f} / {m['load'][1]:.1f} | {m['objective']:.10g} | {diff} |")
    print()
    print("Where the time goes (seconds; the batches' stages summed over the workers, so they add up to more "
          "than the wall time when two run at once):")
    print()
    print("| size | path | spill (driver + workers, wall) | load | ground | compile | solve | total (wall) |")
    print("|---|---|---|---|---|---|---|---|")
    for r in rows:
        for path in ("memory", "stream"):
            t = r.get(path, {}).get("timings")
            if not t:
                continue
            if path == "stream":
                cells = [t.get("spill_s"), t.get("batches_load_s"), t.get("batches_ground_s"),
                         t.get("batches_compile_s"), t.get("batches_solve_s"), t.get("total_s")]
            else:
                cells = [None, t.get("load_s"), t.get("ground_s"), t.get("compile_s"), t.get("solve_s"),
                         t.get("total_s")]
            print(f"| {r['size']} | {path} | " + " | ".join("-" if c is None else f"{c:.2f}" for c in cells) + " |")
    if args.plot:
        plot(rows, Path(args.plot))


def plot(rows: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.0), dpi=120)
    for key, label, style in (("memory", "in memory", "o-"), ("stream", "--stream", "s-")):
        pts = [(r["images"], r[key]["pss"] / 2**20) for r in rows if key in r]
        if pts:
            ax.plot(*zip(*pts), style, label=f"{label} (PSS of the process tree)")
    pts = [(r["images"], r["stream"]["rss"] / 2**20) for r in rows if "stream" in r]
    if pts:
        ax.plot(*zip(*pts), "s:", alpha=0.6, label="--stream (RSS summed over processes)")
    ax.axhline(300, color="grey", lw=0.8, ls="--")
    ax.set_xlabel("images (30 objects each)")
    ax.set_ylabel("peak memory, MiB")
    ax.set_title("pslc infer, paper model: peak memory against data size", fontsize=10)
    ax.set_ylim(bottom=0)
    ax.legend(fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)


if __name__ == "__main__":
    main()
