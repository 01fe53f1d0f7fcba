"""Resumable training: a stopped and resumed run equals an uninterrupted one."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from pslc.vision.checkpoint import load_checkpoint
from pslc.vision.resumable import ResumableConfig, StateMismatch, confusion_iou, train_resumable

NAMES = ["a", "b", "c"]


def _data(n=6, h=16, w=24):
    rng = np.random.default_rng(0)
    y = np.zeros((n, h, w), np.uint8)
    y[:, :, w // 2:] = 1
    y[:, h // 2:, :4] = 2
    y[0, :2, :2] = 255
    x = (rng.random((n, 3, h, w)) * 60).astype(np.uint8)
    x[:, 0][torch.from_numpy(y).numpy() == 1] += 150
    x[:, 1][y == 2] += 150
    return torch.from_numpy(x), torch.from_numpy(y)


CFG = ResumableConfig(steps=6, batch_size=4, width=0.125, eval_every=2, checkpoint_every=1,
                      max_shift=2)


def test_resume_equals_uninterrupted(tmp_path):
    x, y = _data()
    full = train_resumable(tmp_path / "full", x, y, NAMES, CFG, val=(x, y))
    assert full["done"] and len(full["train"]) == 6 and len(full["val"]) == 3
    part = train_resumable(tmp_path / "part", x, y, NAMES, CFG, val=(x, y), stop_after=3)
    assert not part["done"] and len(part["train"]) == 3
    logs = []
    rest = train_resumable(tmp_path / "part", x, y, NAMES, CFG, val=(x, y), log=logs.append)
    assert rest["done"] and logs[0] == "resumed at step 3 of 6"
    a = torch.load(tmp_path / "full" / "state.pt", weights_only=True)["model"]
    b = torch.load(tmp_path / "part" / "state.pt", weights_only=True)["model"]
    assert all(torch.equal(a[k], b[k]) for k in a)
    assert [r["loss"] for r in full["train"]] == [r["loss"] for r in rest["train"]]
    assert json.loads((tmp_path / "part" / "history.json").read_text())["best"] == full["best"]
    model, meta = load_checkpoint(tmp_path / "full" / "best.pt")
    assert model.class_names == NAMES and meta["report"]["step"] == full["best"]["step"]


def test_other_settings_refused(tmp_path):
    x, y = _data()
    train_resumable(tmp_path, x, y, NAMES, CFG, stop_after=1)
    with pytest.raises(StateMismatch, match="other settings"):
        train_resumable(tmp_path, x, y, NAMES, CFG.model_copy(update={"lr": 1e-3}))
    with pytest.raises(StateMismatch):
        train_resumable(tmp_path, x, y, NAMES, CFG, data_identity="other")


def test_confusion_iou():
    conf = np.array([[3, 1, 0], [1, 2, 0], [0, 0, 0]])
    iou = confusion_iou(conf, [0, 1, 2])
    assert iou[0] == pytest.approx(3 / 5) and iou[1] == pytest.approx(2 / 4)
    assert np.isnan(iou[2])
