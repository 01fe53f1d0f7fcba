"""Corruptions: determinism, brightness against the HSV formula, reference parity, errors."""

from __future__ import annotations

import os
import sys
import types

import numpy as np
import pytest

from pslc.errors import DataError
from pslc.scenes.corruptions import CORRUPTIONS, corrupt
from pslc.scenes.generator.render import generate_scene


@pytest.fixture(scope="module")
def image():
    return generate_scene(11, 0).rgb


def rgb2hsv(x):
    """HSV as scikit-image computes it (the reference's formula), in numpy."""
    v = x.max(-1)
    delta = x.max(-1) - x.min(-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(delta == 0, 0, delta / v)
        r, g, b = x[..., 0], x[..., 1], x[..., 2]
        h = np.zeros_like(v)
        h = np.where(b == v, 4 + (r - g) / delta, h)
        h = np.where(g == v, 2 + (b - r) / delta, h)
        h = np.where(r == v, (g - b) / delta, h)
    h = np.where(delta == 0, 0, (h / 6) % 1)
    return np.stack([h, s, v], -1)


def hsv2rgb(hsv):
    h, s, v = hsv[..., 0], hsv[..., 1], hsv[..., 2]
    hi = np.floor(h * 6) % 6
    f = h * 6 - np.floor(h * 6)
    p, q, t = v * (1 - s), v * (1 - f * s), v * (1 - (1 - f) * s)
    choices = [np.stack(c, -1) for c in ((v, t, p), (q, v, p), (p, v, t), (p, q, v), (t, p, v),
                                         (v, p, q))]
    out = np.zeros(hsv.shape)
    for k in range(6):
        out = np.where((hi == k)[..., None], choices[k], out)
    return out


@pytest.mark.parametrize("severity", [1, 2, 3, 4, 5])
def test_brightness_matches_the_formula_within_one_grey_level(image, severity):
    c = (0.1, 0.2, 0.3, 0.4, 0.5)[severity - 1]
    x = image / 255.0
    hsv = rgb2hsv(x)
    hsv[..., 2] = np.clip(hsv[..., 2] + c, 0, 1)
    ref = np.uint8(np.clip(hsv2rgb(hsv), 0, 1) * 255)
    got = corrupt(image, "brightness", severity)
    assert np.abs(got.astype(int) - ref.astype(int)).max() <= 1
    black = np.zeros((40, 40, 3), np.uint8)
    assert (corrupt(black, "brightness", severity) == np.uint8(c * 255)).all()


@pytest.mark.parametrize("name", CORRUPTIONS)
def test_deterministic_for_a_seed(image, name):
    a = corrupt(image, name, 3, seed=5)
    b = corrupt(image, name, 3, seed=5)
    assert a.dtype == np.uint8 and a.shape == image.shape
    assert np.array_equal(a, b)
    if name != "brightness":
        assert not np.array_equal(a, corrupt(image, name, 3, seed=6))
        assert not np.array_equal(a, corrupt(image, name, 5, seed=5))


def test_severity_orders_the_strength(image):
    for name in CORRUPTIONS:
        diffs = [np.abs(corrupt(image, name, k, seed=1).astype(int) - image).mean()
                 for k in (1, 5)]
        assert diffs[1] > diffs[0], name


def test_errors_name_the_problem(image):
    with pytest.raises(DataError, match="unknown corruption 'rain'"):
        corrupt(image, "rain", 1)
    with pytest.raises(DataError, match="severity must be an integer in 1..5"):
        corrupt(image, "fog", 6)
    with pytest.raises(DataError, match="at least 32x32") as e:
        corrupt(image[:20, :20], "snow", 1, path="tiny.png")
    assert e.value.diagnostics[0].code == "PSL610"
    assert e.value.diagnostics[0].path == "tiny.png"


def _reference(monkeypatch):
    """imagecorruptions 1.1.2 with its two NumPy-2 / setuptools shims, or skip."""
    pytest.importorskip("skimage")
    monkeypatch.setattr(np, "float_", np.float64, raising=False)  # data-vision.md §4.7
    if "pkg_resources" not in sys.modules:
        try:
            import pkg_resources  # noqa: F401
        except ImportError:
            shim = types.ModuleType("pkg_resources")
            shim.resource_filename = lambda mod, rel: os.path.join(
                os.path.dirname(sys.modules[mod].__file__), rel)
            monkeypatch.setitem(sys.modules, "pkg_resources", shim)
    return pytest.importorskip("imagecorruptions")


@pytest.mark.parametrize("name", ["fog", "frost", "snow", "brightness"])
def test_parity_with_imagecorruptions_when_installed(image, name, monkeypatch):
    ic = _reference(monkeypatch)
    frost_dir = os.path.join(os.path.dirname(ic.__file__), "frost")
    for severity in (1, 4):
        np.random.seed(42)
        ref = ic.corrupt(image, severity=severity, corruption_name=name)
        got = corrupt(image, name, severity, seed=42, frost_dir=frost_dir)
        tol = 1 if name == "brightness" else 0
        assert np.abs(ref.astype(int) - got.astype(int)).max() <= tol


def test_procedural_frost_looks_like_the_photos():
    from pslc.scenes.frost import SIZES, ice_texture

    for k in range(5):
        t = ice_texture(k)
        assert t.shape == SIZES[k] + (3,)
        assert 120 < t.mean() < 215 and t.std() > 8       # photos: 131-207
        assert np.array_equal(t, ice_texture(k))
