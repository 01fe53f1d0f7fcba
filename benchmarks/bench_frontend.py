"""Front-end benchmark (issue 2): parse, resolve and lint of a generated 10,000-rule
file, and the wall time of ``pslc --version``.

    python benchmarks/bench_frontend.py [--rules N] [--repeat R] [--json]

Targets: parse + resolve + lint <= 1.0 s; ``pslc --version`` <= 0.3 s. Each phase is
timed in a fresh state (the parser's shape cache is cleared first, so the
figure includes parsing each rule shape once with lark) and the best of
``--repeat`` runs is printed; the lark parser itself is built before timing
(it is built once per process). ``pslc --version`` and parsing one rule in a new
process (the grammar's on-disk cache warm) are medians of 5 runs, wall and CPU.
``PSLC_BENCH_ROOT=OTHER_CHECKOUT`` times another checkout's pslc on the same input
(``benchmarks/compare.py`` runs two interleaved).
"""

from __future__ import annotations

import argparse
import inspect
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# the pslc to time: this checkout, or another one (``PSLC_BENCH_ROOT``, as
# benchmarks/compare.py sets it), on the same generated input
PSLC_ROOT = Path(os.environ.get("PSLC_BENCH_ROOT") or ROOT).resolve()
sys.path.insert(0, str(PSLC_ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from gen_rules import generate, schema_dict  # noqa: E402


def _schema():
    from pslc.model.schema import PredicateDecl, Schema

    preds = {n.upper(): PredicateDecl(name=n, arity=a, open=o) for n, (a, o) in schema_dict().items()}
    return Schema(predicates=preds, origin="<generated>")


def _lint_fn():
    try:
        from pslc.api import lint_text  # another part of the project
    except Exception:  # noqa: BLE001 - not there yet
        return None
    return lint_text


def _clear_caches() -> None:
    from pslc.syntax import parse as p

    clear = getattr(p, "clear_cache", None)
    if clear is not None:
        clear()


def bench_once(text: str, schema) -> dict:
    from pslc.model.resolve import resolve
    from pslc.source import SourceFile
    from pslc.syntax.parse import parse_source

    _clear_caches()
    out = {}
    c0, t0 = time.process_time(), time.perf_counter()
    program, diags = parse_source(SourceFile("bench.psl", text))
    c1, t1 = time.process_time(), time.perf_counter()
    model, rdiags = resolve(program, schema)
    c2, t2 = time.process_time(), time.perf_counter()
    out["parse"] = t1 - t0
    out["resolve"] = t2 - t1
    out["parse_cpu"] = c1 - c0
    out["resolve_cpu"] = c2 - c1
    out["rules"] = len(program.rules)
    out["model_rules"] = len(model.rules)
    out["errors"] = sum(d.severity.value == "error" for d in diags + rdiags)
    lint_text = _lint_fn()
    if lint_text is not None:
        kwargs = {}
        params = inspect.signature(lint_text).parameters
        if "schema" in params:
            kwargs["schema"] = schema
        if "path" in params:
            kwargs["path"] = "bench.psl"
        _clear_caches()
        c3, t3 = time.process_time(), time.perf_counter()
        lint_text(text, **kwargs)
        c4, t4 = time.process_time(), time.perf_counter()
        # lint_text parses and resolves too: report its own share and the whole
        out["lint_total"] = t4 - t3
        out["lint_total_cpu"] = c4 - c3
        out["lint"] = max(0.0, out["lint_total"] - out["parse"] - out["resolve"])
        out["lint_cpu"] = max(0.0, out["lint_total_cpu"] - out["parse_cpu"] - out["resolve_cpu"])
    out["total"] = out["parse"] + out["resolve"] + out.get("lint", 0.0)
    out["total_cpu"] = out["parse_cpu"] + out["resolve_cpu"] + out.get("lint_cpu", 0.0)
    return out


def _fresh_process(code: list[str], runs: int = 5) -> tuple[float, float]:
    """Median wall and CPU (user + system, the child's own) of ``code`` in a new process."""
    import resource

    env = dict(os.environ)
    env["PYTHONPATH"] = str(PSLC_ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    walls, cpus = [], []
    for _ in range(runs):
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        subprocess.run([sys.executable, *code], check=True, stdout=subprocess.DEVNULL, env=env, cwd=str(PSLC_ROOT))
        walls.append(time.perf_counter() - t0)
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpus.append(after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime)
    return statistics.median(walls), statistics.median(cpus)


def version_time(runs: int = 5) -> tuple[float, float]:
    """``pslc --version`` in a new process: (wall, cpu)."""
    return _fresh_process(["-m", "pslc", "--version"], runs)


FIRST_PARSE = ("from pslc.source import SourceFile; from pslc.syntax.parse import parse_source; "
               "parse_source(SourceFile('x.psl', '1: A(X) & B(X, Y) >> C(Y) ^2'))")


def first_parse_time(runs: int = 5) -> tuple[float, float]:
    """Parsing one rule in a new process (the grammar's on-disk cache warm): (wall, cpu)."""
    _fresh_process(["-c", FIRST_PARSE], 1)  # warms the cache
    return _fresh_process(["-c", FIRST_PARSE], runs)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rules", type=int, default=10_000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)

    text = generate(args.rules)
    schema = _schema()
    from pslc.syntax.grammar import parser

    parser()  # built once per process; not part of the per-file figure
    runs = [bench_once(text, schema) for _ in range(args.repeat)]
    best = {k: min(r[k] for r in runs) for k in runs[0] if isinstance(runs[0][k], float)}
    best.update({k: runs[0][k] for k in ("rules", "model_rules", "errors")})
    best["version"], best["version_cpu"] = version_time()
    best["first_parse"], best["first_parse_cpu"] = first_parse_time()
    best["bytes"] = len(text)
    if args.json:
        print(json.dumps(best, indent=2))
        return 0
    print(f"file: {args.rules} rules, {len(text):,} bytes; {best['rules']} parsed, "
          f"{best['model_rules']} kept, {best['errors']} errors")
    print("           wall      cpu   (best of %d; cpu = process time, steadier on a shared machine)"
          % args.repeat)
    print(f"parse    {best['parse']:7.3f}  {best['parse_cpu']:7.3f} s")
    print(f"resolve  {best['resolve']:7.3f}  {best['resolve_cpu']:7.3f} s")
    if "lint" in best:
        print(f"lint     {best['lint']:7.3f}  {best['lint_cpu']:7.3f} s   "
              f"(lint_text end to end {best['lint_total']:.3f} s wall, {best['lint_total_cpu']:.3f} s cpu)")
    else:
        print("lint       n/a     (pslc.api.lint_text not importable)")
    print(f"total    {best['total']:7.3f}  {best['total_cpu']:7.3f} s   (target <= 1.0 s)")
    print(f"pslc --version {best['version']:5.3f} s wall, {best['version_cpu']:5.3f} s cpu   "
          "(median of 5 new processes, target <= 0.3 s)")
    print(f"first parse    {best['first_parse']:5.3f} s wall, {best['first_parse_cpu']:5.3f} s cpu   "
          "(one rule in a new process, grammar cache warm; median of 5)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
