"""ERFNet (Romera et al. 2017), the segmentation network used by the paper.

The layout follows the reference description in ``data-vision.md`` §3:

* every convolution has a bias, every BatchNorm uses ``eps=1e-3``;
* ``DownsamplerBlock(in→out)`` concatenates a stride-2 3×3 convolution with
  ``out − in`` filters and a 2×2 max-pool of its input, then BN → ReLU;
* ``NonBottleneck1d(ch, p, d)`` is two factorised (3×1, 1×3) convolution pairs, the
  second pair dilated by ``d``, with Dropout2d(p) and a residual connection;
* ``UpsamplerBlock(in→out)`` is a stride-2 transposed 3×3 convolution → BN → ReLU;
* encoder: Down(3→16), Down(16→64), 5 × nb1d(64, 0.03, 1), Down(64→128),
  2 × [nb1d(128, 0.3, d) for d in 2, 4, 8, 16];
* decoder: Up(128→64), 2 × nb1d(64, 0, 1), Up(64→16), 2 × nb1d(16, 0, 1) and a
  2×2 stride-2 transposed convolution 16→C giving full-resolution logits.

A ``width`` multiplier scales the three channel counts (16, 64, 128) to make
smaller CPU-friendly variants; ``width=1.0`` is the paper's network. As in the
reference implementation, the module also holds the encoder's 1×1 output convolution
(c3→C, 1/8-resolution logits) used by the optional encoder-only pre-training stage;
the full forward pass does not use it. With it the parameter count is the reference
one: 2,066,836 for 20 classes, 2,065,478 for 13.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import nn
from torch.nn import functional as F

__all__ = [
    "BASE_CHANNELS",
    "BN_EPS",
    "DownsamplerBlock",
    "ERFNet",
    "NonBottleneck1d",
    "UpsamplerBlock",
    "count_parameters",
    "erfnet_channels",
]

BN_EPS = 1e-3
"""BatchNorm epsilon used throughout ERFNet."""

BASE_CHANNELS = (16, 64, 128)
"""Channel counts of the three resolutions (1/2, 1/4, 1/8) at ``width=1``."""

ENCODER_DILATIONS = (2, 4, 8, 16)
"""Dilations of one group of 1/8-resolution blocks (the group is used twice)."""


def erfnet_channels(width: float = 1.0) -> tuple[int, int, int]:
    """Channel counts of the three stages for a width multiplier.

    Args:
        width: Multiplier applied to (16, 64, 128); must be positive.

    Returns:
        The scaled counts, rounded, each at least one more than the stage before
        (a downsampler needs ``out > in`` because it concatenates a max-pool).

    Raises:
        ValueError: If ``width`` is not positive.
    """
    if not width > 0:
        raise ValueError(f"ERFNet width must be positive, got {width!r}")
    channels: list[int] = []
    previous = 3
    for base in BASE_CHANNELS:
        c = max(round(base * width), previous + 1)
        channels.append(c)
        previous = c
    return channels[0], channels[1], channels[2]


class DownsamplerBlock(nn.Module):
    """Halves the resolution: [3×3/2 conv with out−in filters ‖ 2×2 max-pool] → BN → ReLU.

    Args:
        in_channels: Input channels.
        out_channels: Output channels; must exceed ``in_channels``.
    """

    def __init__(self, in_channels: int, out_channels: int):
        super().__init__()
        if out_channels <= in_channels:
            raise ValueError(
                f"DownsamplerBlock needs out > in channels, got {in_channels}->{out_channels}"
            )
        self.conv = nn.Conv2d(
            in_channels, out_channels - in_channels, 3, stride=2, padding=1, bias=True
        )
        self.pool = nn.MaxPool2d(2, stride=2)
        self.bn = nn.BatchNorm2d(out_channels, eps=BN_EPS)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Apply the block."""
        out = torch.cat([self.conv(x), self.pool(x)], dim=1)
        return F.relu(self.bn(out))


class NonBottleneck1d(nn.Module):
    """Residual block of factorised convolutions ("non-bottleneck-1D").

    3×1 → ReLU → 1×3 → BN → ReLU → 3×1 (dilation d,1) → ReLU → 1×3 (dilation 1,d)
    → BN → Dropout2d(p) → + input → ReLU.

    Args:
        channels: Input and output channels.
        dropout: Dropout2d probability (0 disables it).
        dilation: Dilation of the second convolution pair.
    """

    def __init__(self, channels: int, dropout: float, dilation: int):
        super().__init__()
        c, d = channels, dilation
        self.conv3x1_1 = nn.Conv2d(c, c, (3, 1), padding=(1, 0), bias=True)
        self.conv1x3_1 = nn.Conv2d(c, c, (1, 3), padding=(0, 1), bias=True)
        self.bn1 = nn.BatchNorm2d(c, eps=BN_EPS)
        self.conv3x1_2 = nn.Conv2d(c, c, (3, 1), padding=(d, 0), dilation=(d, 1), bias=True)
        self.conv1x3_2 = nn.Conv2d(c, c, (1, 3), padding=(0, d), dilation=(1, d), bias=True)
        self.bn2 = nn.BatchNorm2d(c, eps=BN_EPS)
        self.dropout = nn.Dropout2d(dropout) if dropout > 0 else None

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Apply the block."""
        out = F.relu(self.conv3x1_1(x))
        out = F.relu(self.bn1(self.conv1x3_1(out)))
        out = F.relu(self.conv3x1_2(out))
        out = self.bn2(self.conv1x3_2(out))
        if self.dropout is not None:
            out = self.dropout(out)
        return F.relu(out + x)


class UpsamplerBlock(nn.Module):
    """Doubles the resolution: 3×3/2 transposed conv (pad 1, output pad 1) → BN → ReLU.

    Args:
        in_channels: Input channels.
        out_channels: Output channels.
    """

    def __init__(self, in_channels: int, out_channels: int):
        super().__init__()
        self.conv = nn.ConvTranspose2d(
            in_channels, out_channels, 3, stride=2, padding=1, output_padding=1, bias=True
        )
        self.bn = nn.BatchNorm2d(out_channels, eps=BN_EPS)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Apply the block."""
        return F.relu(self.bn(self.conv(x)))


def _encoder(channels: Sequence[int]) -> nn.Sequential:
    c1, c2, c3 = channels
    layers: list[nn.Module] = [DownsamplerBlock(3, c1), DownsamplerBlock(c1, c2)]
    layers += [NonBottleneck1d(c2, 0.03, 1) for _ in range(5)]
    layers.append(DownsamplerBlock(c2, c3))
    for _ in range(2):
        layers += [NonBottleneck1d(c3, 0.3, d) for d in ENCODER_DILATIONS]
    return nn.Sequential(*layers)


def _decoder(channels: Sequence[int], n_classes: int) -> nn.Sequential:
    c1, c2, c3 = channels
    layers: list[nn.Module] = [UpsamplerBlock(c3, c2)]
    layers += [NonBottleneck1d(c2, 0.0, 1) for _ in range(2)]
    layers.append(UpsamplerBlock(c2, c1))
    layers += [NonBottleneck1d(c1, 0.0, 1) for _ in range(2)]
    layers.append(nn.ConvTranspose2d(c1, n_classes, 2, stride=2, padding=0, bias=True))
    return nn.Sequential(*layers)


class ERFNet(nn.Module):
    """ERFNet encoder-decoder for semantic segmentation.

    The forward pass maps an image batch ``(N, 3, H, W)`` (values scaled to [0, 1],
    no mean/std normalisation) to logits ``(N, n_classes, H, W)``. ``H`` and ``W``
    must be multiples of 8.

    Besides the torch state, the module carries two plain attributes that training
    and checkpoint loading fill in: ``class_names`` (list of str or None) and
    ``input_size`` ((H, W) the network was trained at, or None).

    Args:
        n_classes: Number of output classes (void is not a class; it is ignored).
        width: Channel multiplier; 1.0 is the paper's ERFNet (2,065,478 parameters
            for 13 classes, 2,066,836 for 20, of which ``128·C + C`` belong to the
            encoder head that the full forward pass does not use).
    """

    def __init__(self, n_classes: int, width: float = 1.0):
        super().__init__()
        if int(n_classes) != n_classes or n_classes < 1:
            raise ValueError(f"n_classes must be a positive integer, got {n_classes!r}")
        self.n_classes = int(n_classes)
        self.width = float(width)
        self.channels = erfnet_channels(self.width)
        self.encoder = _encoder(self.channels)
        self.encoder_head = nn.Conv2d(self.channels[2], self.n_classes, 1, bias=True)
        self.decoder = _decoder(self.channels, self.n_classes)
        self.class_names: list[str] | None = None
        self.input_size: tuple[int, int] | None = None

    def forward(self, x: torch.Tensor, encoder_only: bool = False) -> torch.Tensor:
        """Compute per-pixel class logits.

        Args:
            x: Float tensor ``(N, 3, H, W)`` with H and W multiples of 8.
            encoder_only: Return the encoder head's logits at 1/8 resolution
                ``(N, n_classes, H/8, W/8)`` instead (encoder pre-training).

        Returns:
            Logits ``(N, n_classes, H, W)`` (or 1/8 of that with ``encoder_only``).

        Raises:
            ValueError: If the input is not 4-D with 3 channels, or H/W are not
                multiples of 8.
        """
        if x.ndim != 4 or x.shape[1] != 3:
            raise ValueError(f"ERFNet expects input (N, 3, H, W), got {tuple(x.shape)}")
        h, w = x.shape[-2:]
        if h % 8 or w % 8:
            raise ValueError(f"ERFNet input height and width must be multiples of 8, got {h}x{w}")
        features = self.encoder(x)
        if encoder_only:
            return self.encoder_head(features)
        return self.decoder(features)


def count_parameters(model: nn.Module, trainable_only: bool = True) -> int:
    """Number of parameters of a module.

    Args:
        model: Any torch module.
        trainable_only: Count only parameters with ``requires_grad``.

    Returns:
        The total element count.
    """
    return sum(p.numel() for p in model.parameters() if p.requires_grad or not trainable_only)
