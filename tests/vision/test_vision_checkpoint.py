"""Checkpoint round trip and rejection of bad files."""

from __future__ import annotations

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytestmark = pytest.mark.vision

from vision_synthetic import CLASS_NAMES, make_scenes

from pslc.vision.checkpoint import CheckpointError, load_checkpoint, save_checkpoint
from pslc.vision.erfnet import ERFNet
from pslc.vision.train import TrainConfig, TrainReport, predict_proba


def _model():
    torch.manual_seed(0)
    model = ERFNet(3, width=0.25)
    with torch.no_grad():  # non-trivial BatchNorm statistics
        for m in model.modules():
            if isinstance(m, torch.nn.BatchNorm2d):
                m.running_mean.uniform_(-0.1, 0.1)
                m.running_var.uniform_(0.5, 1.5)
    return model.eval()


def test_round_trip_gives_identical_outputs(tmp_path):
    model = _model()
    config = TrainConfig(epochs=3, input_size=(32, 64), width=0.25)
    report = TrainReport(epoch_losses=[1.0, 0.5], steps=4, input_size=(32, 64))
    path = save_checkpoint(
        tmp_path / "sub" / "net.pt", model, CLASS_NAMES, (32, 64), config, report
    )
    assert [p.name for p in path.parent.iterdir()] == ["net.pt"]  # no temp file left
    loaded, meta = load_checkpoint(path)
    assert meta["class_names"] == CLASS_NAMES and meta["input_size"] == (32, 64)
    assert meta["config"]["epochs"] == 3 and meta["report"]["epoch_losses"] == [1.0, 0.5]
    assert loaded.class_names == CLASS_NAMES and loaded.input_size == (32, 64)
    assert not loaded.training
    images, _ = make_scenes(2)
    model.input_size = (32, 64)
    assert np.array_equal(predict_proba(model, images), predict_proba(loaded, images))


def test_corrupt_file_is_rejected_with_its_name(tmp_path):
    path = tmp_path / "broken.pt"
    save_checkpoint(path, _model(), CLASS_NAMES, (32, 64))
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(ValueError, match="broken.pt"):
        load_checkpoint(path)
    path.write_bytes(b"not a checkpoint at all")
    with pytest.raises(CheckpointError, match="broken.pt.*cannot be read"):
        load_checkpoint(path)


def test_foreign_and_mismatched_files_are_rejected(tmp_path):
    other = tmp_path / "other.pt"
    torch.save({"weights": torch.zeros(3)}, other)
    with pytest.raises(CheckpointError, match="other.pt.*format"):
        load_checkpoint(other)
    path = tmp_path / "net.pt"
    save_checkpoint(path, _model(), CLASS_NAMES, (32, 64))
    payload = torch.load(path, weights_only=True)
    payload["meta"]["width"] = 0.5
    torch.save(payload, path)
    with pytest.raises(CheckpointError, match="do not fit"):
        load_checkpoint(path)
    with pytest.raises(CheckpointError, match="missing.pt.*not found"):
        load_checkpoint(tmp_path / "missing.pt")


def test_save_checks_its_arguments(tmp_path):
    with pytest.raises(ValueError, match="class names"):
        save_checkpoint(tmp_path / "x.pt", _model(), ["a", "b"], (32, 64))
    with pytest.raises(ValueError, match="multiples of 8"):
        save_checkpoint(tmp_path / "x.pt", _model(), CLASS_NAMES, (30, 64))
    assert not list(tmp_path.iterdir())
