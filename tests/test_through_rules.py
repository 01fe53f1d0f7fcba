"""network.train_through_rules: fine-tuning ERFNet through the rules + prior model."""

from __future__ import annotations

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from pslc.errors import ConfigError
from pslc.experiment import through_rules as tr
from pslc.experiment.config import ExperimentConfig, load_config, merge
from pslc.experiment.config import validate as validate_config
from pslc.experiment.measure import GROUP_OF, object_scores, oracle
from pslc.scenes.classes import PSL_CLASSES

IDS = [GROUP_OF[c] for c in PSL_CLASSES]


def _config(**over):
    return validate_config(merge(ExperimentConfig().model_dump(mode="json"), over))


# ------------------------------------------------------------------ configuration ----
def test_off_by_default_and_validated(tmp_path):
    assert ExperimentConfig().network.train_through_rules.loss == "off"
    cfg = _config(network={"train_through_rules": {"loss": "energy", "steps": 7}})
    assert cfg.network.train_through_rules.steps == 7
    with pytest.raises(ConfigError, match="train_through_rules.bogus: unknown key"):
        _config(network={"train_through_rules": {"bogus": 1}})
    with pytest.raises(ConfigError, match="train_through_rules.loss"):
        _config(network={"train_through_rules": {"loss": "sometimes"}})
    bad = tmp_path / "bad.yaml"
    bad.write_text("network:\n  source: predictions\n  predictions: preds\n"
                   "  train_through_rules: {loss: map}\n")
    with pytest.raises(ConfigError, match="needs a network to fine-tune") as e:
        load_config(bad)
    assert e.value.diagnostics[0].code == "PSL750"


def test_off_leaves_the_network_alone():
    class Ctx:
        config = ExperimentConfig()

    info = {"source": "train"}
    assert tr.stage_finetune(Ctx(), None, "k", info, None, None, "w", None, "t") == ("k", info)


# ------------------------------------------------------------------ the pieces ----
@pytest.fixture(scope="module")
def frames():
    from pslc.experiment.config import SplitConfig
    from pslc.experiment.data import Split

    fs = Split("train", SplitConfig(count=3, seed=0, size=(128, 256))).frames()
    return fs


@pytest.fixture(scope="module")
def prepared(frames):
    """Per frame: oracle objects and a built item (paper rules + prior, file weights)."""
    from pslc.experiment.measure import features
    from pslc.experiment.psl import Rows, load_model, transfer_weights
    from pslc.scenes.config import SceneConfig
    from pslc.scenes.segmentation import ground_truth

    scenes = SceneConfig()
    rows, objs = Rows.empty(), []
    for f in frames:
        of = oracle(f, scenes)
        rows.add_frame(f.id, of.objects, features(of, f.rgb, ground_truth(f.labels13), scenes))
        objs.append(of.objects)
    paper = load_model("paper")
    w = np.array([np.nan if r.weight is None else r.weight for r in paper.rules], dtype=float)
    prior = load_model("prior", prior=True)
    wp = transfer_weights(paper, w, prior, 1.0)
    items = [tr.build_item(f, o, rows, prior, wp, 1e-3) for f, o in zip(frames, objs)]
    assert sum(it.layer is not None for it in items) >= 2
    return objs, items, rows, prior, wp


def test_prior_is_the_experiments_mean_probability(frames, prepared):
    objs, items, *_ = prepared
    rng = np.random.default_rng(0)
    f, it, ob = next((f, it, o) for f, it, o in zip(frames, items, objs) if o)
    logits = torch.as_tensor(rng.normal(size=(13, *f.labels13.shape)))
    probs = torch.softmax(logits, dim=0)
    mine = tr.object_prior(probs, it.boxes, IDS).numpy()
    hw13 = np.moveaxis(probs.numpy(), 0, 2)
    labels = hw13.argmax(axis=2)
    for k, obj in enumerate(ob):
        want = object_scores(obj, labels, hw13)["mean"]
        assert mine[k] == pytest.approx([want[c] for c in PSL_CLASSES], abs=1e-12)


def test_energy_loss_is_the_models_energy_at_the_truth(prepared):
    """energy_at_truth(v) = the program's objective at the true classes with PRIOR = v."""
    import pslc.pipeline as pl

    _objs, items, rows, prior, wp = prepared
    it = next(i for i in items if i.layer is not None)
    rng = np.random.default_rng(1)
    v = rng.random(it.layer.n_inputs)
    image = it.layer.inputs[0][1][2]
    fr = tr.frame_rows(rows, image)
    fr.prior = [(a[0], a[1], a[2], float(x)) for (_, a), x in zip(it.layer.inputs, v)]
    compiled = pl.compile(prior, fr.database(prior=True), weights=wp)
    # the compiled program lists ISTYPE in the same order as the layer's targets
    truth = it.truth.numpy()
    want = compiled.program.objective(truth, np.nan_to_num(compiled.weights))
    got = float(tr.energy_at_truth(it, torch.as_tensor(v)))
    # rules whose every target is fixed by the observations are constants left out by the layer
    v2 = rng.random(it.layer.n_inputs)
    fr.prior = [(a[0], a[1], a[2], float(x)) for (_, a), x in zip(it.layer.inputs, v2)]
    c2 = pl.compile(prior, fr.database(prior=True), weights=wp)
    want2 = c2.program.objective(truth, np.nan_to_num(c2.weights))
    got2 = float(tr.energy_at_truth(it, torch.as_tensor(v2)))
    assert got2 - got == pytest.approx(want2 - want, rel=1e-9, abs=1e-9)
    assert got >= 0


@pytest.mark.parametrize("loss", ["map", "energy"])
def test_rules_loss_gradient_matches_finite_differences(frames, prepared, loss):
    """The gradient of the rules loss w.r.t. the network's softmax (pooling + layer)."""
    _objs, items, *_ = prepared
    k = next(i for i, it in enumerate(items) if it.layer is not None)
    it = items[k]
    rng = np.random.default_rng(2)
    shape = (13, *frames[k].labels13.shape)
    p0 = torch.softmax(torch.as_tensor(rng.normal(size=shape)), dim=0)
    d = torch.as_tensor(rng.normal(size=shape))

    def f(p):
        m, e = tr._rules_losses(it, p, IDS, loss)
        return m if loss == "map" else e

    p = p0.clone().requires_grad_(True)
    f(p).backward()
    g = float((p.grad * d).sum())
    eps = 1e-6
    with torch.no_grad():
        fd = (float(f(p0 + eps * d)) - float(f(p0 - eps * d))) / (2 * eps)
    assert abs(g) > 1e-6
    assert g == pytest.approx(fd, rel=1e-5, abs=1e-7)


# ------------------------------------------------------------------ the loop ----
def _tiny_net():
    from pslc.vision.erfnet import ERFNet

    torch.manual_seed(0)
    return ERFNet(13, width=0.25).eval()


def _params(model):
    return torch.cat([p.detach().flatten() for p in model.parameters()])


def _run(items, cfg, partial=None, progress=None):
    return tr.finetune(_tiny_net(), [lambda it=it: it for it in items], cfg, np.ones(13),
                       lambda h, w: (h, w), partial, progress)


def test_finetune_is_seeded_and_resumes_bit_for_bit(prepared, tmp_path):
    _, items, *_ = prepared
    cfg = tr.ThroughRulesConfig(loss="map", steps=4, frames_per_step=2, checkpoint_every=2, lr=1e-3)
    a, ha = _run(items, cfg)
    b, hb = _run(items, cfg)
    assert torch.equal(_params(a), _params(b)) and ha == hb
    assert len(ha["map"]) == 4 and all(np.isfinite(ha["map"]))

    partial = tmp_path / "ft.partial.pt"

    def stop(step, hist):
        if step == 3:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        _run(items, cfg, partial, stop)
    assert partial.is_file()  # the checkpoint of step 2
    c, hc = _run(items, cfg, partial)
    assert torch.equal(_params(a), _params(c)) and hc == ha


def test_the_rules_loss_moves_the_network_and_the_control_does_not_see_it(prepared):
    _, items, *_ = prepared
    start = _params(_tiny_net())
    only_rules = {"steps": 2, "frames_per_step": 2, "segmentation_weight": 0.0, "lr": 1e-3}
    for loss in ("map", "energy"):
        m, _ = _run(items, tr.ThroughRulesConfig(loss=loss, **only_rules))
        assert not torch.equal(_params(m), start), loss
    seg, h_seg = _run(items, tr.ThroughRulesConfig(loss="segmentation", steps=2, lr=1e-3))
    seg_map, h_map = _run(items, tr.ThroughRulesConfig(loss="map", steps=2, lr=1e-3, rules_weight=0.0))
    # the control equals a map fine-tune with rules_weight 0 (the rules loss is only measured)
    assert torch.allclose(_params(seg), _params(seg_map), atol=1e-6)
    assert h_seg["map"] == pytest.approx(h_map["map"], abs=1e-5)


def test_step_frames_cover_each_epoch():
    seen = [i for s in range(5) for i in tr.step_frames(5, 2, s, seed=3)]
    assert sorted(seen[:5]) == list(range(5)) and sorted(seen[5:10]) == list(range(5))
    assert tr.step_frames(5, 2, 1, seed=3) == tr.step_frames(5, 2, 1, seed=3)


# ------------------------------------------------------------------ in the experiment ----
TINY = {
    "name": "tiny",
    "data": {"train": {"source": "generated", "count": 3, "seed": 0, "size": [128, 256]},
             "test": {"source": "generated", "count": 2, "seed": 1, "size": [128, 256]}},
    "network": {"train": {"epochs": 1, "width": 0.25, "max_steps": 2, "input_size": [64, 128]},
                "quality": {"min_miou": None, "min_object_iou": None},
                "train_through_rules": {"loss": "map", "steps": 3, "checkpoint_every": 2}},
    "learn": {"method": "mle", "steps": 2},
    "conditions": {"corruptions": ["fog"], "severities": [5]},
    "figures": {"histograms": ["clean"]},
}


def test_the_experiment_fine_tunes_caches_and_compares(tmp_path, capsys):
    from pslc.experiment import through_rules_compare as cmp
    from pslc.experiment.run import run_experiment

    cache = str(tmp_path / "cache")
    base = merge(TINY, {"network": {"train_through_rules": {"loss": "off"}}, "runtime": {"cache_dir": cache}})
    r0 = run_experiment(validate_config(base), tmp_path / "off", quiet=True)
    cfg = validate_config(merge(TINY, {"runtime": {"cache_dir": cache}}))
    r1 = run_experiment(cfg, tmp_path / "map", resume=True, quiet=True)
    rec = {r.stage: r.cached for r in r1.cache.records}
    assert rec["network"] and not rec["finetune"]  # the same start network, fine-tuned
    assert not any(c for s, c in rec.items() if s.startswith("predict-"))
    tr_info = r1.summary["info"]["network"]["through_rules"]
    assert tr_info["loss"] == "map" and tr_info["last"]["step"] == 3
    r2 = run_experiment(cfg, tmp_path / "map", resume=True, quiet=True)
    assert all(r.cached for r in r2.cache.records)
    assert r2.records == r1.records
    assert r1.records != r0.records  # the fine-tuned network predicts otherwise

    cmp.main([str(tmp_path / "off"), str(tmp_path / "map"), "--draws", "200"])
    out = capsys.readouterr().out
    assert "| off | off |" in out and "| map | map |" in out and "Paired differences against off" in out
    res = cmp.compare([cmp.read_run(tmp_path / "off"), cmp.read_run(tmp_path / "map")], draws=200)
    base_row = res["runs"][0]["vs_base"]["network"]["clean"]
    assert base_row["mean"] == 0.0
