"""Prediction adapter: .npy probabilities and label-map PNGs matched by stem."""

from __future__ import annotations

import numpy as np
import pytest

cv2 = pytest.importorskip("cv2")
pytestmark = pytest.mark.vision

from pslc.vision.predictions import (
    PredictionError,
    PredictionSource,
    load_predictions,
    load_probabilities,
    save_label_png,
    save_probabilities,
)

C, H, W = 4, 6, 10


def _probs(seed=0):
    rng = np.random.default_rng(seed)
    p = rng.random((C, H, W)).astype(np.float32)
    return p / p.sum(axis=0)


def _labels():
    lab = np.tile(np.arange(W) % C, (H, 1))
    lab[0, 0] = 255
    return lab


def test_npy_in_both_layouts(tmp_path):
    p = _probs()
    np.save(tmp_path / "a.npy", p)
    np.save(tmp_path / "b.npy", np.moveaxis(p, 0, -1).astype(np.float64))
    out = load_predictions(tmp_path, ["imgs/a.png", "b"], C, sizes=[(H, W), (H, W)])
    assert set(out) == {"a", "b"}
    for arr in out.values():
        assert arr.shape == (C, H, W) and arr.dtype == np.float32
        assert np.allclose(arr, p, atol=1e-6)


def test_label_png_becomes_one_hot(tmp_path):
    save_label_png(tmp_path / "frame_pred.png", _labels())
    src = PredictionSource(tmp_path, ["a", "b", "c", "d"], suffix="_pred")
    assert src.stems() == ["frame"]
    probs = src.probabilities("/data/frame.jpg", size=(H, W))
    assert probs.shape == (C, H, W)
    assert probs[:, 0, 0].sum() == 0  # void
    assert np.array_equal(probs[:, 1:].argmax(axis=0), _labels()[1:])
    assert np.all(probs.sum(axis=0)[1:] == 1)


def test_palette_png_is_read_as_indices(tmp_path):
    Image = pytest.importorskip("PIL.Image")
    im = Image.fromarray(_labels().astype(np.uint8), mode="P")
    im.putpalette([200, 10, 10] * 256)
    im.save(tmp_path / "x.png")
    probs = load_probabilities(tmp_path / "x.png", C)
    assert np.array_equal(probs[:, 1:].argmax(axis=0), _labels()[1:])


def test_wrong_shape_class_count_and_values(tmp_path):
    np.save(tmp_path / "flat.npy", np.zeros((H, W), np.float32))
    with pytest.raises(PredictionError, match="flat.npy.*3-D"):
        load_probabilities(tmp_path / "flat.npy", C)
    np.save(tmp_path / "five.npy", np.zeros((5, H, W), np.float32))
    with pytest.raises(PredictionError, match="five.npy.*no axis of 4 classes"):
        load_probabilities(tmp_path / "five.npy", C)
    np.save(tmp_path / "big.npy", _probs() * 3)
    with pytest.raises(PredictionError, match=r"\[0, 1\]"):
        load_probabilities(tmp_path / "big.npy", C)
    np.save(tmp_path / "ints.npy", np.zeros((C, H, W), np.int32))
    with pytest.raises(PredictionError, match="floats"):
        load_probabilities(tmp_path / "ints.npy", C)
    np.save(tmp_path / "amb.npy", np.zeros((C, H, C), np.float32))
    with pytest.raises(PredictionError, match="ambiguous"):
        load_probabilities(tmp_path / "amb.npy", C)
    assert load_probabilities(tmp_path / "amb.npy", C, layout="hwc").shape == (C, C, H)
    lab = _labels()
    lab[2, 2] = 9
    save_label_png(tmp_path / "lab.png", lab)
    with pytest.raises(PredictionError, match="lab.png.*label value 9"):
        load_probabilities(tmp_path / "lab.png", C)


def test_size_mismatch_and_resize(tmp_path):
    save_probabilities(tmp_path / "a.npy", _probs())
    with pytest.raises(PredictionError, match="resize=True"):
        load_probabilities(tmp_path / "a.npy", C, size=(12, 20))
    big = load_probabilities(tmp_path / "a.npy", C, size=(12, 20), resize=True)
    assert big.shape == (C, 12, 20)
    assert np.allclose(big.sum(axis=0), 1.0, atol=1e-2)  # stored as float16


def test_missing_and_ambiguous_files(tmp_path):
    save_probabilities(tmp_path / "a.npy", _probs())
    save_label_png(tmp_path / "a.png", _labels())
    save_probabilities(tmp_path / "b.npy", _probs())
    with pytest.raises(PredictionError, match="2 image.*c, d"):
        load_predictions(tmp_path, ["b", "c.png", "d.png"], C)
    with pytest.raises(PredictionError, match="several predictions for 'a'"):
        load_predictions(tmp_path, ["a"], C)
    with pytest.raises(PredictionError, match="not found"):
        load_probabilities(tmp_path / "zzz.npy", C)
    with pytest.raises(PredictionError, match="folder not found"):
        PredictionSource(tmp_path / "nope", C)
