"""Step-budgeted, resumable ERFNet training with validation-based model selection.

For long runs (CamVid on a 2-core CPU takes hours): the whole state is written to a
folder every ``checkpoint_every`` steps, and a run that is stopped (SIGTERM, Ctrl-C,
``stop_after`` steps) continues from there with :func:`train_resumable` on the same
folder, to the same result as an uninterrupted run:

* every random draw is a function of ``(seed, step)`` or ``(seed, epoch)`` alone (batch
  order per epoch, flips and shifts per step, dropout per step), so nothing of a random
  generator's state has to be saved;
* the poly learning rate ``lr · (1 − step/steps)^power`` follows the planned step budget.

The folder holds ``state.pt`` (model, optimiser, step; read with ``weights_only=True``),
``history.json`` (the learning curve: training loss and, every ``eval_every`` steps, the
validation mIoU and per-class IoU), ``best.pt`` (the pslc checkpoint of the step with the
best validation mIoU) and ``last.pt`` (the latest step's checkpoint).
"""

from __future__ import annotations

import json
import math
import os
import signal
import time
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
import torch
from pydantic import BaseModel, ConfigDict, Field
from torch import nn

from pslc.vision.checkpoint import save_checkpoint
from pslc.vision.erfnet import ERFNet
from pslc.vision.train import VOID, class_frequencies, class_weights

__all__ = ["ResumableConfig", "StateMismatch", "confusion_iou", "identity_of", "train_resumable"]


class StateMismatch(ValueError):
    """The folder holds the state of a run with other settings or other data."""


class ResumableConfig(BaseModel):
    """Settings of a resumable run (its identity: a folder holds one of them)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    steps: int = Field(ge=1, description="Optimiser steps of the whole run (the budget).")
    batch_size: int = Field(8, ge=1)
    lr: float = Field(2e-3, gt=0)
    weight_decay: float = Field(1e-4, ge=0)
    lr_power: float = Field(0.9, ge=0)
    width: float = Field(0.5, gt=0, le=1.0)
    class_weight_c: float = Field(1.10, gt=1.0)
    hflip: bool = True
    max_shift: int = Field(8, ge=0)
    seed: int = 0
    eval_every: int = Field(46, ge=1, description="Validate every this many steps.")
    checkpoint_every: int = Field(10, ge=1, description="Save the state every this many steps.")


def confusion_iou(conf: np.ndarray, classes: Sequence[int]) -> np.ndarray:
    """IoU of each class in ``classes`` from a confusion matrix (rows true, columns
    predicted); NaN for a class absent from both."""
    conf = np.asarray(conf, np.float64)
    out = []
    for k in classes:
        tp = conf[k, k]
        denom = conf[k, :].sum() + conf[:, k].sum() - tp
        out.append(tp / denom if denom > 0 else np.nan)
    return np.asarray(out)


def _confusion(model: ERFNet, images: torch.Tensor, labels: torch.Tensor, n: int,
               batch_size: int) -> np.ndarray:
    conf = np.zeros((n, n), np.int64)
    model.eval()
    with torch.inference_mode():
        for s in range(0, images.shape[0], batch_size):
            x = images[s:s + batch_size].float().div_(255.0)
            pred = model(x).argmax(1).reshape(-1).numpy()
            y = labels[s:s + batch_size].reshape(-1).numpy().astype(np.int64)
            keep = y != VOID
            conf += np.bincount(y[keep] * n + pred[keep], minlength=n * n).reshape(n, n)
    return conf


def _batch(x_all: torch.Tensor, y_all: torch.Tensor, idx: np.ndarray, rng: np.random.Generator,
           hflip: bool, max_shift: int) -> tuple[torch.Tensor, torch.Tensor]:
    """A uint8 batch with random flips and translations (image padded 0, label void)."""
    x = x_all[torch.as_tensor(idx)].clone()
    y = y_all[torch.as_tensor(idx)].clone()
    h, w = x.shape[-2:]
    for i in range(len(idx)):
        if hflip and rng.random() < 0.5:
            x[i], y[i] = x[i].flip(-1), y[i].flip(-1)
        if max_shift:
            dy, dx = (int(v) for v in rng.integers(-max_shift, max_shift + 1, 2))
            xi, yi = torch.zeros_like(x[i]), torch.full_like(y[i], VOID)
            ys, yd = slice(max(-dy, 0), h - max(dy, 0)), slice(max(dy, 0), h + min(dy, 0))
            xs_, xd = slice(max(-dx, 0), w - max(dx, 0)), slice(max(dx, 0), w + min(dx, 0))
            xi[:, yd, xd], yi[yd, xd] = x[i][:, ys, xs_], y[i][ys, xs_]
            x[i], y[i] = xi, yi
    return x, y


def _save_state(folder: Path, model: nn.Module, opt: torch.optim.Optimizer, step: int,
                identity: str) -> None:
    tmp = folder / ".state.pt.tmp"
    torch.save({"model": model.state_dict(), "optimizer": opt.state_dict(), "step": step,
                "identity": identity}, tmp)
    os.replace(tmp, folder / "state.pt")


def _write_json(path: Path, data) -> None:
    tmp = path.with_name("." + path.name + ".tmp")
    tmp.write_text(json.dumps(data, indent=1) + "\n", encoding="utf-8")
    os.replace(tmp, path)


def _validate(model: ERFNet, val, names: list[str], classes: list[int], batch_size: int,
              step: int, per_epoch: int, seconds: float) -> dict:
    """The learning curve's record of one validation (``miou_raw``: unrounded)."""
    iou = confusion_iou(_confusion(model, *val, len(names), batch_size), classes)
    miou = float(np.nanmean(iou))
    return {"step": step, "epoch": round(step / per_epoch, 3), "miou": round(miou, 5),
            "iou": {names[k]: (None if np.isnan(v) else round(float(v), 5))
                    for k, v in zip(classes, iou)},
            "seconds": round(seconds, 1), "miou_raw": miou}


def identity_of(config: ResumableConfig, class_names: Sequence[str], data_identity: str,
                size: Sequence[int]) -> str:
    """The identity a state folder is checked against: the settings, the classes, the
    data's identity and the input (height, width)."""
    return json.dumps({"config": config.model_dump(mode="json"),
                       "classes": [str(c) for c in class_names],
                       "data": data_identity, "size": [int(v) for v in size]}, sort_keys=True)


def train_resumable(
    folder: str | Path,
    images: torch.Tensor,
    labels: torch.Tensor,
    class_names: Sequence[str],
    config: ResumableConfig,
    val: tuple[torch.Tensor, torch.Tensor] | None = None,
    eval_classes: Sequence[int] | None = None,
    data_identity: str = "",
    stop_after: int | None = None,
    log: Callable[[str], None] = lambda s: None,
    on_step: Callable[[int], None] | None = None,
) -> dict:
    """Train (or continue training) an ERFNet in ``folder``; returns the history.

    Args:
        folder: Where the state, the learning curve and the checkpoints live.
        images: ``(N, 3, H, W)`` uint8 training images at the network's input size.
        labels: ``(N, H, W)`` uint8 labels (255 = void).
        class_names: The network's classes in id order.
        config: The run's settings.
        val: Validation images and labels (same layout) for model selection.
        eval_classes: Class ids the validation mIoU averages over (default: all).
        data_identity: A string naming the data (a hash); a folder with another is refused.
        stop_after: Stop (resumably) once this many steps of the run are done.
        log: Receives one line per validation and per checkpoint.
        on_step: Called with the step number after each optimiser step (progress).

    Raises:
        StateMismatch: if the folder holds a run of other settings or other data.
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    names = [str(c) for c in class_names]
    n_cls = len(names)
    identity = identity_of(config, names, data_identity, images.shape[-2:])
    h, w = int(images.shape[-2]), int(images.shape[-1])
    torch.manual_seed(config.seed)
    model = ERFNet(n_cls, width=config.width)
    weights = class_weights(class_frequencies(labels, n_cls), config.class_weight_c)
    criterion = nn.CrossEntropyLoss(weight=torch.as_tensor(weights, dtype=torch.float32),
                                    ignore_index=VOID)
    opt = torch.optim.Adam(model.parameters(), lr=config.lr, weight_decay=config.weight_decay)
    step, history = 0, {"identity": json.loads(identity), "train": [], "val": [], "best": None}
    state_path = folder / "state.pt"
    if state_path.is_file():
        state = torch.load(state_path, map_location="cpu", weights_only=True)
        if state.get("identity") != identity:
            raise StateMismatch(f"{folder} holds a run with other settings or data; "
                                "use another folder")
        model.load_state_dict(state["model"])
        opt.load_state_dict(state["optimizer"])
        step = int(state["step"])
        history = json.loads((folder / "history.json").read_text(encoding="utf-8"))
        history["train"] = [r for r in history["train"] if r["step"] <= step]
        history["val"] = [r for r in history["val"] if r["step"] <= step]
        log(f"resumed at step {step} of {config.steps}")
    stop = {"flag": False}

    def _stop(signum, frame):
        stop["flag"] = True

    old = {s: signal.signal(s, _stop) for s in (signal.SIGTERM, signal.SIGINT)}
    n = images.shape[0]
    per_epoch = math.ceil(n / config.batch_size)
    classes = list(eval_classes) if eval_classes is not None else list(range(n_cls))
    meta = {"steps_planned": config.steps, "input_size": [h, w]}
    t0, c0 = time.perf_counter(), time.process_time()
    base = {k: float(history.get(k) or 0.0) for k in ("seconds", "cpu_seconds")}

    def _times() -> None:  # wall and CPU seconds of every run of the folder together
        history["seconds"] = round(base["seconds"] + time.perf_counter() - t0, 1)
        history["cpu_seconds"] = round(base["cpu_seconds"] + time.process_time() - c0, 1)

    try:
        while step < config.steps and not stop["flag"]:
            if stop_after is not None and step >= stop_after:
                break
            epoch, b = divmod(step, per_epoch)
            order = np.random.default_rng([config.seed, epoch]).permutation(n)
            idx = order[b * config.batch_size:(b + 1) * config.batch_size]
            rng = np.random.default_rng([config.seed, 1, step])
            x, y = _batch(images, labels, idx, rng, config.hflip, config.max_shift)
            lr = config.lr * max(0.0, 1.0 - step / config.steps) ** config.lr_power
            for g in opt.param_groups:
                g["lr"] = lr
            torch.manual_seed(config.seed * 1_000_003 + step)
            model.train()
            loss = criterion(model(x.float().div_(255.0)), y.long())
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            step += 1
            history["train"].append({"step": step, "epoch": step / per_epoch,
                                     "loss": round(float(loss.detach()), 5), "lr": lr})
            if on_step is not None:
                on_step(step)
            if val is not None and (step % config.eval_every == 0 or step == config.steps):
                rec = _validate(model, val, names, classes, config.batch_size, step,
                                per_epoch, base["seconds"] + time.perf_counter() - t0)
                history["val"].append(rec)
                log(f"step {step}: val mIoU {rec['miou']:.3f}")
                if history["best"] is None or rec["miou_raw"] > history["best"]["miou"]:
                    history["best"] = {"step": step, "miou": rec["miou"]}
                    save_checkpoint(folder / "best.pt", model, names, (h, w), config,
                                    {**meta, "step": step, "val_miou": rec["miou_raw"]})
                del rec["miou_raw"]
            if step % config.checkpoint_every == 0 or step == config.steps or stop["flag"]:
                _save_state(folder, model, opt, step, identity)
                _times()
                _write_json(folder / "history.json", history)
        _save_state(folder, model, opt, step, identity)
        _times()
        _write_json(folder / "history.json", history)
        save_checkpoint(folder / "last.pt", model, names, (h, w), config, {**meta, "step": step})
    finally:
        for s, handler in old.items():
            signal.signal(s, handler)
    history["done"] = step >= config.steps
    return history
