"""Training, augmentation, class weights and prediction."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytestmark = pytest.mark.vision

from vision_synthetic import CLASS_NAMES, make_scenes

from pslc.vision import train as tr
from pslc.vision.train import (
    TrainConfig,
    class_frequencies,
    class_weights,
    predict_labels,
    predict_proba,
    train_segmenter,
)


def _config(**kw):
    base = {
        "epochs": 12,
        "batch_size": 8,
        "input_size": (32, 64),
        "width": 0.25,
        "seed": 0,
        "lr": 5e-3,
        "num_threads": 1,
        "device": "cpu",
    }
    base.update(kw)
    return TrainConfig(**base)


def test_training_lowers_the_loss(scenes):
    events = []
    model, report = train_segmenter(*scenes, CLASS_NAMES, _config(), progress=events.append)
    losses = report.epoch_losses
    assert len(losses) == 12 and report.epochs_completed == 12
    assert losses[-1] < 0.95 * losses[0]
    assert report.steps == 24 and len(events) == 24
    assert events[-1].epoch_loss == pytest.approx(losses[-1])
    assert report.device == "cpu" and not report.stopped_early
    assert report.n_params == sum(p.numel() for p in model.parameters())
    assert model.class_names == CLASS_NAMES and model.input_size == (32, 64)
    assert not model.training


def test_training_is_deterministic_for_a_seed(scenes):
    images, labels = scenes[0][:8], scenes[1][:8]
    a, ra = train_segmenter(images, labels, CLASS_NAMES, _config(epochs=2))
    b, rb = train_segmenter(images, labels, CLASS_NAMES, _config(epochs=2))
    assert ra.epoch_losses == rb.epoch_losses
    for (ka, va), (kb, vb) in zip(a.state_dict().items(), b.state_dict().items()):
        assert ka == kb and torch.equal(va, vb)
    _, rc = train_segmenter(images, labels, CLASS_NAMES, _config(epochs=2, seed=1))
    assert rc.epoch_losses != ra.epoch_losses


def test_step_budget_stops_training_at_exactly_that_many_steps(scenes):
    n = len(scenes[0])
    per_epoch = -(-n // 8)
    _, report = train_segmenter(*scenes, CLASS_NAMES, _config(epochs=1000, max_steps=per_epoch + 1))
    assert report.stopped_early
    assert report.steps == per_epoch + 1
    assert report.epochs_completed == 1 and len(report.epoch_losses) == 2
    # a budget at least the planned steps changes nothing
    _, full = train_segmenter(*scenes, CLASS_NAMES, _config(epochs=1, max_steps=10_000))
    assert not full.stopped_early and full.steps == per_epoch


def test_step_budget_is_independent_of_machine_load(scenes):
    """The same budget gives the same network whatever the wall-clock speed: a slow step
    (simulated with a progress callback that sleeps) changes nothing."""
    import time

    images, labels = scenes[0][:8], scenes[1][:8]
    a, ra = train_segmenter(images, labels, CLASS_NAMES, _config(epochs=50, max_steps=3))
    b, rb = train_segmenter(images, labels, CLASS_NAMES, _config(epochs=50, max_steps=3),
                            progress=lambda e: time.sleep(0.2))
    assert ra.steps == rb.steps == 3 and ra.epoch_losses == rb.epoch_losses
    for (ka, va), (kb, vb) in zip(a.state_dict().items(), b.state_dict().items()):
        assert torch.equal(va, vb)


def test_time_budget_is_refused_with_a_reason():
    with pytest.raises(ValueError, match="budgeted in steps"):
        TrainConfig(max_seconds=10.0)


def test_encoder_stage_runs_first(scenes):
    _, report = train_segmenter(*scenes, CLASS_NAMES, _config(epochs=1, encoder_epochs=1))
    assert len(report.encoder_epoch_losses) == 1 and len(report.epoch_losses) == 1
    assert report.steps == 4


def test_poly_schedule(scenes, monkeypatch):
    lrs = []
    train_segmenter(
        scenes[0][:8],
        scenes[1][:8],
        CLASS_NAMES,
        _config(epochs=4, lr=1e-3),
        progress=lambda e: lrs.append(e.lr),
    )
    assert lrs == pytest.approx([1e-3 * (1 - e / 4) ** 0.9 for e in range(4)])


def test_class_weights_follow_the_enet_rule():
    labels = np.array([[0, 0, 0, 1], [255, 255, 2, 0]])
    freq = class_frequencies(labels, 4)
    assert freq == pytest.approx([4 / 6, 1 / 6, 1 / 6, 0.0])
    w = class_weights(freq, 1.10)
    assert w == pytest.approx(1 / np.log(1.10 + freq))
    assert w[3] == pytest.approx(1 / np.log(1.10))


def test_translate_pads_image_with_zero_and_label_with_void():
    t = torch.arange(1, 13, dtype=torch.uint8).reshape(3, 4)
    out = tr._translate(t, 1, -2, 255)
    assert out.tolist() == [[255] * 4, [3, 4, 255, 255], [7, 8, 255, 255]]
    assert torch.equal(tr._translate(t, 0, 0, 0), t)


def test_augmentation_keeps_image_and_label_aligned():
    images, labels = make_scenes(4, seed=3)
    x = torch.from_numpy(images).permute(0, 3, 1, 2).contiguous()
    y = torch.from_numpy(labels.astype(np.uint8))
    gen = torch.Generator().manual_seed(0)
    xa, ya = tr._augment(x, y, gen, hflip=True, max_shift=2)
    red = (xa[:, 0] > 150) & (xa[:, 2] < 100)
    assert red.any() and bool(((ya[red] == 1) | (ya[red] == 255)).all())  # row 0 is void
    padded = xa.sum(1) == 0
    assert bool((ya[padded] == 255).all())


def test_invalid_labels_are_rejected(scenes):
    images, labels = scenes
    bad = labels.copy()
    bad[0, 5, 5] = 7
    with pytest.raises(ValueError, match="label value 7"):
        train_segmenter(images, bad, CLASS_NAMES, _config())
    with pytest.raises(ValueError, match="shape"):
        train_segmenter(images, labels[:, :10], CLASS_NAMES, _config())
    with pytest.raises(ValueError, match="multiples of 8"):
        TrainConfig(input_size=(30, 64))


def test_predictions_have_the_input_size_and_sum_to_one(scenes):
    model, _ = train_segmenter(scenes[0][:8], scenes[1][:8], CLASS_NAMES, _config(epochs=1))
    images, _ = make_scenes(3, height=37, width=70, seed=5)  # not multiples of 8
    probs = predict_proba(model, images, batch_size=2)
    assert probs.shape == (3, 3, 37, 70) and probs.dtype == np.float32
    assert np.allclose(probs.sum(axis=1), 1.0, atol=1e-5)
    labels = predict_labels(model, images, batch_size=2)
    assert labels.shape == (3, 37, 70)
    assert np.array_equal(labels, probs.argmax(axis=1))


def test_quick_config_is_cpu_friendly():
    cfg = TrainConfig.quick(seed=3)
    assert cfg.input_size == (128, 256) and cfg.max_steps == 700 and cfg.seed == 3
    assert cfg.width == 0.5 and TrainConfig().width == 1.0
    assert TrainConfig().lr == 5e-4 and TrainConfig().lr_power == 0.9


def test_step_schedule_decays_within_the_budget(scenes):
    lrs = []
    _, report = train_segmenter(
        *scenes,
        CLASS_NAMES,
        _config(epochs=1000, encoder_epochs=1000, max_steps=8, poly_by="step"),
        progress=lambda e: lrs.append((e.stage, e.lr)),
    )
    assert report.stopped_early and report.encoder_epoch_losses and report.epoch_losses
    assert report.steps == 8
    for stage in ("encoder", "full"):
        values = [lr for s, lr in lrs if s == stage]
        assert len(values) == 4          # the budget is shared in proportion to the epochs
        assert values[0] == pytest.approx(5e-3)
        assert values[-1] == pytest.approx(5e-3 * (1 / 4) ** 0.9)
        assert all(b < a for a, b in itertools.pairwise(values))
