"""Training ERFNet on image/label arrays, and predicting with it.

The recipe follows the paper (Adam, decaying learning rate) and the reference
ERFNet training script described in ``data-vision.md`` §3.4:

* images and labels are resized to ``config.input_size`` (antialiased bilinear for
  images, nearest for labels) and images are scaled to [0, 1] (no normalisation);
* augmentation: random horizontal flip (p 0.5) and a random translation of
  ``−max_shift..max_shift`` pixels in x and y (image padded with 0, label with 255);
* loss: cross-entropy with ``ignore_index=255`` (void) and the ENet/ERFNet class
  weights ``w_k = 1 / ln(c + p_k)``, ``p_k`` the pixel frequency of class k in the
  training labels (c = 1.10 for the full network, 1.20 for the encoder stage);
* optimiser: Adam(lr 5e-4, betas 0.9/0.999, eps 1e-8, weight decay 1e-4) with the
  poly schedule ``lr · (1 − epoch/epochs)^0.9`` stepped once per epoch;
* an optional encoder-only first stage (labels subsampled to 1/8), as in the
  reference two-stage training; off by default (the paper trains one network).

Training is budgeted in optimiser steps, never in seconds: ``config.max_steps``
(if set) caps the steps of the whole call, shared between the two stages in
proportion to their planned steps. With ``poly_by="epoch"`` (default) the poly
schedule follows the planned epochs; with ``poly_by="step"`` the learning rate
decays with every step over the steps the budget allows, reaching ~0 at its end.
Either way a run is a deterministic function of the configuration and the data
(seeded shuffling, augmentation, initialisation and dropout; on CPU with a fixed
thread count, bit for bit), whatever the machine's load.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
import torch
from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator
from torch import nn
from torch.nn import functional as F

from pslc.vision.erfnet import ERFNet, count_parameters

__all__ = [
    "VOID",
    "TrainConfig",
    "TrainProgress",
    "TrainReport",
    "class_frequencies",
    "class_weights",
    "predict_labels",
    "predict_proba",
    "resize_images",
    "resize_labels",
    "resolve_device",
    "train_segmenter",
]

VOID = 255
"""Label value of void pixels: ignored by the loss and by the class weights."""

_RESIZE_CHUNK = 16  # images resized per torch call (bounds the float32 copy)


class TrainConfig(BaseModel):
    """Training settings. The defaults are the paper's/reference recipe.

    Attributes:
        epochs: Epochs of the full network (the paper trains 200).
        encoder_epochs: Epochs of an encoder-only first stage (0 = skip it).
        batch_size: Images per step (reference: 6).
        lr: Initial Adam learning rate.
        weight_decay: Adam weight decay (reference: 1e-4).
        lr_power: Exponent of the poly schedule.
        poly_by: "epoch": the poly factor is ``(1 − epoch/epochs)^power``, stepped per
            epoch (reference recipe). "step": ``(1 − step/total)^power`` updated every
            step, ``total`` being the steps the budget allows, so the learning rate
            decays fully within ``max_steps``.
        input_size: (height, width) the network is trained and run at; both must
            be multiples of 8.
        width: ERFNet channel multiplier (1.0 = the paper's network).
        seed: Seed of the initialisation, shuffling, dropout and augmentation.
        device: "auto" (CUDA when available, else CPU), "cpu", "cuda" or "cuda:N".
        max_steps: Optimiser steps of the whole call (both stages), or None for all
            the planned epochs.
        class_weight_c: The c of ``1/ln(c + p_k)`` for the full network.
        encoder_class_weight_c: The same for the encoder stage.
        hflip: Random horizontal flips.
        max_shift: Largest random translation in pixels (0 disables shifts).
        num_threads: If set, ``torch.set_num_threads`` for the call (restored after).
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    epochs: int = Field(200, ge=1)
    encoder_epochs: int = Field(0, ge=0)
    batch_size: int = Field(6, ge=1)
    lr: float = Field(5e-4, gt=0)
    weight_decay: float = Field(1e-4, ge=0)
    lr_power: float = Field(0.9, ge=0)
    poly_by: Literal["epoch", "step"] = "epoch"
    input_size: tuple[int, int] = (256, 512)
    width: float = Field(1.0, gt=0)
    seed: int = 0
    device: str = "auto"
    max_steps: int | None = Field(None, ge=1)
    class_weight_c: float = Field(1.10, gt=1.0)
    encoder_class_weight_c: float = Field(1.20, gt=1.0)
    hflip: bool = True
    max_shift: int = Field(2, ge=0)
    num_threads: int | None = Field(None, ge=1)

    @field_validator("input_size")
    @classmethod
    def _multiple_of_8(cls, value: tuple[int, int]) -> tuple[int, int]:
        h, w = value
        if h < 8 or w < 8 or h % 8 or w % 8:
            raise ValueError(f"input_size must be positive multiples of 8, got {h}x{w}")
        return value

    @model_validator(mode="before")
    @classmethod
    def _no_time_budget(cls, values: object) -> object:
        if isinstance(values, dict) and "max_seconds" in values:
            raise ValueError("max_seconds was removed: training is budgeted in steps "
                             "(max_steps), so that a result does not depend on the machine's load")
        return values

    @field_validator("device")
    @classmethod
    def _device_name(cls, value: str) -> str:
        if value not in ("auto", "cpu") and not value.startswith("cuda"):
            raise ValueError(f"device must be 'auto', 'cpu' or 'cuda[:N]', got {value!r}")
        return value

    @classmethod
    def quick(cls, **overrides: object) -> TrainConfig:
        """CPU-friendly settings for a whole experiment within ~15 minutes on 2 cores.

        A half-width ERFNet (``width=0.5``, 520 k parameters for 13 classes) at
        128×256, batch 8, 30 epochs, at most 700 steps (about 6 minutes on a quiet
        2-core machine). The full-width network costs about four times as much per step. Keyword arguments override
        any field (e.g. ``width=1.0`` for the paper's network).

        Returns:
            The configuration.
        """
        values: dict[str, object] = {
            "epochs": 30,
            "batch_size": 8,
            "input_size": (128, 256),
            "width": 0.5,
            "max_steps": 700,
        }
        values.update(overrides)
        return cls(**values)


class TrainReport(BaseModel):
    """What a training run did (JSON-able, stored in checkpoints).

    Attributes:
        epoch_losses: Mean training loss of each full-network epoch; the last one
            covers only the steps run if the step budget stopped that epoch.
        encoder_epoch_losses: The same for the encoder stage.
        epochs_completed: Full-network epochs that ran to their end.
        steps: Optimiser steps taken (both stages).
        seconds: Wall-clock seconds of the call (information only: nothing depends on it).
        device: The torch device used.
        stopped_early: Whether ``max_steps`` ended training before the planned epochs.
        class_weights: Per-class loss weights of the full-network stage.
        n_params: Parameter count of the network.
        input_size: (height, width) trained at.
    """

    model_config = ConfigDict(extra="forbid")

    epoch_losses: list[float] = Field(default_factory=list)
    encoder_epoch_losses: list[float] = Field(default_factory=list)
    epochs_completed: int = 0
    steps: int = 0
    seconds: float = 0.0
    device: str = "cpu"
    stopped_early: bool = False
    class_weights: list[float] = Field(default_factory=list)
    n_params: int = 0
    input_size: tuple[int, int] = (0, 0)


@dataclass(frozen=True)
class TrainProgress:
    """One progress event, passed to the ``progress`` callback after every step.

    Attributes:
        stage: "encoder" or "full".
        epoch: 0-based epoch within the stage.
        epochs: Planned epochs of the stage.
        step: 1-based step within the epoch.
        steps_per_epoch: Steps in one epoch.
        loss: Loss of this step.
        lr: Learning rate of this step.
        seconds: Seconds since training started.
        epoch_loss: Mean loss of the epoch if this step ended it, else None.
    """

    stage: str
    epoch: int
    epochs: int
    step: int
    steps_per_epoch: int
    loss: float
    lr: float
    seconds: float
    epoch_loss: float | None = None


ProgressCallback = Callable[[TrainProgress], None]


def resolve_device(spec: str = "auto") -> torch.device:
    """Turn a device name into a torch device.

    Args:
        spec: "auto" (CUDA when available, else CPU), "cpu", "cuda" or "cuda:N".

    Returns:
        The device.

    Raises:
        ValueError: If CUDA is asked for but not available.
    """
    if spec == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if spec.startswith("cuda") and not torch.cuda.is_available():
        raise ValueError(f"device {spec!r} requested but CUDA is not available")
    return torch.device(spec)


def _check_images(images: np.ndarray) -> None:
    if not isinstance(images, np.ndarray) or images.ndim != 4 or images.shape[-1] != 3:
        shape = getattr(images, "shape", None)
        raise ValueError(f"images must be an array (N, H, W, 3), got shape {shape}")
    if images.dtype != np.uint8:
        raise ValueError(f"images must be uint8, got {images.dtype}")
    if images.shape[0] == 0:
        raise ValueError("images is empty")


def _check_labels(labels: np.ndarray, images: np.ndarray, n_classes: int) -> None:
    if not isinstance(labels, np.ndarray) or labels.shape != images.shape[:3]:
        shape = getattr(labels, "shape", None)
        raise ValueError(f"labels must have shape {images.shape[:3]} (N, H, W), got {shape}")
    if not np.issubdtype(labels.dtype, np.integer):
        raise ValueError(f"labels must be integers, got {labels.dtype}")
    bad = (labels != VOID) & ((labels < 0) | (labels >= n_classes))
    if bad.any():
        value = int(labels[bad].flat[0])
        raise ValueError(
            f"label value {value} is neither a class id 0..{n_classes - 1} nor void {VOID}"
        )


def resize_images(images: np.ndarray, size: tuple[int, int]) -> torch.Tensor:
    """Resize uint8 images with antialiased bilinear interpolation.

    Args:
        images: ``(N, H, W, 3)`` uint8.
        size: Target (height, width).

    Returns:
        uint8 tensor ``(N, 3, height, width)``.
    """
    out = torch.empty((images.shape[0], 3, *size), dtype=torch.uint8)
    for start in range(0, images.shape[0], _RESIZE_CHUNK):
        chunk = torch.from_numpy(np.ascontiguousarray(images[start : start + _RESIZE_CHUNK]))
        chunk = chunk.permute(0, 3, 1, 2)
        if tuple(chunk.shape[-2:]) != tuple(size):
            chunk = F.interpolate(
                chunk.float(), size=size, mode="bilinear", align_corners=False, antialias=True
            )
            chunk = chunk.round_().clamp_(0, 255)
        out[start : start + chunk.shape[0]] = chunk.to(torch.uint8)
    return out


def resize_labels(labels: np.ndarray, size: tuple[int, int]) -> torch.Tensor:
    """Resize label maps with nearest-neighbour sampling.

    Args:
        labels: ``(N, H, W)`` integer labels (values ≤ 255).
        size: Target (height, width).

    Returns:
        uint8 tensor ``(N, height, width)``.
    """
    t = torch.from_numpy(np.ascontiguousarray(labels.astype(np.uint8, copy=False)))
    if tuple(t.shape[-2:]) == tuple(size):
        return t.clone()
    return F.interpolate(t[:, None].float(), size=size, mode="nearest-exact")[:, 0].to(torch.uint8)


def class_frequencies(labels: np.ndarray | torch.Tensor, n_classes: int) -> np.ndarray:
    """Pixel frequency of each class among the non-void pixels.

    Args:
        labels: Integer label maps of any shape; ``VOID`` pixels are left out.
        n_classes: Number of classes.

    Returns:
        float64 array ``(n_classes,)`` summing to 1 (all zeros if every pixel is void).
    """
    flat = torch.as_tensor(labels).reshape(-1).long()
    counts = torch.bincount(flat[flat != VOID], minlength=n_classes)[:n_classes]
    counts = counts.double().numpy()
    total = counts.sum()
    return counts / total if total > 0 else counts


def class_weights(frequencies: np.ndarray, c: float = 1.10) -> np.ndarray:
    """ENet/ERFNet class weights ``w_k = 1 / ln(c + p_k)``.

    Args:
        frequencies: Pixel frequencies ``p_k`` (see :func:`class_frequencies`).
        c: The constant; 1.10 for the full network, 1.20 for the encoder stage.

    Returns:
        float64 array of weights, same length.
    """
    return 1.0 / np.log(c + np.asarray(frequencies, dtype=np.float64))


def _translate(t: torch.Tensor, dy: int, dx: int, fill: int) -> torch.Tensor:
    """Shift the last two axes of ``t`` by (dy, dx), filling uncovered pixels."""
    if dy == 0 and dx == 0:
        return t
    h, w = t.shape[-2:]
    out = torch.full_like(t, fill)
    out[..., max(dy, 0) : h + min(dy, 0), max(dx, 0) : w + min(dx, 0)] = t[
        ..., max(-dy, 0) : h - max(dy, 0), max(-dx, 0) : w - max(dx, 0)
    ]
    return out


def _augment(
    x: torch.Tensor, y: torch.Tensor, gen: torch.Generator, hflip: bool, max_shift: int
) -> tuple[torch.Tensor, torch.Tensor]:
    """Random flip and translation of a uint8 batch (CPU, reproducible via ``gen``)."""
    n = x.shape[0]
    flips = torch.rand(n, generator=gen) < 0.5
    shifts = torch.randint(-max_shift, max_shift + 1, (n, 2), generator=gen)
    xs, ys = [], []
    for i in range(n):
        xi, yi = x[i], y[i]
        if hflip and flips[i]:
            xi, yi = xi.flip(-1), yi.flip(-1)
        if max_shift:
            dy, dx = int(shifts[i, 0]), int(shifts[i, 1])
            xi, yi = _translate(xi, dy, dx, 0), _translate(yi, dy, dx, VOID)
        xs.append(xi)
        ys.append(yi)
    return torch.stack(xs), torch.stack(ys)


class _Clock:
    """Seconds since training started (reported, never used to decide anything)."""

    def __init__(self) -> None:
        self.start = time.perf_counter()

    def elapsed(self) -> float:
        return time.perf_counter() - self.start


def _run_stage(
    stage: Literal["encoder", "full"],
    model: ERFNet,
    data: tuple[torch.Tensor, torch.Tensor],
    weights: np.ndarray,
    n_epochs: int,
    config: TrainConfig,
    device: torch.device,
    gen: torch.Generator,
    clock: _Clock,
    max_steps: int,
    progress: ProgressCallback | None,
) -> tuple[list[float], int, int, bool]:
    """Train one stage for at most ``max_steps`` steps; returns (epoch losses, completed
    epochs, steps, stopped early)."""
    x_all, y_all = data
    n = x_all.shape[0]
    criterion = nn.CrossEntropyLoss(
        weight=torch.as_tensor(weights, dtype=torch.float32, device=device), ignore_index=VOID
    )
    optimizer = torch.optim.Adam(
        model.parameters(),
        lr=config.lr,
        betas=(0.9, 0.999),
        eps=1e-8,
        weight_decay=config.weight_decay,
    )
    steps_per_epoch = math.ceil(n / config.batch_size)
    losses: list[float] = []
    steps = completed = taken = 0
    for epoch in range(n_epochs):
        model.train()
        order = torch.randperm(n, generator=gen)
        total, count, stopped = 0.0, 0, False
        for b in range(steps_per_epoch):
            if taken >= max_steps:
                stopped = True
                break
            taken += 1  # a batch counts against the budget even if it has no loss
            if config.poly_by == "step":
                progress_done = (taken - 1) / max_steps
            else:
                progress_done = epoch / n_epochs
            for group in optimizer.param_groups:
                group["lr"] = config.lr * max(0.0, 1.0 - min(progress_done, 1.0)) ** config.lr_power
            idx = order[b * config.batch_size : (b + 1) * config.batch_size]
            x, y = _augment(x_all[idx], y_all[idx], gen, config.hflip, config.max_shift)
            if stage == "encoder":
                y = y[:, 4::8, 4::8]  # nearest subsampling to 1/8 (cell centres)
            y = y.to(device).long()
            if not bool((y != VOID).any()):
                continue  # an all-void batch has no loss
            x = x.to(device).float().div_(255.0)
            logits = model(x, encoder_only=stage == "encoder")
            loss = criterion(logits, y)
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            optimizer.step()
            value = float(loss.detach())
            total += value * idx.numel()
            count += idx.numel()
            steps += 1
            last = b == steps_per_epoch - 1
            if progress is not None:
                progress(
                    TrainProgress(
                        stage=stage,
                        epoch=epoch,
                        epochs=n_epochs,
                        step=b + 1,
                        steps_per_epoch=steps_per_epoch,
                        loss=value,
                        lr=optimizer.param_groups[0]["lr"],
                        seconds=clock.elapsed(),
                        epoch_loss=total / count if last else None,
                    )
                )
        if count:
            losses.append(total / count)
        if stopped:
            return losses, completed, steps, True
        completed += 1
    return losses, completed, steps, False


def _stage_steps(config: TrainConfig, steps_per_epoch: int) -> tuple[int, int]:
    """Steps allowed to the encoder and the full stage: the planned epochs' steps, scaled
    down together in proportion when ``max_steps`` is smaller."""
    enc = config.encoder_epochs * steps_per_epoch
    full = config.epochs * steps_per_epoch
    if config.max_steps is None or config.max_steps >= enc + full:
        return enc, full
    enc_allowed = (config.max_steps * enc) // (enc + full)
    return enc_allowed, config.max_steps - enc_allowed


def train_segmenter(
    images: np.ndarray,
    labels: np.ndarray,
    class_names: Sequence[str],
    config: TrainConfig | None = None,
    progress: ProgressCallback | None = None,
) -> tuple[ERFNet, TrainReport]:
    """Train an ERFNet from scratch on images and label maps.

    Args:
        images: ``(N, H, W, 3)`` uint8 RGB images.
        labels: ``(N, H, W)`` integer class ids ``0..C-1``; ``255`` is void.
        class_names: The C class names, in id order.
        config: Settings; defaults to :class:`TrainConfig` () (the paper's recipe).
        progress: Called with a :class:`TrainProgress` after every step.

    Returns:
        The trained model (in eval mode, on the training device, with
        ``class_names`` and ``input_size`` set) and a :class:`TrainReport`.

    Raises:
        ValueError: On malformed inputs or an unavailable device.
    """
    config = config or TrainConfig()
    names = [str(c) for c in class_names]
    if not names or len(set(names)) != len(names):
        raise ValueError(f"class_names must be non-empty and unique, got {names}")
    if len(names) >= VOID:
        raise ValueError(f"at most {VOID - 1} classes are supported, got {len(names)}")
    _check_images(images)
    _check_labels(labels, images, len(names))
    device = resolve_device(config.device)
    clock = _Clock()
    old_threads = torch.get_num_threads()
    if config.num_threads is not None:
        torch.set_num_threads(config.num_threads)
    try:
        size = tuple(config.input_size)
        data = (resize_images(images, size), resize_labels(labels, size))
        freq = class_frequencies(data[1], len(names))
        torch.manual_seed(config.seed)
        gen = torch.Generator().manual_seed(config.seed)
        model = ERFNet(len(names), width=config.width).to(device)
        report = TrainReport(
            device=str(device),
            n_params=count_parameters(model),
            input_size=size,
            class_weights=class_weights(freq, config.class_weight_c).tolist(),
        )
        enc_steps, full_steps = _stage_steps(config, math.ceil(len(data[0]) / config.batch_size))
        enc_stopped = False
        if config.encoder_epochs and enc_steps:
            enc_w = class_weights(freq, config.encoder_class_weight_c)
            losses, _, steps, enc_stopped = _run_stage(
                "encoder", model, data, enc_w, config.encoder_epochs, config, device, gen,
                clock, enc_steps, progress,
            )  # fmt: skip
            report.encoder_epoch_losses, report.steps = losses, steps
        losses, completed, steps, stopped = _run_stage(
            "full", model, data, np.asarray(report.class_weights), config.epochs, config,
            device, gen, clock, full_steps, progress,
        )  # fmt: skip
        report.epoch_losses, report.epochs_completed = losses, completed
        report.steps += steps
        stopped = stopped or enc_stopped
    finally:
        if config.num_threads is not None:
            torch.set_num_threads(old_threads)
    model.eval()
    model.class_names = names
    model.input_size = (int(size[0]), int(size[1]))
    report.stopped_early = stopped
    report.seconds = clock.elapsed()
    return model, report


def _model_device(model: nn.Module) -> torch.device:
    try:
        return next(model.parameters()).device
    except StopIteration:
        return torch.device("cpu")


def _iter_proba(
    model: ERFNet,
    images: np.ndarray,
    batch_size: int,
    device: torch.device | str | None,
    input_size: tuple[int, int] | None,
) -> Iterator[torch.Tensor]:
    """Yield softmax probabilities ``(B, C, H, W)`` at the input resolution, per batch."""
    _check_images(images)
    if batch_size < 1:
        raise ValueError(f"batch_size must be at least 1, got {batch_size}")
    h, w = images.shape[1:3]
    size = input_size or getattr(model, "input_size", None)
    if size is None:
        size = (max(8, h // 8 * 8), max(8, w // 8 * 8))
    size = (int(size[0]), int(size[1]))
    dev = torch.device(device) if device is not None else _model_device(model)
    model.to(dev).eval()
    with torch.inference_mode():
        for start in range(0, images.shape[0], batch_size):
            x = resize_images(images[start : start + batch_size], size)
            x = x.to(dev).float().div_(255.0)
            probs = torch.softmax(model(x), dim=1)
            if size != (h, w):
                probs = F.interpolate(probs, size=(h, w), mode="bilinear", align_corners=False)
            yield probs


def predict_proba(
    model: ERFNet,
    images: np.ndarray,
    batch_size: int = 4,
    device: torch.device | str | None = None,
    input_size: tuple[int, int] | None = None,
) -> np.ndarray:
    """Per-pixel class probabilities (softmax) at the images' own resolution.

    Images are resized to ``input_size`` (default: ``model.input_size``, else the
    image size rounded down to multiples of 8), run through the network, and the
    probabilities are resized back bilinearly (so they still sum to 1).

    Args:
        model: A trained ERFNet (put in eval mode).
        images: ``(N, H, W, 3)`` uint8 RGB images.
        batch_size: Images per forward pass.
        device: Device to run on (the model is moved there); default: the model's.
        input_size: (height, width) network input, multiples of 8.

    Returns:
        float32 array ``(N, C, H, W)``.
    """
    _check_images(images)
    n, h, w = images.shape[:3]
    out = np.empty((n, model.n_classes, h, w), dtype=np.float32)
    start = 0
    for probs in _iter_proba(model, images, batch_size, device, input_size):
        out[start : start + probs.shape[0]] = probs.float().cpu().numpy()
        start += probs.shape[0]
    return out


def predict_labels(
    model: ERFNet,
    images: np.ndarray,
    batch_size: int = 4,
    device: torch.device | str | None = None,
    input_size: tuple[int, int] | None = None,
) -> np.ndarray:
    """Per-pixel predicted class ids: the argmax of :func:`predict_proba`.

    Args:
        model: A trained ERFNet.
        images: ``(N, H, W, 3)`` uint8 RGB images.
        batch_size: Images per forward pass.
        device: Device to run on (the model is moved there); default: the model's.
        input_size: (height, width) network input, multiples of 8.

    Returns:
        int64 array ``(N, H, W)``.
    """
    parts = [
        probs.argmax(dim=1).cpu().numpy().astype(np.int64)
        for probs in _iter_proba(model, images, batch_size, device, input_size)
    ]
    return np.concatenate(parts, axis=0)
