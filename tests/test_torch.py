"""pslc.torch.MAPLayer: forward = pslc's exact solve, backward = implicit KKT gradients,
checked against finite differences (gradcheck, float64), regrounding and cvxpylayers."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

torch = pytest.importorskip("torch")

import pslc.pipeline as pl
from pslc.api import load
from pslc.data.database import ObjectDatabase
from pslc.data.load import load_database
from pslc.data.synthetic import paper_database
from pslc.errors import DataError
from pslc.experiment.psl import load_model
from pslc.front import model_from_text
from pslc.torch import MAPLayer

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def prior_model():
    return load_model("prior", prior=True)


@pytest.fixture(scope="module")
def paper3(prior_model):
    db = paper_database(3, 5, seed=0, prior=0.4)
    return prior_model, db, pl.compile(prior_model, db)


def example(name: str):
    m = load(ROOT / "rules" / "examples" / f"{name}.psl")
    db = load_database(ROOT / "tests" / "fixtures" / "models" / name, model=m).infer
    return m, db, pl.compile(m, db)


def gradcheck(layer, values, weights=True):
    v = values.clone().double().requires_grad_(True)
    args = (v, layer.weights.clone().double().requires_grad_(True)) if weights else (v,)
    return torch.autograd.gradcheck(lambda *a: layer(*a), args, eps=1e-6, atol=1e-6, rtol=1e-4)


# -- import -------------------------------------------------------------------------------
def test_import_pslc_does_not_import_the_layer():
    code = "import sys, pslc; print('pslc.torch' in sys.modules, 'torch' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.split() == ["False", "False"]


def test_without_torch_the_import_error_says_what_to_install():
    code = "import sys; sys.modules['torch'] = None\nimport pslc.torch"
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False)
    assert res.returncode == 1
    assert "pslc.torch needs PyTorch" in res.stderr and "pip install torch==2.13.0" in res.stderr


# -- forward ------------------------------------------------------------------------------
def test_forward_at_the_data_is_pslc_infer(paper3):
    _, _, compiled = paper3
    sol = compiled.solve()
    layer = MAPLayer(compiled, "PRIOR")
    x = layer(layer.default_input)
    assert x.shape == (compiled.program.n_atoms,) and x.dtype == torch.float64
    # the same MAP state: the polished point is at least as good as the solver's
    assert np.abs(x.numpy() - sol.values).max() < 1e-5
    obj = compiled.program.objective(x.numpy(), compiled.weights)
    assert sol.objective - 1e-9 <= obj <= sol.objective + 1e-9
    assert compiled.program.constraint_violation(x.numpy()).max() < 1e-9
    assert layer.last_stats["polished"]
    assert layer.targets[0][0] == "ISTYPE" and len(layer.targets) == layer.n_targets
    assert len(layer.inputs) == layer.n_inputs == len(compiled.program.database.predicates["PRIOR"].observed)


def test_forward_at_other_values_equals_regrounding(prior_model):
    """New input values (zeros included, which the grounder prunes on) give the MAP state of
    data that observes those values: the program is right for every input, not only the data's."""
    db = paper_database(3, 5, seed=1, prior=0.4)
    layer = MAPLayer(pl.compile(prior_model, db), "PRIOR")
    rng = np.random.default_rng(0)
    new = np.round(rng.random(layer.n_inputs), 4)
    new[rng.random(layer.n_inputs) < 0.4] = 0.0
    x = layer(torch.as_tensor(new)).numpy()
    pd = db.predicates["PRIOR"]
    db2 = ObjectDatabase()
    for name, p in db.predicates.items():
        if name == "PRIOR":
            continue
        rows = [db.decode(r) for r in p.observed.args]
        if rows:
            db2.add_observations(name, rows, p.observed.values, arity=p.arity)
        if len(p.targets):
            db2.add_targets(name, [db.decode(r) for r in p.targets.args], arity=p.arity)
    db2.add_observations("PRIOR", [db.decode(r) for r in pd.observed.args], new, arity=3)
    c2 = pl.compile(prior_model, db2)
    ref = c2.solve()
    assert np.abs(x - ref.values).max() < 1e-5  # the solver's accuracy; the objective is tighter
    assert abs(c2.program.objective(x, c2.weights) - ref.objective) < 1e-9
    assert c2.program.constraint_violation(x).max() < 1e-9


def test_a_batch_is_its_rows_solved_alone(paper3):
    _, _, compiled = paper3
    layer = MAPLayer(compiled, "PRIOR", prox=1e-3)
    rng = np.random.default_rng(2)
    V = torch.as_tensor(rng.random((3, layer.n_inputs))).requires_grad_(True)
    G = torch.as_tensor(rng.normal(size=(3, layer.n_targets)))
    X = layer(V)
    (X * G).sum().backward()
    for b in range(3):
        v = V[b].detach().clone().requires_grad_(True)
        x = layer(v)
        (x * G[b]).sum().backward()
        assert torch.allclose(x, X[b], atol=1e-8)
        assert torch.allclose(v.grad, V.grad[b], atol=1e-7)


# -- gradients ----------------------------------------------------------------------------
def test_gradcheck_paper_rules_with_prior(paper3):
    """Squared hinges, the sum-to-one equality active everywhere, atoms on a bound (ρ = 0.01)."""
    _, _, compiled = paper3
    layer = MAPLayer(compiled, "PRIOR", prox=1e-2)
    x = layer(layer.default_input)
    assert (x.numpy() <= 1e-9).any()  # some atoms sit on a bound
    assert layer.last_stats["polished"]
    assert gradcheck(layer, layer.default_input)


def unique_point(layer):
    """Priors scaled to sum to 1.5 per object: every prior hinge is active, the MAP is unique."""
    v = layer.default_input.numpy().reshape(-1, 3) + 0.05
    return torch.as_tensor((1.5 * v / v.sum(1, keepdims=True)).ravel())


def test_gradcheck_paper_rules_without_prox(paper3):
    _, _, compiled = paper3
    layer = MAPLayer(compiled, "PRIOR")
    layer(unique_point(layer))
    assert layer.last_stats["polished"]
    assert gradcheck(layer, unique_point(layer))


def test_flat_directions_get_no_gradient(paper3):
    """Without prox, an object none of whose potentials is active has a whole face of MAP
    states; the layer returns the solver's point and a zero derivative along that face."""
    _, _, compiled = paper3
    layer = MAPLayer(compiled, "PRIOR")
    v = layer.default_input.clone()
    kkt = layer.solve(v.numpy()[None], layer.weights.numpy())
    touched = np.asarray(abs(kkt.pots.A[np.flatnonzero(kkt.curv)]).sum(0)).ravel() > 0
    flat = np.flatnonzero(~touched & ~kkt.fixed)
    assert len(flat)
    J = torch.autograd.functional.jacobian(lambda a: layer(a), v)
    assert J[flat].abs().max() == 0
    assert J.abs().max() > 0.1


def test_gradcheck_paper_rules_batch(paper3):
    _, _, compiled = paper3
    layer = MAPLayer(compiled, "PRIOR", prox=1e-2)
    rng = np.random.default_rng(3)
    V = torch.as_tensor(np.clip(layer.default_input.numpy() + 0.2 * rng.normal(size=(2, layer.n_inputs)), 0.01, 0.99))
    assert gradcheck(layer, V)


@pytest.mark.parametrize("name, pred, point", [("social", "KNOWS", "data"), ("topics", "HASWORD", "data"),
                                              ("topics", "CITES", "random")])
def test_gradcheck_example_models(name, pred, point):
    """Linear hinges (on their kink too), `<=`/`>=` hard constraints, sums, arithmetic rules.
    CITES is 1 everywhere in the data, where `Cites(D1, D2) & InCat(D2, C) >> InCat(D1, C)`
    puts many hinges exactly on their kink with a multiplier at 0 or w (a point where the MAP
    state is not differentiable); the check uses a seeded interior point instead."""
    _, _, compiled = example(name)
    layer = MAPLayer(compiled, pred, prox=1e-2)
    v = layer.default_input
    if point == "random":
        v = torch.as_tensor(np.random.default_rng(0).uniform(0.2, 0.9, layer.n_inputs))
    layer(v)
    assert layer.last_stats["polished"], layer.last_stats
    kkt = layer.solve(v.numpy()[None], layer.weights.numpy())
    if name == "topics":
        assert kkt.kink.any()  # linear hinges on their kink, held as equalities
    assert gradcheck(layer, v)


def test_active_linear_hinges_and_inequality_constraints_are_covered():
    """The example points really have what the gradchecks claim to test."""
    _, _, compiled = example("social")
    layer = MAPLayer(compiled, "KNOWS", prox=1e-2)
    v = layer.default_input
    layer(v)
    kkt = layer.solve(v.numpy()[None], layer.weights.numpy())
    lin = (kkt.pots.power == 1) & kkt.pots.hinge
    assert (lin & (kkt.lin | kkt.kink)).any()  # linear hinges that are on, or on their kink
    le = kkt.cons.sense != 0
    assert le[kkt.con_active].any()  # a tight `>=` constraint


def test_gradient_with_respect_to_weights_is_scale_free(paper3):
    """The MAP state does not depend on the weights' scale (without prox): w · ∂ℓ/∂w = 0."""
    _, _, compiled = paper3
    layer = MAPLayer(compiled, "PRIOR")
    w = layer.weights.clone().requires_grad_(True)
    x = layer(layer.default_input, w)
    (x * torch.linspace(-1, 1, x.shape[0], dtype=x.dtype)).sum().backward()
    assert abs(float(w.detach() @ w.grad)) < 1e-6 * float(w.grad.abs().sum())
    assert float(w.grad.abs().sum()) > 0


def test_bilevel_gradient_is_the_layers(paper3):
    """The learner and the layer share one implementation (pslc.learn.implicit)."""
    from pslc.learn.bilevel import map_gradient

    _, _, compiled = paper3
    layer = MAPLayer(compiled, "PRIOR")
    w = layer.weights.clone().requires_grad_(True)
    x = layer(layer.default_input, w)
    g = torch.linspace(0, 1, x.shape[0], dtype=x.dtype)
    (x * g).sum().backward()
    ref = map_gradient(compiled.program, compiled.weights, x.detach().numpy(), g.numpy())
    assert np.allclose(ref[layer.weighted_rules], w.grad.numpy(), atol=1e-7)


def test_same_gradients_as_cvxpylayers(prior_model):
    pytest.importorskip("cvxpylayers")
    from pslc.torch.reference import cvxpy_layer

    db = paper_database(2, 4, seed=0, prior=0.4)
    layer = MAPLayer(pl.compile(prior_model, db), "PRIOR", prox=1e-2)
    cvx, _ = cvxpy_layer(layer)
    g = torch.as_tensor(np.random.default_rng(0).normal(size=layer.n_targets))
    grads, outs = [], []
    for f in (lambda v: layer(v),
              lambda v: cvx(v, solver_args={"solve_method": "Clarabel", "mode": "dense", "tol_gap_abs": 1e-12,
                                            "tol_gap_rel": 1e-12, "tol_feas": 1e-12})[0]):
        v = layer.default_input.clone().requires_grad_(True)
        x = f(v)
        (x * g).sum().backward()
        grads.append(v.grad)
        outs.append(x.detach())
    assert torch.allclose(outs[0], outs[1], atol=1e-8)
    assert (grads[0] - grads[1]).abs().max() < 1e-6
    assert grads[0].abs().max() > 1e-2


# -- errors -------------------------------------------------------------------------------
def test_input_must_be_a_closed_predicate_with_observations(paper3):
    _, _, compiled = paper3
    for name in ("ISTYPE", "NOPE"):
        with pytest.raises(DataError) as err:
            MAPLayer(compiled, name)
        assert err.value.diagnostics[0].code == "PSL730"


def test_unlisted_atoms_of_the_input_are_refused():
    m = model_from_text("1.0: Q(X) & ~P(X) >> T(X) ^2\n1.0: Q(X) >> T(X) ^2\n0.5: ~T(X) ^2\n")
    db = ObjectDatabase()
    db.add_observations("P", [("a",)], [0.3])
    db.add_observations("Q", [("a",), ("b",)], [0.5, 0.9])
    db.add_targets("T", [("a",), ("b",)])
    with pytest.raises(DataError) as err:
        MAPLayer(pl.compile(m, db), "P")
    assert err.value.diagnostics[0].code == "PSL731"
    db.add_observations("P", [("b",)], [0.0])
    layer = MAPLayer(pl.compile(m, db), "P")
    assert layer.n_inputs == 2


def test_bad_calls(paper3):
    _, _, compiled = paper3
    layer = MAPLayer(compiled, "PRIOR")
    v = layer.default_input
    bad = [lambda: layer(v[:-1]), lambda: layer(v.reshape(1, 1, -1)),
           lambda: layer(torch.full_like(v, float("nan"))),
           lambda: layer(v, -layer.weights), lambda: layer(v, layer.weights[:-1]),
           lambda: MAPLayer(compiled, "PRIOR", prox=-1.0)]
    for call in bad:
        with pytest.raises(DataError) as err:
            call()
        assert err.value.diagnostics[0].code == "PSL732"


# -- docs ---------------------------------------------------------------------------------
def test_docs_torch_example_runs(monkeypatch):
    import doctest

    monkeypatch.chdir(ROOT)
    result = doctest.testfile(str(ROOT / "docs" / "torch.md"), module_relative=False,
                              optionflags=doctest.NORMALIZE_WHITESPACE)
    assert result.attempted >= 10 and result.failed == 0
