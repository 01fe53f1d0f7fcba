"""ERFNet architecture: output shapes, parameter counts, input checks."""

from __future__ import annotations

import pytest

torch = pytest.importorskip("torch")
pytestmark = pytest.mark.vision

from pslc.vision.erfnet import ERFNet, count_parameters, erfnet_channels


@pytest.mark.parametrize(
    ("n_classes", "width", "size"),
    [(13, 1.0, (64, 128)), (20, 1.0, (32, 48)), (3, 0.25, (40, 72))],
)
def test_output_shape_is_n_c_h_w(n_classes, width, size):
    torch.manual_seed(0)
    model = ERFNet(n_classes, width=width).eval()
    with torch.inference_mode():
        out = model(torch.rand(2, 3, *size))
    assert tuple(out.shape) == (2, n_classes, *size)


def test_encoder_only_logits_are_one_eighth():
    model = ERFNet(5, width=0.25).eval()
    with torch.inference_mode():
        out = model(torch.rand(1, 3, 32, 64), encoder_only=True)
    assert tuple(out.shape) == (1, 5, 4, 8)


@pytest.mark.parametrize(("n_classes", "expected"), [(20, 2_066_836), (13, 2_065_478)])
def test_parameter_count_matches_reference(n_classes, expected):
    model = ERFNet(n_classes)
    assert count_parameters(model) == expected
    head = 128 * n_classes + n_classes  # encoder head, unused by the full forward
    assert count_parameters(model.encoder) + count_parameters(model.decoder) == expected - head


def test_width_multiplier_shrinks_channels():
    assert erfnet_channels(1.0) == (16, 64, 128)
    assert erfnet_channels(0.5) == (8, 32, 64)
    assert erfnet_channels(0.1) == (4, 6, 13)  # each stage keeps out > in
    assert count_parameters(ERFNet(13, width=0.5)) < count_parameters(ERFNet(13)) / 3


def test_bad_inputs_raise_value_error():
    model = ERFNet(3, width=0.25)
    with pytest.raises(ValueError, match="multiples of 8"):
        model(torch.rand(1, 3, 30, 64))
    with pytest.raises(ValueError, match=r"\(N, 3, H, W\)"):
        model(torch.rand(1, 1, 32, 64))
    with pytest.raises(ValueError):
        ERFNet(0)
    with pytest.raises(ValueError):
        ERFNet(3, width=0)


def test_batchnorm_eps_and_bias_as_specified():
    model = ERFNet(3, width=0.25)
    bns = [m for m in model.modules() if isinstance(m, torch.nn.BatchNorm2d)]
    convs = [
        m for m in model.modules() if isinstance(m, (torch.nn.Conv2d, torch.nn.ConvTranspose2d))
    ]
    assert bns and all(bn.eps == 1e-3 for bn in bns)
    assert convs and all(c.bias is not None for c in convs)
    dilations = [m.dilation for m in model.encoder.modules() if isinstance(m, torch.nn.Conv2d)]
    assert (16, 1) in dilations and (1, 16) in dilations
