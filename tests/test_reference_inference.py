"""pslc against recorded runs of the reference PSL 2.4 (no Java needed here).

The fixtures hold the reference's per-rule ground counts and the exact optimum
of the reference's own ground program (``solve_groundrules.py``). pslc must
ground the same rules and reach that optimum (relative 1e-6), with the hard
constraints holding to 1e-7.
"""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from pslc.api import load
from pslc.data.load import load_database
from pslc.pipeline import compile

ROOT = Path(__file__).resolve().parents[1]
FIX = ROOT / "tests" / "fixtures" / "reference"
SHARED = ROOT.parent / "shared"


def _check(model_path: Path, data_dir: Path, expected_counts, exact_objective):
    m = load(model_path)
    db = load_database(data_dir, model=m).infer
    c = compile(m, db)
    sol = c.solve()
    assert c.program.ground_counts().tolist() == list(expected_counts)
    assert sol.objective == pytest.approx(exact_objective, rel=1e-6)
    assert sol.max_constraint_violation <= 1e-7


EXAMPLES = json.loads((FIX / "examples_inference.json").read_text())["models"]


@pytest.mark.parametrize("name", sorted(EXAMPLES))
def test_example_models_match_reference(name):
    rec = EXAMPLES[name]
    _check(ROOT / rec["model"], ROOT / rec["data"], rec["terms_per_rule"], rec["exact_objective"])


def _paper_cases():
    path = FIX / "paper_inference.json"
    if not path.exists():
        return []
    doc = json.loads(path.read_text())
    sizes = doc.get("sizes", doc)
    return [(k, v) for k, v in sizes.items() if isinstance(v, dict) and "terms_per_rule" in v]


@pytest.mark.shared
@pytest.mark.parametrize("size,rec", _paper_cases() or [pytest.param("none", None, marks=pytest.mark.skip(
    reason="tests/fixtures/reference/paper_inference.json not recorded"))])
def test_paper_model_matches_reference(size, rec, tmp_path):
    gen = SHARED / "tools" / "refpsl" / "gen_paper_data.py"
    if not gen.exists():
        pytest.skip("../shared/tools/refpsl/gen_paper_data.py is absent (it regenerates the recorded data)")
    if size == "500x20" and not rec.get("run_large", False):
        pytest.skip("500x20 runs in benchmarks/bench_infer.py")
    a = rec["gen_paper_data_args"]
    out = tmp_path / size
    subprocess.run([sys.executable, str(gen), "--images", str(a["images"]), "--objects", str(a["objects"]),
                    "--seed", str(a["seed"]), "--out", str(out)], check=True, capture_output=True)
    counts = [t["terms"] for t in rec["terms_per_rule"]]
    _check(ROOT / "rules" / "street" / "paper.psl", out, counts, rec["exact"]["objective"])
