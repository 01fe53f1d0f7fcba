"""`pslc explain`: every term touching an atom and its pull; the pulls satisfy stationarity."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest

from pslc.cli import main
from pslc.pipeline import load_inputs
from pslc.data.database import ObjectDatabase
from pslc.explain import (
    ExplainError,
    explain,
    explain_many,
    parse_atom,
    related_atoms,
    stationarity,
)
from pslc.front import model_from_text
from pslc.pipeline import compile as compile_program

FIX = Path(__file__).parent / "fixtures" / "audit"
PAPER = Path(__file__).resolve().parents[1] / "rules" / "street" / "paper.psl"


@pytest.fixture(scope="module")
def paper_dir(tmp_path_factory):
    spec = importlib.util.spec_from_file_location("audit_paper_data", FIX / "paper_data.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod.write(tmp_path_factory.mktemp("paper"), images=4, objects=6, seed=7)


@pytest.fixture(scope="module")
def paper(paper_dir):
    inp = load_inputs(str(PAPER), str(paper_dir))
    compiled = compile_program(inp.model, inp.dataset.infer)
    return compiled, compiled.solve()


def _solve(text: str, obs: dict, targets: dict, **kw):
    db = ObjectDatabase()
    for name, rows in obs.items():
        db.add_observations(name, [r[:-1] for r in rows], [r[-1] for r in rows])
    for name, rows in targets.items():
        db.add_targets(name, rows)
    compiled = compile_program(model_from_text(text), db, **kw)
    return compiled, compiled.solve()


LINEAR = """\
1.0: WALK(O) >> PED(O)
0.7: NEAR(O, P) & PED(P) >> PED(O)
0.4: ~PED(O)
0.3: ~SIGN(O) ^2
0.6: POLE(O) >> SIGN(O)
0.9: WALK(O) >> PED(O) ^2
PED(O) + SIGN(O) <= 1 .
0.5: PED(O) + SIGN(O) >= 0.8
0.2: PED(O) + SIGN(O) <= 2
"""
LINEAR_OBS = {"WALK": [("a", 1.0), ("b", 0.6), ("c", 0.3)], "POLE": [("c", 0.9), ("d", 1.0)],
              "NEAR": [("a", "b", 0.8), ("b", "c", 0.5), ("d", "a", 1.0)]}
LINEAR_TGT = {"PED": [(x,) for x in "abcd"], "SIGN": [(x,) for x in "abcd"]}


# ------------------------------------------------------------ stationarity ----
def test_stationarity_paper(paper):
    compiled, sol = paper
    res = np.abs(stationarity(compiled, sol))
    assert res.max() <= 1e-6, res.max()
    # each explanation's pulls add up to the same residual
    for var in range(0, compiled.program.n_atoms, 7):
        e = explain(compiled, sol, var)
        assert abs(sum(c.pull for c in e.contributions) - e.residual) < 1e-12
        assert abs(e.residual) <= 1e-6


def test_stationarity_with_linear_hinges_constraints_and_every_lowering():
    compiled, sol = _solve(LINEAR, LINEAR_OBS, LINEAR_TGT)
    slack = compiled.inverse.slack_of_potential
    assert (slack == -2).any() and (slack == -1).any() and (slack >= 0).any()  # all three lowerings
    res = np.abs(stationarity(compiled, sol))
    assert res.max() <= 1e-6, res.max()
    for var in range(compiled.program.n_atoms):
        assert abs(explain(compiled, sol, var).residual) <= 1e-6


@pytest.mark.parametrize("blocks", ["whole", "split"])
def test_stationarity_knows_model(blocks):
    from pslc.backend.clarabel_backend import SolverConfig

    text = ("2.0: LIVES(A, L) & LIVES(B, L) & (A != B) >> KNOWS(A, B) ^2\n"
            "1.0: KNOWS(A, B) & KNOWS(B, C) & (A != C) >> KNOWS(A, C)\n"
            "0.5: KNOWS(A, B) >> KNOWS(B, A)\n0.3: ~KNOWS(A, B)\n"
            "KNOWS(A, +B) <= 1.5 .\n")
    people = ["p0", "p1", "p2", "p3", "p4"]
    obs = {"LIVES": [("p0", "x", 1.0), ("p1", "x", 0.8), ("p2", "y", 1.0), ("p3", "y", 0.6), ("p4", "x", 0.4)]}
    tgt = {"KNOWS": [(a, b) for a in people for b in people if a != b]}
    compiled, sol = _solve(text, obs, tgt, solver=SolverConfig(blocks=blocks))
    assert np.abs(stationarity(compiled, sol)).max() <= 1e-6


# ------------------------------------------------------------ pulls by hand ----
def test_squared_pulls_by_hand():
    compiled, sol = _solve("1.0: WALK(O) >> PED(O) ^2\n0.1: ~PED(O) ^2\n", {"WALK": [("a", 0.9)]},
                           {"PED": [("a",)]})
    e = explain(compiled, sol, "PED('a')")
    x = 0.9 / 1.1
    assert abs(e.value - x) < 1e-7
    rule, prior = [c for c in e.contributions if c.source == "rule"]
    assert rule.rule_line == 1 and abs(rule.pull - 2 * (0.9 - x)) < 1e-6
    assert prior.rule_line == 2 and abs(prior.pull + 2 * 0.1 * x) < 1e-6
    assert rule.other_atoms[0].atom == "WALK('a')" and rule.other_atoms[0].kind == "observed"
    assert abs(rule.distance - (0.9 - x)) < 1e-7


def test_linear_hinge_at_its_kink_pulls_with_its_multiplier():
    compiled, sol = _solve("1.0: WALK(O) >> PED(O)\n0.5: ~PED(O)\n", {"WALK": [("a", 0.6)]},
                           {"PED": [("a",)]})
    e = explain(compiled, sol, "PED('a')")
    assert abs(e.value - 0.6) < 1e-6
    hinge, prior = e.contributions[0], e.contributions[1]
    assert hinge.rule_line == 1 and "hinge" in hinge.lowering and abs(hinge.pull - 0.5) < 1e-6
    assert 0.0 <= hinge.multiplier <= 1.0
    assert prior.rule_line == 2 and abs(prior.pull + 0.5) < 1e-9 and prior.lowering == "linear"


def test_constraint_multipliers_and_bounds(paper):
    compiled, sol = paper
    prog = compiled.program
    var = int(np.argmax(sol.values))  # some atom near 1: the sum-to-one row and the bound hold it
    e = explain(compiled, sol, var)
    cons = [c for c in e.contributions if c.source == "constraint"]
    assert len(cons) == 1 and cons[0].rule_line == 51 and cons[0].lowering == "hard constraint (=)"
    assert abs(cons[0].pull + cons[0].multiplier * cons[0].coefficient) < 1e-12
    assert len(cons[0].other_atoms) == 2
    assert {c.source for c in e.contributions} >= {"lower bound", "upper bound"}
    del prog


# ------------------------------------------------------------ API details ----
def test_parse_atom():
    assert parse_atom("ISTYPE('o3', 'ped', 'img7')") == ("ISTYPE", ("o3", "ped", "img7"))
    assert parse_atom('istype("o 3",ped , img7)') == ("ISTYPE", ("o 3", "ped", "img7"))
    assert parse_atom("A('it\\'s')") == ("A", ("it's",))
    with pytest.raises(ExplainError):
        parse_atom("not an atom")


def test_unknown_and_observed_atoms(paper):
    compiled, sol = paper
    with pytest.raises(ExplainError) as e:
        explain(compiled, sol, "ISTYPE('nobody', 'ped', 'img000')")
    assert e.value.diagnostics[0].code == "PSL310"
    with pytest.raises(ExplainError) as e:
        explain(compiled, sol, "HASCOLOR('o00', 'red', 'img000')")
    assert "`HASCOLOR` has no target atoms (observed data)" in e.value.diagnostics[0].message


def test_related_atoms_all_classes(paper):
    compiled, sol = paper
    e = explain(compiled, sol, "ISTYPE('o01', 'ped', 'img001')")
    rel = related_atoms(compiled.program, e.var)
    es = explain_many(compiled, sol, rel)
    assert [x.args[1] for x in es] == ["ped", "tr_sign", "tr_signal"]
    assert abs(sum(x.value for x in es) - 1.0) < 1e-6


# ------------------------------------------------------------ CLI ----
def test_cli_text(paper_dir, capsys):
    assert main(["explain", str(PAPER), "--data", str(paper_dir), "--atom", "ISTYPE('o01', 'ped', 'img001')",
                 "--top", "5"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("ISTYPE('o01', 'ped', 'img001') = ")
    assert "stationarity residual" in out and "line 51, hard constraint (=)" in out


def test_cli_json(paper_dir, capsys):
    assert main(["explain", str(PAPER), "--data", str(paper_dir), "--atom", "ISTYPE('o02', 'tr_sign', 'img000')",
                 "--format", "json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["atom"] == "ISTYPE('o02', 'tr_sign', 'img000')" and 0.0 <= doc["value"] <= 1.0
    assert doc["contributions"] and {"rule_line", "binding", "pull"} <= set(doc["contributions"][0])
    pulls = [abs(c["pull"]) for c in doc["contributions"]]
    assert pulls == sorted(pulls, reverse=True)
    assert abs(sum(c["pull"] for c in doc["contributions"])) <= 1e-6


def test_cli_side_by_side(paper_dir, capsys):
    assert main(["explain", str(PAPER), "--data", str(paper_dir), "--object", "o03", "--image", "img002"]) == 0
    out = capsys.readouterr().out
    first = out.splitlines()[0]
    assert first.startswith("ISTYPE('o03', *, 'img002')") and first.split()[-3:] == ["ped", "tr_sign", "tr_signal"]
    assert "line 51 (hard)" in out
    assert main(["explain", str(PAPER), "--data", str(paper_dir), "--atom", "ISTYPE('o03', 'ped', 'img002')",
                 "--all-classes", "--format", "json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert [a["args"][1] for a in doc["atoms"]] == ["ped", "tr_sign", "tr_signal"]


def test_cli_errors_and_code_docs(paper_dir, capsys):
    assert main(["explain", str(PAPER), "--data", str(paper_dir), "--atom", "ISTYPE('zz', 'ped', 'img000')"]) == 1
    assert "PSL310" in capsys.readouterr().err
    assert main(["explain", "PSL308"]) == 0
    assert capsys.readouterr().out.startswith("# PSL308 `infeasible-hard-constraints`")


def test_cli_infeasible_model_fails_with_the_audit_explanation(capsys):
    conflict = FIX / "conflict"
    rc = main(["explain", str(conflict / "conflict.psl"), "--data", str(conflict / "data"),
               "--atom", "ISPED('o1')"])
    assert rc == 1 and "PSL308" in capsys.readouterr().err


def _mask(text: str) -> str:
    """Solver noise (values below 1e-9) differs between machines: compare it as `~0`."""
    import re

    return re.sub(r"[-+]?\d(\.\d+)?e-(09|1\d|[2-9]\d)", "~0", text)


def test_docs_example_is_current(tmp_path, capsys):
    spec = importlib.util.spec_from_file_location("audit_paper_data", FIX / "paper_data.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    data = mod.write(tmp_path / "d", images=3, objects=5, seed=1)
    doc = (Path(__file__).parents[1] / "docs" / "explain.md").read_text(encoding="utf-8")
    for extra in (["--top", "4"], ["--all-classes"]):
        assert main(["explain", str(PAPER), "--data", str(data), "--atom", "ISTYPE('o03', 'ped', 'img002')",
                     *extra]) == 0
        out = capsys.readouterr().out
        shown = out if extra[0] == "--top" else out[:out.index("each cell")]
        assert _mask(shown.rstrip()) in _mask(doc), f"docs/explain.md is stale for {extra}"
