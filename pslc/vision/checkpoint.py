"""ERFNet checkpoints: a plain dict of the state_dict and JSON-able metadata.

A checkpoint file is written with ``torch.save`` and read back with
``torch.load(..., weights_only=True)``, so loading never runs pickled code. The
saved dict is::

    {
        "format": "pslc-erfnet-checkpoint",
        "version": 1,
        "state_dict": {name: tensor, ...},        # CPU tensors
        "meta": {
            "arch": "erfnet",
            "n_classes": int, "width": float,
            "class_names": [str, ...],            # in class-id order
            "input_size": [height, width],        # the network's input resolution
            "config": {...} | None,               # TrainConfig as JSON
            "report": {...} | None,               # TrainReport as JSON
            "torch_version": str,
        },
    }

Writes are atomic: the file is written next to its target and moved into place
with ``os.replace``.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import torch
from pydantic import BaseModel

from pslc.vision.erfnet import ERFNet

__all__ = [
    "CHECKPOINT_FORMAT",
    "CHECKPOINT_VERSION",
    "CheckpointError",
    "load_checkpoint",
    "save_checkpoint",
]

CHECKPOINT_FORMAT = "pslc-erfnet-checkpoint"
CHECKPOINT_VERSION = 1


class CheckpointError(ValueError):
    """A checkpoint file that is missing, unreadable, or not a pslc ERFNet checkpoint."""


def _jsonable(value: BaseModel | Mapping[str, Any] | None, what: str) -> dict[str, Any] | None:
    """Turn a pydantic model or mapping into plain JSON data (checked by a round trip)."""
    if value is None:
        return None
    data = value.model_dump(mode="json") if isinstance(value, BaseModel) else dict(value)
    try:
        return json.loads(json.dumps(data))
    except (TypeError, ValueError) as exc:
        raise ValueError(f"checkpoint {what} is not JSON-serialisable: {exc}") from None


def save_checkpoint(
    path: str | os.PathLike[str],
    model: ERFNet,
    class_names: Sequence[str],
    input_size: tuple[int, int],
    config: BaseModel | Mapping[str, Any] | None = None,
    report: BaseModel | Mapping[str, Any] | None = None,
) -> Path:
    """Write a model and its metadata to ``path`` atomically.

    Args:
        path: Target file (parent folders are created).
        model: The ERFNet to save.
        class_names: The model's classes, in id order (length ``model.n_classes``).
        input_size: (height, width) the network runs at.
        config: Training configuration (e.g. a ``TrainConfig``), stored as JSON.
        report: Training report (e.g. a ``TrainReport``), stored as JSON.

    Returns:
        The path written.

    Raises:
        ValueError: If the class names do not match the model, the input size is not
            two positive multiples of 8, or the metadata is not JSON-serialisable.
    """
    names = [str(c) for c in class_names]
    if len(names) != model.n_classes:
        raise ValueError(
            f"{len(names)} class names given for a model with {model.n_classes} classes"
        )
    size = [int(v) for v in input_size]
    if len(size) != 2 or any(v < 8 or v % 8 for v in size):
        raise ValueError(f"input_size must be two positive multiples of 8, got {input_size}")
    payload = {
        "format": CHECKPOINT_FORMAT,
        "version": CHECKPOINT_VERSION,
        "state_dict": {k: v.detach().cpu() for k, v in model.state_dict().items()},
        "meta": {
            "arch": "erfnet",
            "n_classes": model.n_classes,
            "width": model.width,
            "class_names": names,
            "input_size": size,
            "config": _jsonable(config, "config"),
            "report": _jsonable(report, "report"),
            "torch_version": str(torch.__version__),
        },
    }
    from pslc.outputs import atomic_file

    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    with atomic_file(target, what="network checkpoint") as fh:  # fsync, umask or kept mode, one step
        torch.save(payload, fh)
    return target


def _first_line(exc: BaseException) -> str:
    """The informative line of a (possibly long, multi-line) torch error message."""
    text = str(exc).strip()
    marker = "WeightsUnpickler error:"
    if marker in text:
        text = text.split(marker, 1)[1].strip()
    return (text.splitlines() or [""])[0][:200]


def _fail(path: Path, reason: str) -> CheckpointError:
    return CheckpointError(f"{path}: not a valid pslc ERFNet checkpoint: {reason}")


def _check_meta(path: Path, meta: Any) -> dict[str, Any]:
    if not isinstance(meta, dict):
        raise _fail(path, "'meta' is missing")
    if meta.get("arch") != "erfnet":
        raise _fail(path, f"unknown architecture {meta.get('arch')!r}")
    names, n = meta.get("class_names"), meta.get("n_classes")
    if not isinstance(n, int) or n < 1:
        raise _fail(path, f"bad n_classes {n!r}")
    if not isinstance(names, list) or len(names) != n or not all(isinstance(c, str) for c in names):
        raise _fail(path, f"class_names {names!r} do not list {n} class names")
    size = meta.get("input_size")
    if (
        not isinstance(size, (list, tuple))
        or len(size) != 2
        or not all(isinstance(v, int) and v >= 8 and v % 8 == 0 for v in size)
    ):
        raise _fail(path, f"bad input_size {size!r}")
    width = meta.get("width")
    if not isinstance(width, (int, float)) or not width > 0:
        raise _fail(path, f"bad width {width!r}")
    return meta


def load_checkpoint(
    path: str | os.PathLike[str], device: torch.device | str = "cpu"
) -> tuple[ERFNet, dict[str, Any]]:
    """Read a checkpoint written by :func:`save_checkpoint`.

    Args:
        path: The checkpoint file.
        device: Where to put the model.

    Returns:
        The model (eval mode, ``class_names`` and ``input_size`` set) and the
        metadata dict (``class_names``, ``input_size`` as a tuple, ``n_classes``,
        ``width``, ``config``, ``report``, ``torch_version``).

    Raises:
        CheckpointError: (a ``ValueError``) naming the file, if it is missing,
            unreadable, corrupt, or does not hold a matching ERFNet state.
    """
    p = Path(path)
    if not p.is_file():
        raise CheckpointError(f"{p}: checkpoint file not found")
    try:
        payload = torch.load(p, map_location="cpu", weights_only=True)
    except Exception as exc:  # noqa: BLE001 - torch raises many types for bad files
        first = _first_line(exc)
        raise _fail(p, f"cannot be read ({type(exc).__name__}: {first})") from None
    if not isinstance(payload, dict) or payload.get("format") != CHECKPOINT_FORMAT:
        raise _fail(p, "no 'format' marker (is it a checkpoint of another program?)")
    if payload.get("version") != CHECKPOINT_VERSION:
        raise _fail(p, f"unsupported version {payload.get('version')!r}")
    meta = _check_meta(p, payload.get("meta"))
    state = payload.get("state_dict")
    if not isinstance(state, dict) or not all(isinstance(v, torch.Tensor) for v in state.values()):
        raise _fail(p, "'state_dict' is missing or not a dict of tensors")
    model = ERFNet(meta["n_classes"], width=float(meta["width"]))
    try:
        model.load_state_dict(state, strict=True)
    except RuntimeError as exc:
        first = _first_line(exc)
        raise _fail(
            p, f"weights do not fit ERFNet({meta['n_classes']}, width={meta['width']}): {first}"
        ) from None
    model.class_names = list(meta["class_names"])
    model.input_size = (int(meta["input_size"][0]), int(meta["input_size"][1]))
    model.to(device).eval()
    meta = dict(meta)
    meta["input_size"] = model.input_size
    return model, meta
