"""End-to-end inference benchmark: pslc against the reference PSL, side by side.

For each size (images x objects) it generates the paper-model data (with the
reference's own generator when ../shared is present, else pslc's synthetic
one), then times, each in a fresh process:

* ``pslc infer rules/street/paper.psl --data DIR -o OUT`` (process start to files written),
* ``refpsl.py infer`` (the reference PSL 2.4 via java), when java and ../shared are present.

It prints a markdown table: wall times, their ratio, pslc's phase timings,
grounding rate (ground rules per second of grounding) and peak memory above
start-up per ground rule. Start-up is measured two ways: the peak RSS of the
same command on a trivial input (1 image x 2 objects, 20 ground rules: the
interpreter, the imports, the parser and the solver loaded), and, stricter,
the RSS of a bare import of the modules the command needs (lazily imported
parts such as the parser then count as data). Figures only; nothing is asserted.

    python benchmarks/bench_infer.py --sizes 10x10 100x10 100x30 500x20 [--repeat 3] [--no-reference]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SHARED = Path(os.environ.get("PSLC_SHARED", ROOT.parent / "shared"))
REFPSL = SHARED / "tools" / "refpsl"
MODEL = ROOT / "rules" / "street" / "paper.psl"


def run_measured(cmd: list[str], cwd: Path | None = None) -> tuple[float, int, str]:
    """Run a command; (wall seconds, peak RSS in bytes of the child, stderr)."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    err = proc.stderr.read() if proc.stderr else ""
    code = os.waitstatus_to_exitcode(status)
    if code != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed ({code}):\n{err[-2000:]}")
    return wall, usage.ru_maxrss * 1024, err


def generate(size: str, out: Path, seed: int = 0) -> str:
    n, k = (int(x) for x in size.split("x"))
    gen = REFPSL / "gen_paper_data.py"
    if gen.exists():
        subprocess.run([sys.executable, str(gen), "--images", str(n), "--objects", str(k), "--seed", str(seed),
                        "--out", str(out)], check=True, capture_output=True)
        return "reference generator"
    from pslc.data.synthetic import generate_paper_data

    generate_paper_data(out, n, k, seed=seed)
    return "pslc synthetic"


def import_rss() -> int:
    code = "import pslc.cli.infer, pslc.pipeline, pslc.data.load, clarabel, scipy.sparse"
    _, rss, _ = run_measured([sys.executable, "-c", code])
    return rss


def startup_rss(work: Path) -> int:
    """Peak RSS of ``pslc infer`` on a trivial input (1 image, 2 objects)."""
    data = work / "data-1x2"
    generate("1x2", data)
    return bench_pslc(data, work, 1)["rss"]


def bench_pslc(data: Path, work: Path, repeat: int, extra: tuple[str, ...] = ()) -> dict:
    walls, rss, summary = [], [], None
    for i in range(repeat):
        out = work / f"pslc-{i}"
        shutil.rmtree(out, ignore_errors=True)
        wall, peak, _ = run_measured([sys.executable, "-m", "pslc", "infer", str(MODEL), "--data", str(data),
                                      "-o", str(out), "-q", *extra])
        walls.append(wall)
        rss.append(peak)
        summary = json.loads((out / "summary.json").read_text())
    return {"wall": statistics.median(walls), "rss": max(rss), "summary": summary}


def bench_reference(data: Path, work: Path, repeat: int) -> dict | None:
    if shutil.which("java") is None or not (REFPSL / "refpsl.py").exists():
        return None
    walls, result = [], None
    for i in range(repeat):
        out = work / f"ref-{i}"
        shutil.rmtree(out, ignore_errors=True)
        wall, _, _ = run_measured([sys.executable, str(REFPSL / "refpsl.py"), "infer", str(REFPSL / "models" / "paper.psl"),
                                   str(data), "--category", "ISTYPE:1", "-o", str(out)])
        walls.append(wall)
        result = json.loads((out / "result.json").read_text())
    return {"wall": statistics.median(walls), "result": result}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", nargs="+", default=["10x10", "100x10", "100x30", "500x20"])
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--no-reference", action="store_true")
    ap.add_argument("--pslc-args", default="", help="extra `pslc infer` options, e.g. '--canonical off'")
    args = ap.parse_args()
    rows = []
    with tempfile.TemporaryDirectory(prefix="pslc-bench-") as tmp:
        work = Path(tmp)
        base_import, base = import_rss(), startup_rss(work)
        print(f"start-up RSS: {base / 2**20:.1f} MiB (trivial run), {base_import / 2**20:.1f} MiB (bare import)",
              file=sys.stderr)
        for size in args.sizes:
            data = work / f"data-{size}"
            source = generate(size, data)
            p = bench_pslc(data, work, args.repeat, tuple(args.pslc_args.split()))
            r = None if args.no_reference else bench_reference(data, work, args.repeat)
            s = p["summary"]
            t = s["timings"]
            n = s["ground_rules"]
            row = {
                "size": size, "data": source, "ground_rules": n, "pslc_wall_s": p["wall"],
                "ground_s": t["ground_s"], "solve_s": t["solve_s"], "load_s": t["load_s"],
                "compile_s": t["compile_s"], "ground_rules_per_s": n / max(t["ground_s"], 1e-9),
                "bytes_per_ground_rule": max(p["rss"] - base, 0) / max(n, 1),
                "bytes_per_ground_rule_vs_import": max(p["rss"] - base_import, 0) / max(n, 1),
                "objective": s["objective"],
                "max_violation": s["max_constraint_violation"],
            }
            if r is not None:
                res = r["result"]
                row.update(ref_wall_s=r["wall"], ratio=r["wall"] / p["wall"], ref_objective=res.get("objective"),
                           ref_ground_rules=res.get("ground_rules"))
            rows.append(row)
            print(json.dumps(row), file=sys.stderr)
    print("| size | ground rules | pslc wall s | reference wall s | speed-up | load s | ground s | "
          "compile s | solve s | ground rules/s | bytes/ground rule (trivial run / bare import) | max violation |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        ref = f"{r['ref_wall_s']:.2f}" if "ref_wall_s" in r else "-"
        ratio = f"{r['ratio']:.1f}x" if "ratio" in r else "-"
        print(f"| {r['size']} | {r['ground_rules']:,} | {r['pslc_wall_s']:.2f} | {ref} | {ratio} | "
              f"{r['load_s']:.2f} | {r['ground_s']:.2f} | {r['compile_s']:.2f} | {r['solve_s']:.2f} | "
              f"{r['ground_rules_per_s']:,.0f} | {r['bytes_per_ground_rule']:.0f} / "
              f"{r['bytes_per_ground_rule_vs_import']:.0f} | {r['max_violation']:.1e} |")


if __name__ == "__main__":
    main()
