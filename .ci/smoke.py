"""Smoke test of an installed pslc: real CLI commands, each in its own process.

Run it with the Python of a fresh virtual environment that has the wheel installed, from a
folder OUTSIDE the checkout (it refuses to run inside one), so that nothing can lean on the
source tree or on what a test runner happened to import:

    python .ci/smoke.py WORKDIR

Each command must exit as expected and print no "internal error". Exits 1 on the first failure,
naming the command and showing its output.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

WORK = Path(sys.argv[1] if len(sys.argv) > 1 else ".").resolve()
PSLC = [str(Path(sys.executable).with_name("pslc"))]
ran = 0


def run(*args: str, expect: int = 0, stdin: str | None = None) -> str:
    global ran
    cmd = PSLC + list(args)
    t0 = time.perf_counter()
    p = subprocess.run(cmd, cwd=WORK, capture_output=True, text=True, input=stdin,
                       env={**os.environ, "PYTHONWARNINGS": "default"})
    out = p.stdout + p.stderr
    dt = time.perf_counter() - t0
    bad = p.returncode != expect or "internal error" in out or "Traceback" in out
    print(f"{'FAIL' if bad else 'ok  '} {dt:6.1f} s  exit {p.returncode}  pslc {' '.join(args)}", flush=True)
    if bad:
        print(out[-4000:])
        print(f"smoke: expected exit {expect}", file=sys.stderr)
        sys.exit(1)
    ran += 1
    return out


def main() -> None:
    here = Path(__file__).resolve().parents[1]
    if WORK.is_relative_to(here):
        sys.exit(f"smoke: run from a folder outside the checkout, not {WORK}")
    if WORK.exists():
        shutil.rmtree(WORK)
    WORK.mkdir(parents=True)

    assert "0." in run("--version")
    run("--help")
    # The shipped rule files, named without a path, copied out of the installed package.
    listing = run("rules")
    assert "street/paper" in listing, listing
    run("rules", "copy", "street/paper", "street/prior", "examples/social", "-o", "rules")
    run("rules", "copy", "street/paper", "-o", "rules", expect=1)   # never overwrites
    assert (WORK / "rules" / "paper.psl").is_file() and (WORK / "rules" / "paper.schema.toml").is_file()

    run("lint", "rules/paper.psl")
    run("lint", "rules/social.psl", "--format", "concise")
    run("fmt", "--check", "rules/social.psl")
    (WORK / "broken.psl").write_text("1.0: Knows(A, B) & >> Knows(B, A)\n")
    out = run("lint", "broken.psl", expect=1)
    assert "broken.psl:1:" in out, out
    run("rule", "PSL201")
    assert "guide" in run("docs")
    assert "PSL" in run("docs", "language")
    run("docs", "no-such-page", expect=1)

    run("example", "-o", "data", "--images", "20", "--objects", "6")
    run("infer", "rules/paper.psl", "--data", "data", "-o", "out")
    assert (WORK / "out" / "ISTYPE.tsv").is_file()
    run("compile", "rules/paper.psl", "--data", "data", "--to", "cvxpy", "-o", "prog/prog.py")
    run("audit", "rules/paper.psl", "--data", "data")
    run("explain", "rules/paper.psl", "--data", "data", "--atom", "ISTYPE('o00', 'ped', 'img0000')")
    run("learn", "rules/paper.psl", "--data", "data", "-o", "learned.psl")
    run("eval", "out", "--truth", "data", "--category", "ISTYPE:1")

    run("generate", "-n", "3", "--size", "128", "256", "-o", "scenes", "-q")
    run("extract", "--dataset", "generated", "scenes", "-o", "scene-data", "-q")
    image = sorted((WORK / "scenes" / "rgb").glob("*.png"))[0]
    out = run("corrupt", str(image), "--corruption", "fog", "--severity", "3", "-o", "fog.png")
    assert (WORK / "fog.png").is_file() and "fog.png" in out, out

    run("experiment", "--quick", "-o", "runs/quick")
    assert (WORK / "runs" / "quick" / "summary.csv").is_file()
    assert (WORK / "runs" / "quick" / "report.html").is_file()
    print(f"smoke: {ran} passed, 0 failed")


if __name__ == "__main__":
    main()
