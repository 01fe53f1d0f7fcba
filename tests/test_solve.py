"""Lowering and solving: exact optima, exports agree, blocks, weights, failures."""

from pathlib import Path

import numpy as np
import pytest

import pslc.pipeline as pipeline
from pslc.backend.clarabel_backend import SolverConfig
from pslc.backend.solution import Status
from pslc.data.load import load_database
from pslc.data.synthetic import generate_paper_data
from pslc.errors import SolverError
from pslc.front import model_from_text
from pslc.pipeline import compile
from helpers_ground import db_from, model

ROOT = Path(__file__).resolve().parents[1]
PAPER = (ROOT / "rules" / "street" / "paper.psl")


def paper_model():
    return model_from_text(PAPER.read_text(encoding="utf-8"), str(PAPER))


@pytest.fixture(scope="module")
def paper_small(tmp_path_factory):
    d = generate_paper_data(tmp_path_factory.mktemp("paper") / "6x8", 6, 8, seed=2)
    m = paper_model()
    return m, load_database(d, model=m).infer


def test_closed_form_squared_and_linear():
    # argmin 2 (0.9 - x)^2 + 0.5 x^2 = 0.9 * 2 / 2.5
    m = model("2: Friend(A, B) >> Knows(A, B) ^2\n0.5: ~Knows(A, B) ^2")
    db = db_from({"Friend": {"obs": [("a", "b", 0.9)]}, "Knows": {"targets": [("a", "b")]}})
    sol = compile(m, db).solve()
    assert sol.status is Status.OPTIMAL
    assert sol.value_of("Knows", "a", "b") == pytest.approx(0.72, abs=1e-7)
    assert sol.objective == pytest.approx(2 * 0.18 ** 2 + 0.5 * 0.72 ** 2, rel=1e-8)
    # linear: 2 max(0, 0.9 - x) + 0.5 x  -> x = 0.9, objective 0.45
    m = model("2: Friend(A, B) >> Knows(A, B)\n0.5: ~Knows(A, B)")
    sol = compile(m, db).solve()
    assert sol.value_of("Knows", "a", "b") == pytest.approx(0.9, abs=1e-6)
    assert sol.objective == pytest.approx(0.45, abs=1e-7)


def test_paper_model_sum_to_one_and_cvxpy_agree(paper_small):
    cvxpy = pytest.importorskip("cvxpy")
    m, db = paper_small
    c = compile(m, db)
    sol = c.solve()
    assert sol.status is Status.OPTIMAL
    assert sol.max_constraint_violation <= 1e-7
    from pslc.backend.export import to_cvxpy

    problem, x = to_cvxpy(c.program)
    problem.solve(solver=cvxpy.CLARABEL)
    assert problem.value == pytest.approx(sol.objective, rel=1e-6)
    # and our objective evaluated at cvxpy's point is no better than ours
    assert c.program.objective(np.clip(x.value, 0, 1)) >= sol.objective - 1e-6


@pytest.mark.parametrize("name", ["social", "topics"])
def test_example_models_cvxpy_agree(name):
    pytest.importorskip("cvxpy")
    m = pslc_load(ROOT / "rules" / "examples" / f"{name}.psl")
    db = load_database(ROOT / "tests" / "fixtures" / "models" / name, model=m).infer
    c = compile(m, db)
    sol = c.solve()
    from pslc.backend.export import to_cvxpy

    problem, _ = to_cvxpy(c.program)
    problem.solve()
    assert problem.value == pytest.approx(sol.objective, rel=1e-5)


def pslc_load(path):
    from pslc.api import load

    return load(path)


def test_split_blocks_equal_whole(paper_small):
    m, db = paper_small
    whole = compile(m, db, solver=SolverConfig(blocks="whole")).solve()
    split = compile(m, db, solver=SolverConfig(blocks="split", block_size=50)).solve()
    assert split.blocks > 1
    assert split.objective == pytest.approx(whole.objective, rel=1e-7)
    assert split.max_constraint_violation <= 1e-7


def test_with_weights_does_not_reground(paper_small, monkeypatch):
    m, db = paper_small
    calls = {"n": 0}
    real = pipeline.ground

    def counting(*a, **k):
        calls["n"] += 1
        return real(*a, **k)

    monkeypatch.setattr(pipeline, "ground", counting)
    c = compile(m, db)
    w = np.nan_to_num(c.weights) * 2.0 + 0.1
    w = np.where(np.isnan(c.weights), np.nan, w)
    again = c.with_weights(w).solve()
    assert calls["n"] == 1
    fresh = compile(m, db, weights=w).solve()
    assert calls["n"] == 2
    assert again.objective == pytest.approx(fresh.objective, rel=1e-7)


def test_infeasible_hard_rules_name_the_rules():
    text = "A(X) >> B(X) .\nA(X) >> ~B(X) .\n1: ~B(X)"
    m = model(text)
    db = db_from({"A": {"obs": [("x", 1.0)]}, "B": {"targets": [("x",)]}})
    with pytest.raises(SolverError) as err:
        compile(m, db).solve()
    d = err.value.diagnostics[0]
    assert d.severity.value == "error" and "lines 1 and 2" in d.message and "X='x'" in d.message


def test_negative_weight_is_rejected():
    m = model("-1: A(X) >> B(X)")
    db = db_from({"A": {"obs": [("x", 1.0)]}, "B": {"targets": [("x",)]}})
    with pytest.raises(SolverError) as err:
        compile(m, db)
    assert err.value.diagnostics[0].code == "PSL501"


def test_exports_round_trip(paper_small, tmp_path):
    m, db = paper_small
    c = compile(m, db)
    sol = c.solve()
    from pslc.backend import export

    export.write_npz(tmp_path / "p.npz", c.program, c.conic, c.inverse)
    d = np.load(tmp_path / "p.npz", allow_pickle=False)
    assert int(d["n_atoms"]) == c.program.n_atoms
    assert d["A_shape"].tolist() == list(c.conic.A.shape)
    # the conic objective at the solution equals the reported objective
    z = np.zeros(c.conic.n_vars)
    z[:c.program.n_atoms] = sol.values
    slack = c.inverse.slack_of_potential
    has = slack >= 0
    z[slack[has]] = sol.distances[has]
    conic_obj = 0.5 * z @ (c.conic.P @ z + c.conic.P.T @ z - c.conic.P.diagonal() * z) + c.conic.q @ z
    assert conic_obj + c.conic.objective_offset == pytest.approx(sol.objective, rel=1e-7)
    export.write_json(tmp_path / "p.json", c.program, c.conic, c.inverse)
    import json

    doc = json.loads((tmp_path / "p.json").read_text())
    assert doc["n_atoms"] == c.program.n_atoms and len(doc["atoms"]) == c.program.n_atoms


# ------------------------------------------------------------- blocks and screening ----
def test_components_match_scipy():
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import connected_components

    from pslc.ground.graph import components

    rng = np.random.default_rng(4)
    for n, m in [(1, 0), (7, 0), (50, 30), (400, 380), (2000, 1500), (300, 2000)]:
        src, dst = rng.integers(0, n, m), rng.integers(0, n, m)
        k, labels = components(n, src, dst)
        k_ref, ref = connected_components(csr_matrix((np.ones(m), (src, dst)), shape=(n, n)), directed=False)
        assert k == k_ref
        # the same partition, numbered by each component's smallest node
        assert np.array_equal(labels, ref)


def test_blocks_cover_every_row_once(paper_small):
    from pslc.backend.blocks import Blocks
    from pslc.backend.conic import NEVER, Terms, classify

    m, db = paper_small
    prog = compile(m, db).program
    inv = classify(prog)
    t = Terms.of(prog, np.nan_to_num(prog.weights), inv)
    b = Blocks(t, 60)
    assert b.n > 1
    assert sorted(b.pot_rows.tolist()) == np.flatnonzero(t.hinge_id != NEVER).tolist()
    assert sorted(b.con_rows.tolist()) == list(range(prog.n_constraints))
    group_of_atom = np.empty(prog.n_atoms, dtype=int)
    for k in range(b.n):
        group_of_atom[b.group_atoms(k)] = k
    for k in range(b.n):  # every row's atoms lie in the row's group
        rows = b.group_potentials(k)
        cols = prog.pot_matrix[rows].indices
        assert set(group_of_atom[cols].tolist()) <= {k}
        assert b.terms(k).n == len(b.group_atoms(k))


@pytest.mark.parametrize("name", ["paper", "social", "topics"])
def test_screening_reaches_the_full_optimum(name, paper_small):
    """Screening solves smaller programs; the optimum, the constraints and the KKT
    multipliers agree with a solve that gives every hinge a slack."""
    from pslc.explain.core import stationarity

    if name == "paper":
        m, db = paper_small
    else:
        m = pslc_load(ROOT / "rules" / "examples" / f"{name}.psl")
        db = load_database(ROOT / "tests" / "fixtures" / "models" / name, model=m).infer
    full_c = compile(m, db, solver=SolverConfig(screening=False))
    full = full_c.solve()
    c = compile(m, db, solver=SolverConfig(screening=True))
    sol = c.solve()
    assert sol.status is Status.OPTIMAL
    assert sol.stats["hinges_solved"] < full.stats["hinges_solved"] == len(c.inverse.hinge_potentials)
    assert sol.objective == pytest.approx(full.objective, rel=1e-7, abs=1e-9)
    assert sol.max_constraint_violation <= 1e-7
    # the left-out hinges are inactive: their multipliers are 0 and stationarity still holds
    scale = max(1.0, float(np.abs(stationarity(full_c, full)).max()))
    assert np.abs(stationarity(c, sol)).max() <= 1e-6 * scale + 1e-6


def test_screening_adds_violated_hinges_over_rounds():
    # the second hinge, max(0, x - 0.7)^2, is inactive at the start point (x = 1/2) and
    # active at the optimum: a second round must add it
    m = model("5: A(X) >> T(X) ^2\n1: T(X) >> B(X) ^2\n0.1: ~T(X) ^2")
    db = db_from({"A": {"obs": [("a", 1.0)]}, "B": {"obs": [("a", 0.7)]}, "T": {"targets": [("a",)]}})
    sol = compile(m, db).solve()
    ref = compile(m, db, solver=SolverConfig(screening=False)).solve()
    # argmin 5 (1-x)^2 + (x-0.7)^2 + 0.1 x^2  ->  x = 11.4 / 12.2
    assert sol.value_of("T", "a") == pytest.approx(11.4 / 12.2, abs=1e-7)
    assert sol.objective == pytest.approx(ref.objective, rel=1e-9)
    assert sol.stats["rounds"] == 2 and sol.stats["hinges_solved"] == 1


def test_ranges_concatenates_aranges():
    from pslc.ground.graph import ranges

    rng = np.random.default_rng(1)
    starts = rng.integers(0, 1000, 200)
    lengths = rng.integers(0, 5, 200)
    lengths[:3] = 0  # empty ranges first, and scattered
    expected = np.concatenate([np.arange(s, s + n) for s, n in zip(starts, lengths)])
    assert ranges(starts, lengths).tolist() == expected.tolist()
    assert len(ranges(starts[:0], lengths[:0])) == 0


@pytest.mark.parametrize("blocks", ["whole", "split"])
def test_always_active_squared_hinge_couples_its_atoms(blocks):
    # max(0, 3 - a - b)^2 is active on the whole box: it is lowered into P (a·b coupling), so
    # a and b must stay in one block. argmin (3-a-b)^2 + a^2 + 2 b^2 over [0,1]^2: a = 1, b = 2/3
    m = model("1: A(X) + B(X) >= 3 ^2\n1: ~A(X) ^2\n2: ~B(X) ^2")
    objs = [f"o{i}" for i in range(6)]
    db = db_from({"A": {"targets": [(o,) for o in objs]}, "B": {"targets": [(o,) for o in objs]}})
    c = compile(m, db, solver=SolverConfig(blocks=blocks, block_size=2))
    assert (c.inverse.slack_of_potential[c.program.pot_rule == 0] == -1).all()  # lowered linearly
    sol = c.solve()
    if blocks == "split":
        assert sol.blocks == len(objs)
    for o in objs:
        assert sol.value_of("A", o) == pytest.approx(1.0, abs=1e-6)
        assert sol.value_of("B", o) == pytest.approx(2 / 3, abs=1e-6)
    per = (3 - 1 - 2 / 3) ** 2 + 1 + 2 * (2 / 3) ** 2
    assert sol.objective == pytest.approx(len(objs) * per, rel=1e-7)


def test_constraints_only_and_unconstrained_atoms():
    # no potentials at all: any feasible point is optimal, objective 0
    m = model("A(X) + B(X) = 1 .")
    db = db_from({"A": {"targets": [("o",)]}, "B": {"targets": [("o",)]}})
    sol = compile(m, db).solve()
    assert sol.status is Status.OPTIMAL and sol.objective == 0.0
    assert sol.value_of("A", "o") + sol.value_of("B", "o") == pytest.approx(1.0, abs=1e-8)


def test_time_limit_stops_with_a_closed_status(paper_small):
    m, db = paper_small
    c = compile(m, db, solver=SolverConfig(time_limit=1e-7))
    sol = c.solve(check=False)
    assert sol.status is Status.TIME_LIMIT
    with pytest.raises(SolverError) as err:
        c.solve()
    assert err.value.diagnostics[0].code == "PSL503"


def test_screening_rounds_are_bounded(monkeypatch, paper_small):
    import pslc.backend.solve as solve_mod

    m, db = paper_small
    ref = compile(m, db, solver=SolverConfig(screening=False)).solve()
    # with no margin and at most 2 rounds, the second round must hold every hinge
    monkeypatch.setattr(solve_mod, "NEAR", -1e9)
    monkeypatch.setattr(solve_mod, "MAX_ROUNDS", 2)
    sol = compile(m, db, solver=SolverConfig(blocks="whole")).solve()
    assert sol.stats["rounds"] == 2
    assert sol.stats["hinges_solved"] == sol.stats["hinge_candidates"]
    assert sol.objective == pytest.approx(ref.objective, rel=1e-7)


def test_only_components_with_a_violated_hinge_are_solved_again(monkeypatch, paper_small):
    """After a round at the asked tolerance, the components whose hinges it violates are
    solved again on their own (the others are optimal already): the optimum, the
    constraints and the multipliers are those of the full program."""
    import pslc.backend.solve as solve_mod
    from pslc.explain.core import stationarity

    m, db = paper_small
    full_c = compile(m, db, solver=SolverConfig(screening=False, canonical=False))
    full = full_c.solve()
    parts = []
    real = solve_mod._resolve_part

    def spy(t, config, res, part, cand, work):
        parts.append((int(part.sum()), t.n))
        return real(t, config, res, part, cand, work)

    monkeypatch.setattr(solve_mod, "_resolve_part", spy)
    monkeypatch.setattr(solve_mod, "NEAR", -1e9)  # only the violated hinges: more rounds
    c = compile(m, db, solver=SolverConfig(blocks="whole", canonical=False, threads=1))
    sol = c.solve()
    assert parts and all(0 < k < n for k, n in parts)  # a part of the block, not all of it
    assert sol.status is Status.OPTIMAL
    assert sol.objective == pytest.approx(full.objective, rel=1e-7, abs=1e-9)
    assert sol.max_constraint_violation <= 1e-7
    scale = max(1.0, float(np.abs(stationarity(full_c, full)).max()))
    assert np.abs(stationarity(c, sol)).max() <= 1e-6 * scale + 1e-6
