"""Weight learning: one grounding per learning run, the learners' defining properties,
the warm-started MAP solver against Clarabel, and clear errors."""

from __future__ import annotations

from itertools import pairwise

import numpy as np
import pytest
from helpers_learn import (
    KNOWN_WEIGHTS,
    known_database,
    known_rules,
    paper_data,
    paper_rules_file,
    spearman,
)
from pydantic import ValidationError

import pslc
from pslc import pipeline
from pslc.api import load
from pslc.data.database import ObjectDatabase
from pslc.data.load import load_database
from pslc.errors import DataError
from pslc.learn import LearnConfig, learn
from pslc.learn.bilevel import map_gradient, supervised_loss
from pslc.learn.mapsolve import FastMap, Projector, Structure, Unsupported
from pslc.learn.mple import PseudoLikelihood
from pslc.learn.problem import LearningProblem
from pslc.learn.rewrite import format_weight

METHODS = ["mle", "mple", "perceptron", "bilevel-mse", "bilevel-bce"]


@pytest.fixture(scope="module")
def paper(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("paper")
    model = load(paper_rules_file(tmp))
    data = paper_data(tmp / "train", images=12, objects=6, seed=0)
    db = load_database(str(data), model=model, partition="learn").infer
    return model, db, pipeline.compile(model, db)


# -- no regrounding ---------------------------------------------------------------------
@pytest.mark.parametrize("method", METHODS)
def test_learning_grounds_once(paper, monkeypatch, method):
    model, db, _ = paper
    calls = []
    real = pipeline.ground

    def counting(*a, **k):
        calls.append(1)
        return real(*a, **k)

    monkeypatch.setattr(pipeline, "ground", counting)
    res = learn(model, db, LearnConfig(method=method, steps=4))
    assert len(calls) == 1, "learning must ground exactly once"
    assert res.stats["map_solves"] >= (0 if method == "mple" else 1)
    # a compiled program is reused as it is: no grounding at all
    calls.clear()
    compiled = pipeline.compile(model, db)
    calls.clear()
    learn(compiled, config=LearnConfig(method=method, steps=3))
    assert calls == []


def test_clarabel_path_grounds_once(paper, monkeypatch):
    model, db, _ = paper
    calls = []
    real = pipeline.ground
    monkeypatch.setattr(pipeline, "ground", lambda *a, **k: calls.append(1) or real(*a, **k))
    res = learn(model, db, LearnConfig(method="mle", steps=3, solver="clarabel"))
    assert calls == [1]
    assert res.stats["clarabel_solves"] == 3 and res.solver.startswith("clarabel")


# -- the warm-started MAP solver ----------------------------------------------------------
def test_fast_map_matches_clarabel(paper):
    _, _, compiled = paper
    fm = FastMap.build(compiled.program)
    assert isinstance(fm, FastMap), fm
    rng = np.random.default_rng(0)
    w0 = np.nan_to_num(compiled.weights)
    x = None
    for k in range(4):
        w = w0 * np.exp(0.5 * rng.standard_normal(len(w0))) if k else w0
        res = fm.solve(w, x, tol=1e-9)
        ref = compiled.with_weights(np.where(np.isnan(compiled.weights), np.nan, w)).solve()
        assert res.converged
        assert res.objective <= ref.objective + 1e-7 * max(1.0, abs(ref.objective))
        assert res.objective >= ref.objective - 1e-6 * max(1.0, abs(ref.objective))
        assert compiled.program.constraint_violation(res.x).max() < 1e-9
        x = res.x


def test_projector_is_euclidean_projection():
    rng = np.random.default_rng(3)
    for _ in range(200):
        n = int(rng.integers(2, 9))
        block = np.full(n, -1)
        perm = rng.permutation(n)
        rhs, eq = [], []
        pos = 0
        while pos < n - 1 and rng.random() < 0.7:
            k = int(rng.integers(1, min(4, n - pos) + 1))
            block[perm[pos:pos + k]] = len(rhs)
            rhs.append(rng.uniform(0.2, 0.9 * k))
            eq.append(bool(rng.integers(0, 2)))
            pos += k
        st = Structure(np.zeros(n), np.ones(n), block, np.array(rhs), np.array(eq, dtype=bool))
        y = rng.normal(0.5, 1.0, n)
        x = Projector(st)(y)
        # feasible
        assert np.all(x >= -1e-12) and np.all(x <= 1 + 1e-12)
        for b in range(len(rhs)):
            s = x[block == b].sum()
            assert (abs(s - rhs[b]) < 1e-9) if eq[b] else (s <= rhs[b] + 1e-9)
        # optimal: no feasible random point is closer to y
        for _ in range(30):
            z = Projector(st)(x + 0.05 * rng.standard_normal(n))
            assert np.sum((z - y) ** 2) >= np.sum((x - y) ** 2) - 1e-9


# -- the learners ---------------------------------------------------------------------------
@pytest.mark.parametrize("seed", [0, 1])
def test_mle_recovers_weight_ranking(seed):
    model = pslc.load_model_text(known_rules(1.0))
    db = known_database(400, seed)
    res = learn(model, db, LearnConfig(method="mle"))
    rho = spearman(res.weights[:len(KNOWN_WEIGHTS)], KNOWN_WEIGHTS)
    assert rho >= 0.8, (rho, res.weights)


def test_mple_recovers_weight_ranking():
    model = pslc.load_model_text(known_rules(1.0))
    res = learn(model, known_database(400, 0), LearnConfig(method="mple", steps=100, step_size=2.0))
    assert spearman(res.weights[:len(KNOWN_WEIGHTS)], KNOWN_WEIGHTS) >= 0.8


@pytest.mark.parametrize("kind", ["bilevel-mse", "bilevel-bce"])
def test_bilevel_loss_never_increases(paper, kind):
    _, _, compiled = paper
    res = learn(compiled, config=LearnConfig(method=kind, steps=15))
    losses = res.losses
    assert len(losses) >= 2
    assert all(b <= a + 1e-12 for a, b in pairwise(losses))
    first = LearningProblem(compiled, LearnConfig(method=kind).resolved())
    x0 = first.map_state(first.initial_params())
    y = np.nan_to_num(first.truth)
    l0, _ = supervised_loss(x0, y, first.labelled, kind.split("-")[1])
    assert losses[-1] < l0


def test_implicit_gradient_matches_finite_differences():
    # two squared rules pulling one atom up against a squared prior: the MAP state is
    # interior and smooth in the weights, x* = (w1 o1 + w2 o2) / (w1 + w2 + w3)
    model = pslc.load_model_text("1.0: A(X) >> T(X) ^2\n2.0: B(X) >> T(X) ^2\n0.5: ~T(X) ^2\n")
    db = ObjectDatabase()
    db.add_observations("A", [("a",), ("b",)], [0.9, 0.6])
    db.add_observations("B", [("a",), ("b",)], [0.4, 0.8])
    db.add_targets("T", [("a",), ("b",)])
    db.add_truth("T", [("a",), ("b",)], [0.7, 0.2])
    compiled = pipeline.compile(model, db)
    prog = compiled.program
    w = np.array([1.0, 2.0, 0.5])
    y = np.array([0.7, 0.2])
    mask = np.ones(2, dtype=bool)

    def loss(wv):
        x = compiled.with_weights(wv).solve().values
        return supervised_loss(x, y, mask, "mse")

    x = compiled.with_weights(w).solve().values
    _, dldx = loss(w)
    g = map_gradient(prog, w, x, dldx)
    eps = 1e-5
    fd = np.array([(loss(w + eps * e)[0] - loss(w - eps * e)[0]) / (2 * eps) for e in np.eye(3)])
    assert np.allclose(g, fd, rtol=1e-4, atol=1e-7), (g, fd)
    assert abs(float(g @ w)) < 1e-8  # the MAP state does not depend on the weights' scale


def test_mple_integration_is_exact():
    from scipy.integrate import quad

    model = pslc.load_model_text("1.3: A(X) >> T(X) ^2\n0.7: ~T(X) ^2\n2.0: T(X) >> B(X) ^2\n0.4: ~T(X)\n")
    db = ObjectDatabase()
    db.add_observations("A", [("a",)], [0.8])
    db.add_observations("B", [("a",)], [0.3])
    db.add_targets("T", [("a",)])
    db.add_truth("T", [("a",)], [0.6])
    compiled = pipeline.compile(model, db)
    prog = compiled.program
    fm = FastMap.build(prog)
    w = np.array([1.3, 0.7, 2.0, 0.4])
    pl = PseudoLikelihood(prog, fm.st, np.array([0.6]), np.array([True]), 4)
    expected, observed, _ = pl.expectations(w)

    phis = [lambda t: max(0.0, 0.8 - t) ** 2, lambda t: t * t, lambda t: max(0.0, t - 0.3) ** 2, lambda t: t]

    def energy(t):
        return sum(wi * f(t) for wi, f in zip(w, phis))

    z = quad(lambda t: np.exp(-energy(t)), 0, 1, points=[0.3, 0.8], epsabs=1e-14, epsrel=1e-13)[0]
    for r, f in enumerate(phis):
        e = quad(lambda t, f=f: f(t) * np.exp(-energy(t)), 0, 1, points=[0.3, 0.8], epsabs=1e-14,
                 epsrel=1e-13)[0] / z
        assert abs(expected[r] - e) < 1e-10, (r, expected[r], e)
        assert abs(observed[r] - f(0.6)) < 1e-12


def test_perceptron_weights_on_simplex_and_reference_defaults(paper):
    _, _, compiled = paper
    res = learn(compiled, config=LearnConfig(method="perceptron"))
    w = res.params
    assert abs(w.sum() - 1.0) < 1e-9 and np.all(w > 0)
    assert res.converged and res.stop_reason == "converged"


@pytest.mark.parametrize("method", METHODS)
def test_deterministic_for_a_seed(paper, method):
    _, _, compiled = paper
    a = learn(compiled, config=LearnConfig(method=method, steps=5, seed=7))
    b = learn(compiled, config=LearnConfig(method=method, steps=5, seed=7))
    assert np.array_equal(a.weights, b.weights, equal_nan=True)
    assert a.losses == b.losses


def test_callback_reports_progress_and_can_stop(paper):
    _, _, compiled = paper
    seen = []

    def cb(it):
        seen.append((it.step, it.loss))
        return it.step < 2

    res = learn(compiled, config=LearnConfig(method="mle", steps=25), callback=cb)
    assert [s for s, _ in seen] == [0, 1, 2]
    assert res.stop_reason == "callback" and len(res.history) == 3
    assert all(np.isfinite(l) for _, l in seen)


def test_convergence_stops_before_the_step_limit(paper):
    _, _, compiled = paper
    res = learn(compiled, config=LearnConfig(method="mle", steps=500, tolerance=1e-3))
    assert res.converged and len(res.history) < 500


def test_weights_stay_non_negative(paper):
    _, _, compiled = paper
    res = learn(compiled, config=LearnConfig(method="mle", steps=10, step_size=50.0))
    soft = ~np.isnan(res.weights)
    assert np.all(res.weights[soft] >= 0)
    assert np.isnan(res.weights[-1])  # the hard sum-to-one constraint stays hard


def test_latent_targets_are_inferred():
    model = pslc.load_model_text("1.0: A(X) >> T(X) ^2\n1.0: T(X) >> U(X) ^2\n0.5: ~U(X) ^2\n")
    db = ObjectDatabase()
    db.add_observations("A", [("a",), ("b",)], [0.9, 0.2])
    db.add_targets("T", [("a",), ("b",)])
    db.add_targets("U", [("a",), ("b",)])
    db.add_truth("U", [("a",), ("b",)], [0.8, 0.1])
    for method in ("mle", "perceptron", "bilevel-mse"):
        res = learn(model, db, LearnConfig(method=method, steps=5))
        assert any(d.code == "PSL706" for d in res.notes)
        assert res.stats["latent_solves"] >= (1 if method != "bilevel-mse" else 0)


def test_config_is_validated():
    with pytest.raises(ValidationError):
        LearnConfig(method="sgd")
    with pytest.raises(ValidationError):
        LearnConfig(steps=0)
    with pytest.raises(ValidationError):
        LearnConfig(step_size=-1.0)
    with pytest.raises(ValidationError):
        LearnConfig(bogus=1)
    cfg = LearnConfig(method="mle").resolved()
    assert (cfg.steps, cfg.step_size, cfg.scale_step, cfg.scale_gradient) == (25, 0.2, True, True)
    cfg = LearnConfig(method="perceptron").resolved()
    assert (cfg.steps, cfg.step_size, cfg.entropy_regularization, cfg.tolerance) == (500, 0.1, 10.0, 1e-3)


# -- errors ---------------------------------------------------------------------------------
def test_model_without_targets_is_a_clear_error():
    model = pslc.load_model_text("1.0: A(X) >> B(X) ^2\n")
    db = ObjectDatabase()
    db.add_observations("A", [("a",)], [1.0])
    db.add_observations("B", [("a",)], [0.0])
    with pytest.raises(DataError) as e:
        learn(model, db)
    assert e.value.diagnostics[0].code == "PSL701"


def test_targets_without_truth_is_a_clear_error():
    model = pslc.load_model_text("1.0: A(X) >> B(X) ^2\n")
    db = ObjectDatabase()
    db.add_observations("A", [("a",)], [1.0])
    db.add_targets("B", [("a",)])
    with pytest.raises(DataError) as e:
        learn(model, db)
    assert e.value.diagnostics[0].code == "PSL702"
    assert "truth" in e.value.diagnostics[0].help


def test_all_hard_model_is_a_clear_error():
    model = pslc.load_model_text("A(X) >> B(X) .\n")
    db = ObjectDatabase()
    db.add_observations("A", [("a",)], [1.0])
    db.add_targets("B", [("a",)])
    db.add_truth("B", [("a",)], [1.0])
    with pytest.raises(DataError) as e:
        learn(model, db)
    assert e.value.diagnostics[0].code == "PSL704"


def test_weight_tokens_are_valid_psl_numbers():
    from pslc.syntax.grammar import __name__ as _  # noqa: F401  (the grammar is importable)

    for w in (0.0, 1.0, 0.768, 3.2e-5, 1e-12, 123456.0, 2.5e7, 0.1 + 0.2):
        s = format_weight(w)
        assert "+" not in s and not s.endswith(".")
        assert abs(float(s) - w) <= 1e-5 * max(w, 1e-300)
        m = pslc.load_model_text(f"{s}: A(X) >> B(X) ^2\n")
        assert abs(m.rules[0].weight - float(s)) < 1e-15 * max(1, w)


def test_fast_solver_handles_linear_terms_and_bounds():
    # a linear prior, a squared rule, a hard single-atom bound and an `<=` sum block
    model = pslc.load_model_text(
        "0.3: ~T(X)\n2.0: A(X) >> T(X) ^2\n1.0: T(X) >> U(X) ^2\n0.2: ~U(X) ^2\n"
        "B(X) >> T(X) .\nT(X) + U(X) <= 1 .\n")
    db = ObjectDatabase()
    db.add_observations("A", [("a",), ("b",), ("c",)], [0.9, 0.5, 0.1])
    db.add_observations("B", [("a",), ("b",), ("c",)], [0.0, 0.7, 0.3])
    db.add_targets("T", [("a",), ("b",), ("c",)])
    db.add_targets("U", [("a",), ("b",), ("c",)])
    compiled = pipeline.compile(model, db)
    fm = FastMap.build(compiled.program)
    assert isinstance(fm, FastMap), fm
    for w in ([0.3, 2.0, 1.0, 0.2], [1.5, 0.4, 3.0, 0.1], [0.0, 1.0, 0.0, 2.0]):
        wr = np.array(w + [np.nan, np.nan])
        res = fm.solve(np.nan_to_num(wr))
        ref = compiled.with_weights(wr).solve()
        assert res.converged
        assert res.objective == pytest.approx(ref.objective, rel=1e-6, abs=1e-8)
        assert compiled.program.constraint_violation(res.x).max() < 1e-9


def test_linear_hinges_fall_back_to_clarabel():
    model = pslc.load_model_text("1.0: A(X) >> T(X)\n1.0: ~T(X)\n0.5: A(X) & T(X) >> U(X)\n1.0: ~U(X)\n")
    db = ObjectDatabase()
    names = [("a",), ("b",), ("c",), ("d",)]
    db.add_observations("A", names, [0.9, 0.6, 0.3, 0.1])
    db.add_targets("T", names)
    db.add_targets("U", names)
    db.add_truth("T", names, [1.0, 1.0, 0.0, 0.0])
    db.add_truth("U", names, [1.0, 0.0, 0.0, 0.0])
    assert isinstance(FastMap.build(pipeline.compile(model, db).program), Unsupported)
    res = learn(model, db, LearnConfig(method="mle", steps=5))
    assert res.solver.startswith("clarabel") and res.stats["clarabel_solves"] == 5
    res = learn(model, db, LearnConfig(method="bilevel-mse", steps=5))
    assert all(b <= a + 1e-12 for a, b in pairwise(res.losses))


def test_rules_split_from_one_written_rule_share_their_weight(tmp_path):
    from pslc.learn.rewrite import rewrite_text

    model = pslc.load_model_text("0.5: T(X, +C) <= 1 ^2 {C: A(C) | B(C)}\n1.0: S(X) >> T(X, 'a') ^2\n"
                                 "1.0: ~T(X, C) ^2\n")
    assert model.rules[0].split_of == model.rules[1].split_of == 0
    db = ObjectDatabase()
    db.add_observations("A", [("a",)], [1.0])
    db.add_observations("B", [("b",)], [1.0])
    db.add_observations("S", [("x",), ("y",)], [0.9, 0.8])
    rows = [("x", "a"), ("x", "b"), ("y", "a"), ("y", "b")]
    db.add_targets("T", rows)
    db.add_truth("T", rows, [0.9, 0.0, 0.6, 0.1])
    res = learn(model, db, LearnConfig(method="mle", steps=5, step_size=5.0))
    assert res.weights[0] == res.weights[1] and len(res.params) == 3
    text = rewrite_text(model, res.weights)
    again = pslc.load_model_text(text)
    assert [r.weight for r in again.rules] == pytest.approx([float(format_weight(w)) for w in res.weights])


def test_sampled_pseudo_likelihood_is_seeded_and_agrees_with_the_exact_one():
    model = pslc.load_model_text(known_rules(1.0))
    db = known_database(40, 0)
    cfg = {"method": "mple", "steps": 10, "step_size": 2.0}
    a = learn(model, db, LearnConfig(mple_blocks="sampled", seed=3, **cfg))
    b = learn(model, db, LearnConfig(mple_blocks="sampled", seed=3, **cfg))
    exact = learn(model, db, LearnConfig(**cfg))
    assert np.array_equal(a.weights, b.weights)
    # the same direction of change for every rule, close in size
    d_s, d_e = a.weights - 1.0, exact.weights - 1.0
    assert np.all(np.sign(d_s) == np.sign(d_e))
    assert np.allclose(a.weights, exact.weights, atol=0.15)


def test_implicit_gradient_with_a_sum_constraint():
    model = pslc.load_model_text("1.0: A(X) >> T(X, 'x') ^2\n1.5: B(X) >> T(X, 'y') ^2\n"
                                 "0.7: C(X) >> T(X, 'z') ^2\n0.4: ~T(X, K) ^2\nT(X, +K) = 1 .\n")
    db = ObjectDatabase()
    ents = [("a",), ("b",), ("c",)]
    db.add_observations("A", ents, [0.9, 0.3, 0.5])
    db.add_observations("B", ents, [0.2, 0.8, 0.4])
    db.add_observations("C", ents, [0.4, 0.1, 0.6])
    rows = [(e[0], k) for e in ents for k in ("x", "y", "z")]
    db.add_targets("T", rows)
    db.add_truth("T", rows, [1, 0, 0, 0, 1, 0, 0, 0, 1])
    compiled = pipeline.compile(model, db)
    w = np.array([1.0, 1.5, 0.7, 0.4, np.nan])
    y = np.array([1, 0, 0, 0, 1, 0, 0, 0, 1], float)
    mask = np.ones(9, dtype=bool)
    fm = FastMap.build(compiled.program)

    def loss(wv):
        x = fm.solve(np.nan_to_num(wv), tol=1e-12).x
        return x, supervised_loss(x, y, mask, "bce")

    x, (_, dldx) = loss(w)
    g = map_gradient(compiled.program, w, x, dldx)
    eps = 1e-6
    fd = []
    for k in range(4):
        e = np.zeros(5)
        e[k] = eps
        fd.append((loss(w + e)[1][0] - loss(w - e)[1][0]) / (2 * eps))
    assert np.allclose(g[:4], fd, rtol=1e-4, atol=1e-7), (g, fd)
    assert abs(float(np.nansum(g * w))) < 1e-7 and g[4] == 0.0


def test_docstring_examples():
    import doctest

    import pslc.learn.weights

    assert doctest.testmod(pslc.learn.weights).failed == 0
