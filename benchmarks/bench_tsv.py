"""Data-reader benchmark: ``pslc.data.tsv.parse_table`` (the TSV reader, on the hot path
of every ``infer``) and ``pslc.data.rows.table_from_rows`` (Python rows).

    python benchmarks/bench_tsv.py [--rows N] [--repeat R] [--json]

Inputs are generated in memory with a fixed seed: a clean observations file (two
arguments and a value), a targets file (two arguments, no value) and an observations
file where one line in a hundred is wrong (a missing column, a value outside [0, 1], a
word for a value; the errors are capped as in the CLI), then the first ``N // 10`` rows
of the first as Python tuples. Each line ends with a hash of the output (columns,
values, lines, diagnostics), so two versions can be shown to agree. Each figure is the best of ``--repeat`` runs of CPU time
(``time.process_time``, this process) with its wall time beside it. The script imports
``pslc`` from wherever ``sys.path`` finds it, so ``PYTHONPATH=OTHER_CHECKOUT python
benchmarks/bench_tsv.py`` times another version of the readers on the same inputs.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import random
import time


def _inputs(n: int) -> dict[str, tuple[bytes, str]]:
    rnd = random.Random(0)
    people = [f"person{i}" for i in range(max(2, n // 20))]
    obs = b"".join(f"{rnd.choice(people)}\t{rnd.choice(people)}\t{rnd.random():.4f}\n".encode() for _ in range(n))
    targets = b"".join(f"{rnd.choice(people)}\t{rnd.choice(people)}\n".encode() for _ in range(n))
    lines = obs.splitlines(keepends=True)
    for i in range(0, len(lines), 100):
        lines[i] = [b"lonely\n", b"a\tb\t1.5\n", b"a\tb\tmaybe\n"][(i // 100) % 3]
    return {"observations": (obs, "observations"), "targets": (targets, "targets"),
            "with errors": (b"".join(lines), "observations")}


def _digest(table) -> str:
    """A hash of what the reader returned (columns, values, lines, diagnostics), to show two
    versions agree."""
    h = hashlib.sha256()
    for c in table.columns:
        h.update(repr(c.tolist()).encode())
    h.update(repr(None if table.values is None else table.values.tolist()).encode())
    h.update(repr(table.lines.tolist()).encode())
    for d in table.diagnostics:
        h.update(repr((d.code, d.message, d.line, d.column, d.help)).encode())
    return h.hexdigest()[:12]


def _best(fn, repeat: int) -> tuple[float, float]:
    best_cpu, best_wall = float("inf"), float("inf")
    for _ in range(repeat):
        c0, w0 = time.process_time(), time.perf_counter()
        fn()
        best_cpu = min(best_cpu, time.process_time() - c0)
        best_wall = min(best_wall, time.perf_counter() - w0)
    return best_cpu, best_wall


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rows", type=int, default=500_000)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()

    import pslc
    from pslc.data.rows import table_from_rows
    from pslc.data.tsv import parse_table

    figures = {}
    for name, (data, partition) in _inputs(args.rows).items():
        table = parse_table(data, "bench.tsv", 2, partition)
        cpu, wall = _best(lambda d=data, p=partition: parse_table(d, "bench.tsv", 2, p), args.repeat)
        figures[f"parse_table {name}"] = {"cpu_s": cpu, "wall_s": wall, "rows": len(table.lines),
                                          "diagnostics": len(table.diagnostics), "digest": _digest(table)}
    rows = [tuple(line.split("\t")[:2]) + (float(line.split("\t")[2]),)
            for line in _inputs(args.rows // 10)["observations"][0].decode().splitlines()]
    table = table_from_rows(rows, 2, "observations", label="<bench>")
    cpu, wall = _best(lambda: table_from_rows(rows, 2, "observations", label="<bench>"), args.repeat)
    figures["table_from_rows"] = {"cpu_s": cpu, "wall_s": wall, "rows": len(table.lines),
                                  "diagnostics": len(table.diagnostics), "digest": _digest(table)}
    if args.json:
        print(json.dumps({"pslc": pslc.__file__, "rows": args.rows, "figures": figures}))
        return
    print(f"pslc from {pslc.__file__}; {args.rows:,} rows per file, best of {args.repeat}")
    for name, f in figures.items():
        print(f"  {name:28s} {f['cpu_s'] * 1000:8.1f} ms CPU  {f['wall_s'] * 1000:8.1f} ms wall  "
              f"({f['rows']:,} rows, {f['diagnostics']} diagnostics, output {f['digest']})")


if __name__ == "__main__":
    main()
