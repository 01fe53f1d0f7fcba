"""`pslc audit --data`: exact feasibility, minimal conflicts, per-rule figures; `pslc infer`
fails on an infeasible model with the audit's explanation."""

from __future__ import annotations

import importlib.util
import json
import re
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sp

from pslc.audit import audit, check_feasibility, render_html, render_json, render_text
from pslc.backend.feasibility import _System
from pslc.cli import main
from pslc.data.database import ObjectDatabase
from pslc.front import model_from_text
from pslc.pipeline import compile as compile_program

FIX = Path(__file__).parent / "fixtures" / "audit"
PAPER = Path(__file__).resolve().parents[1] / "rules" / "street" / "paper.psl"
CONFLICT = FIX / "conflict" / "conflict.psl"
CONFLICT_DATA = FIX / "conflict" / "data"


def _paper_data():
    spec = importlib.util.spec_from_file_location("audit_paper_data", FIX / "paper_data.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def paper_dir(tmp_path_factory):
    return _paper_data().write(tmp_path_factory.mktemp("paper"), images=3, objects=5, seed=1)


# ------------------------------------------------------------ the conflict fixture ----
@pytest.fixture(scope="module")
def conflict_report():
    return audit(str(CONFLICT), str(CONFLICT_DATA))


def test_conflict_names_exactly_the_two_rules_and_the_constant(conflict_report):
    r = conflict_report
    assert r.feasibility.status == "infeasible"
    (conf,) = r.feasibility.conflicts
    assert [row.line for row in conf.rows] == [7, 8]
    assert {row.kind for row in conf.rows} == {"constraint"}  # the box is not needed
    assert [row.binding for row in conf.rows] == [{"O": "o2"}, {"O": "o2"}]
    assert [row.text for row in conf.rows] == ["ISPED('o2') >= 1", "ISPED('o2') <= 0"]
    # the certificate: 1 x (-x <= -1) + 1 x (x <= 0) reads 0 <= -1
    assert [round(row.multiplier, 9) for row in conf.rows] == [1.0, 1.0]
    (d,) = [d for d in r.diagnostics if d.code == "PSL308"]
    assert d.message == "hard constraints cannot all hold: rules at lines 7 and 8 conflict for O='o2'"
    assert d.severity.value == "error"
    assert r.exit_code() == 1


def test_conflict_cli_exit_and_formats(tmp_path, capsys):
    assert main(["audit", str(CONFLICT), "--data", str(CONFLICT_DATA)]) == 1
    out = capsys.readouterr().out
    assert "error[PSL308]" in out and "INFEASIBLE" in out
    assert main(["audit", str(CONFLICT), "--data", str(CONFLICT_DATA), "--format", "json"]) == 1
    doc = json.loads(capsys.readouterr().out)
    assert doc["status"] == "error" and doc["feasibility"]["status"] == "infeasible"
    assert doc["feasibility"]["conflicts"][0]["lines"] == [7, 8]
    report = tmp_path / "audit.html"
    assert main(["audit", str(CONFLICT), "--data", str(CONFLICT_DATA), "--format", "html", "-o",
                 str(report)]) == 1
    page = report.read_text(encoding="utf-8")
    assert page.startswith("<!DOCTYPE html>") and "PSL308" in page and "<table>" in page
    assert not re.search(r"""(src|href)=["']?(https?:)?//""", page)  # self-contained


def test_infer_fails_with_the_same_explanation(tmp_path, capsys, conflict_report):
    rc = main(["infer", str(CONFLICT), "--data", str(CONFLICT_DATA), "-o", str(tmp_path / "out"), "-q"])
    err = capsys.readouterr().err
    assert rc == 1
    (d,) = [d for d in conflict_report.diagnostics if d.code == "PSL308"]
    from pslc.diagnostics import render_full

    assert render_full(d) in err
    assert "PSL502" not in err
    assert not (tmp_path / "out" / "ISPED.tsv").exists()


def test_api_infer_raises_with_the_audit_diagnostics():
    from pslc.pipeline import load_inputs
    from pslc.errors import SolverError

    inp = load_inputs(str(CONFLICT), str(CONFLICT_DATA))
    with pytest.raises(SolverError) as e:
        compile_program(inp.model, inp.dataset.infer).solve()
    assert [d.code for d in e.value.diagnostics] == ["PSL308"]


# ------------------------------------------------------------ minimality ----
def _program(model_text: str, obs: dict, targets: dict):
    db = ObjectDatabase()
    for name, rows in obs.items():
        db.add_observations(name, [r[:-1] for r in rows], [r[-1] for r in rows])
    for name, rows in targets.items():
        db.add_targets(name, rows)
    return compile_program(model_from_text(model_text), db).program


def _is_minimal(prog, conflict) -> bool:
    """The conflict's constraint rows are infeasible and each proper subset is feasible."""
    system = _System(prog)
    assert all(row.kind == "constraint" for row in conflict.rows)
    items = np.asarray([row.row for row in conflict.rows])
    if system.solve(items)[0] != "infeasible":
        return False
    return all(system.solve(np.delete(items, k))[0] == "feasible" for k in range(len(items)))


def test_several_independent_conflicts_and_minimality():
    text = ("WALK(O) >> PED(O) .\nPOLE(O) >> ~PED(O) .\nPED(O) + SIGN(O) <= 1 .\n"
            "CROSS(O) >> SIGN(O) .\n")
    obs = {"WALK": [("a", 1.0), ("b", 1.0), ("c", 1.0)], "POLE": [("a", 1.0), ("d", 1.0)],
           "CROSS": [("c", 1.0), ("d", 1.0)]}
    targets = {"PED": [(x,) for x in "abcd"], "SIGN": [(x,) for x in "abcd"]}
    prog = _program(text, obs, targets)
    feas = check_feasibility(prog)
    assert feas.status == "infeasible"
    found = sorted((tuple(r.line for r in c.rows), tuple(r.binding["O"] for r in c.rows)) for c in feas.conflicts)
    assert found == [((1, 2), ("a", "a")), ((1, 3, 4), ("c", "c", "c"))]
    assert all(_is_minimal(prog, c) for c in feas.conflicts)


def test_conflict_that_needs_the_box():
    # x + y >= 2.5 needs both upper bounds to be infeasible
    prog = _program("A(X) + B(X) >= 2.5 .\n", {}, {"A": [("k",)], "B": [("k",)]})
    (conf,) = check_feasibility(prog).conflicts
    assert [r.kind for r in conf.rows] == ["constraint", "upper", "upper"]
    assert sorted(r.text for r in conf.rows if r.kind == "upper") == ["A('k') <= 1", "B('k') <= 1"]


@pytest.mark.parametrize("seed", range(6))
def test_random_infeasible_systems_give_minimal_subsets(seed):
    """Deletion filter on random LPs: the subset is infeasible, every proper subset feasible."""
    rng = np.random.default_rng(seed)
    n = 6
    rows = []
    for _ in range(9):
        k = rng.integers(1, 4)
        cols = rng.choice(n, size=k, replace=False)
        rows.append((cols, rng.choice([-1.0, 1.0, 2.0], size=k), rng.uniform(-0.5, 1.5)))
    data, ri, ci, rhs = [], [], [], []
    for i, (cols, vals, b) in enumerate(rows):
        ri += [i] * len(cols)
        ci += list(cols)
        data += list(vals)
        rhs.append(b)

    class P:  # the parts of a ground program the feasibility check reads
        pass

    prog = P()
    prog.con_matrix = sp.csr_matrix((data, (ri, ci)), shape=(len(rows), n))
    prog.con_rhs = np.asarray(rhs)
    prog.con_sense = np.ones(len(rows), np.int8)
    prog.n_constraints = len(rows)
    prog.n_atoms = n
    system = _System(prog)
    every = np.concatenate([np.arange(len(rows)), np.arange(n) + len(rows), np.arange(n) + len(rows) + n])
    status = system.solve(every)[0]
    from scipy.optimize import linprog

    A = prog.con_matrix.toarray()
    ref = linprog(np.zeros(n), A_ub=A, b_ub=prog.con_rhs, bounds=[(0, 1)] * n, method="highs")
    assert (status == "feasible") == (ref.status == 0)
    if status != "infeasible":
        return
    from pslc.backend.feasibility import _deletion_filter, _order_for_deletion, _support

    y, order = system.solve(every)[1:3]
    sup, w = _support(y, order, 0)
    iis = _deletion_filter(system, _order_for_deletion(sup, w, len(rows)))
    assert system.solve(np.asarray(iis))[0] == "infeasible"
    for k in range(len(iis)):
        assert system.solve(np.asarray(iis[:k] + iis[k + 1:]))[0] == "feasible"


# ------------------------------------------------------------ paper data ----
@pytest.fixture(scope="module")
def paper_report(paper_dir):
    return audit(str(PAPER), str(paper_dir))


def test_paper_data_feasible_with_rule_table(paper_report):
    r = paper_report
    assert r.feasibility.status == "feasible" and r.feasibility.max_violation < 1e-9
    assert r.map_status == "optimal" and r.objective > 0
    assert len(r.rules) == 20
    shares = [s.share for s in r.rules if not s.hard]
    assert abs(sum(shares) - 1.0) < 1e-9
    for s in r.rules:
        assert s.ground is not None and s.estimated is not None
        if not s.hard:
            assert 0.0 <= s.violated <= 1.0 and s.mean_distance >= 0.0
    (hard,) = [s for s in r.rules if s.hard]
    assert hard.line == 51 and hard.ground == 15 and hard.estimated == 15 and hard.tight == 1.0
    assert r.ground_rules == sum(s.ground for s in r.rules)
    # the symbolic findings are still there
    assert "PSL304" in {d.code for d in r.diagnostics}
    assert r.exit_code() == 0


def test_paper_report_renders(paper_report):
    text = render_text(paper_report)
    assert "hard constraints: feasible" in text and "MAP state: optimal" in text
    assert re.search(r"^\s+51\s+arith hard", text, re.MULTILINE)
    doc = json.loads(render_json(paper_report))
    assert doc["summary"]["rules"] == 20 and len(doc["rules"]) == 20
    assert {"line", "estimated", "ground", "share", "mean_distance", "violated", "fires"} <= set(doc["rules"][0])
    page = render_html(paper_report)
    assert page.count("<tr") >= 21 and "tr_signal" in page


def test_rules_that_never_fire_and_predicates_without_data(tmp_path):
    text = ("1: WALK(O) >> PED(O) ^2\n1: NEAR(O, P) & PED(P) >> PED(O) ^2\n"
            "1: WALK(O) & STRONG(O) >> PED(O)\n0.1: ~PED(O) ^2\n")
    (tmp_path / "walk_obs.tsv").write_text("a\t1.0\nb\t0.5\n")
    (tmp_path / "strong_obs.tsv").write_text("a\t0.0\n")
    (tmp_path / "ped_targets.tsv").write_text("a\nb\n")
    rules = tmp_path / "m.psl"
    rules.write_text(text)
    r = audit(str(rules), str(tmp_path))
    by = {d.code: d for d in r.diagnostics}
    assert "`NEAR` has no observations and no targets" in by["PSL306"].message
    fires = {s.line: s.fires for s in r.rules}
    assert fires == {1: True, 2: False, 3: False, 4: True}
    msgs = sorted(d.message for d in r.diagnostics if d.code == "PSL307")
    assert msgs[0].startswith("rule on line 2 never fires: it has no groundings on this data (no `NEAR` data)")
    assert msgs[1].startswith("rule on line 3 never fires")


def test_grounding_failure_is_reported_not_raised(tmp_path):
    (tmp_path / "walk_obs.tsv").write_text("a\t1.0\nb\t1.0\n")
    (tmp_path / "ped_targets.tsv").write_text("a\n")
    rules = tmp_path / "m.psl"
    rules.write_text("1: WALK(O) >> PED(O) ^2\n")
    r = audit(str(rules), str(tmp_path))
    assert r.exit_code() == 1
    assert "PSL309" in {d.code for d in r.diagnostics}


def test_feasibility_scales(tmp_path):
    """Many objects, one conflict among them: still one small LP plus a few tiny ones."""
    n = 3000
    obs = {"WALK": [(f"o{i}", 1.0) for i in range(n)], "POLE": [("o1234", 1.0)]}
    prog = _program("WALK(O) >> PED(O) .\nPOLE(O) >> ~PED(O) .\nPED(O) + SIGN(O) = 1 .\n", obs,
                    {"PED": [(f"o{i}",) for i in range(n)], "SIGN": [(f"o{i}",) for i in range(n)]})
    feas = check_feasibility(prog)
    (conf,) = feas.conflicts
    assert {r.binding["O"] for r in conf.rows} == {"o1234"} and [r.line for r in conf.rows] == [1, 2]
    assert feas.lp_solves < 20


def test_pairs_of_rows_in_both_orders():
    text = "A(X) + B(X) = 1 .\nA(X) >= 0.8 .\nB(X) >= 0.5 .\n"
    prog = _program(text, {}, {"A": [("u",), ("v",)], "B": [("u",), ("v",)]})
    feas = check_feasibility(prog)
    assert len(feas.conflicts) == 2
    for c in feas.conflicts:
        assert [r.line for r in c.rows] == [1, 2, 3]
        assert len({r.binding["X"] for r in c.rows}) == 1


def test_docs_show_the_current_conflict_output(monkeypatch, capsys):
    root = Path(__file__).parents[1]
    monkeypatch.chdir(root)
    doc = (root / "docs" / "audit.md").read_text(encoding="utf-8")
    rel = "tests/fixtures/audit/conflict/"
    assert main(["audit", rel + "conflict.psl", "--data", rel + "data"]) == 1
    assert capsys.readouterr().out.rstrip() in doc, "docs/audit.md is stale (the conflict example)"
    assert main(["audit", "rules/street/paper.psl", "--format", "concise"]) == 0
    assert capsys.readouterr().out.rstrip() in doc, "docs/audit.md is stale (the paper model)"
