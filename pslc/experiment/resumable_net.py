"""The experiment's network stage for long trainings: resumable, step-budgeted, validated.

With ``network.train.resumable: true`` the network is trained by
:func:`pslc.vision.resumable.train_resumable` in a *state folder* of the experiment's
cache, ``CACHE/network-run-<key>/``, whose key is the run's identity alone: the training
settings (:class:`~pslc.vision.resumable.ResumableConfig`), the class names, the input
size and the data (:func:`data_identity`). The whole state is saved every 10 steps, so
a stopped experiment (Ctrl-C, SIGTERM, a crash) continues training where it stopped when
it is started again, to the same network as an uninterrupted run (with the same number
of torch threads); a finished folder is used without loading the training data again.
With a validation split (``data.val``) the network is validated every epoch and the
best step (``best.pt``) is the experiment's network; without one, the last step.

The state folder's key does not hash the code (other stages' keys do): hours of training
are not thrown away for an edit of the training code. Delete the folder to retrain.

``benchmarks/train_camvid.py`` trains with exactly these inputs (the same frames, resized
the same way: :func:`training_arrays`; the same :func:`data_identity`), so a folder it
wrote holds the same run as the experiment's stage with the same settings:
``network.train.state_from: FOLDER`` takes it (its identity is checked first, PSL752 if
it differs; it is copied into the cache, the folder given is left as it is), and the
experiment trains only the steps it still lacks.
"""

from __future__ import annotations

import hashlib
import json
import math
import shutil
import time
from pathlib import Path

import numpy as np

from pslc.experiment.cache import StageRecord, content_hash, file_hash, tree_signature
from pslc.experiment.config import SplitConfig
from pslc.outputs import exclusive_lock

STATE_CODE = "PSL752"
STAGE = "network-run"

__all__ = ["TrainingStopped", "data_identity", "resumable_config", "run_identity",
           "train_network", "training_arrays"]


class TrainingStopped(KeyboardInterrupt):
    """The training stopped before its budget (a signal, or ``stop_after``); its state is
    saved and the next run continues it. The experiment is interrupted as by Ctrl-C."""


def training_arrays(split: SplitConfig, size: tuple[int, int]):
    """(ids, images ``(N, 3, H, W)`` uint8, labels ``(N, H, W)`` uint8) of a split: its
    frames at their own size, resized to ``size`` for the network (images antialiased
    bilinear, labels nearest: :func:`pslc.vision.train.resize_images`)."""
    from pslc.scenes.adapters import open_source
    from pslc.vision.train import resize_images, resize_labels

    if split.source == "generated":
        raise _error("resumable training reads a data set on disk, not generated scenes "
                     "(`network.train.resumable: false` trains on generated scenes)", None)
    src = open_source(split.source, split.path, **split.options)
    ids = src.ids()[: split.count] if split.count else src.ids()
    frames = [src.load(i) for i in ids]
    shapes = {f.shape for f in frames}
    if len(shapes) > 1:      # frames of several sizes: each to the input size on its own
        x = np.concatenate([resize_images(f.rgb[None], size).numpy() for f in frames])
        y = np.concatenate([resize_labels(f.labels13[None], size).numpy() for f in frames])
        import torch

        return ids, torch.from_numpy(x), torch.from_numpy(y)
    x = resize_images(np.stack([f.rgb for f in frames]), size)
    y = resize_labels(np.stack([f.labels13 for f in frames]), size)
    return ids, x, y


def camvid_identity(root: str | Path, splits: tuple[str, ...]) -> str:
    """The data identity of CamVid splits: a hash of the names, sizes and modification
    times of the files of ``<split>/`` and ``<split>annot/`` of each split."""
    sig = json.dumps([tree_signature(Path(root) / d) for s in splits for d in (s, s + "annot")])
    return hashlib.sha256(sig.encode()).hexdigest()[:16]


def _plain_camvid(split: SplitConfig | None) -> str | None:
    """The split name when ``split`` is a whole CamVid split with no other option."""
    if split is None or split.source != "camvid" or split.count is not None:
        return None
    opts = dict(split.options)
    name = opts.pop("split", None)
    return name if isinstance(name, str) and not opts else None


def data_identity(train: SplitConfig, val: SplitConfig | None) -> str:
    """What the training data is (part of the run's identity): for whole CamVid splits
    of one folder, :func:`camvid_identity` of the two (what benchmarks/train_camvid.py
    computes); otherwise a hash of the splits' configurations and files."""
    t, v = _plain_camvid(train), _plain_camvid(val)
    if t and (val is None or v) and (val is None or val.path == train.path):
        return camvid_identity(train.path, (t,) + ((v,) if v else ()))
    parts = []
    for s in (train, val):
        if s is None:
            parts.append(None)
            continue
        cfg = s.model_dump(mode="json", exclude={"size"})
        cfg["files"] = tree_signature(Path(s.path)) if s.path else None
        parts.append(cfg)
    return content_hash("training-data", parts)


def resumable_config(tt, n_train: int):
    """The :class:`~pslc.vision.resumable.ResumableConfig` of ``network.train`` for
    ``n_train`` training frames (validated once an epoch)."""
    from pslc.vision.resumable import ResumableConfig

    return ResumableConfig(steps=int(tt.max_steps), batch_size=tt.batch_size, lr=tt.lr,
                           width=tt.width, class_weight_c=tt.class_weight_c, seed=tt.seed,
                           eval_every=math.ceil(n_train / tt.batch_size))


def run_identity(config, class_names, data: str, size: tuple[int, int]) -> str:
    """The identity string :func:`pslc.vision.resumable.train_resumable` stores."""
    from pslc.vision.resumable import identity_of

    return identity_of(config, class_names, data, size)


def eval_classes(split: SplitConfig, labels) -> list[int]:
    """The classes the validation mIoU averages over: CamVid's 11 (as group13 ids), else
    the classes present in the training labels."""
    if split.source == "camvid":
        from pslc.scenes.classes import camvid_lut

        return sorted({int(v) for v in camvid_lut()[:11]})
    present = np.unique(np.asarray(labels))
    return [int(c) for c in present if c != 255]


def _error(message: str, path: str | None, help: str | None = None):
    from pslc.diagnostics import Diagnostic
    from pslc.errors import DataError

    return DataError(Diagnostic(STATE_CODE, message, path=path, help=help))


def _state(folder: Path) -> dict | None:
    p = folder / "state.pt"
    if not p.is_file():
        return None
    import torch

    try:
        st = torch.load(p, map_location="cpu", weights_only=True)
    except Exception as e:  # noqa: BLE001 - torch raises many types for bad files
        raise _error(f"the training state cannot be read ({type(e).__name__})", str(p),
                     "delete the folder to train again") from None
    return {"identity": st.get("identity"), "step": int(st.get("step", 0))}


def _adopt(source: Path, folder: Path, identity: str, log) -> None:
    """Copy ``source`` (a state folder of the same run, further than ``folder``) into the
    cache, after checking its identity."""
    st = _state(source) if source.is_dir() else None
    if st is None:
        raise _error("network.train.state_from is not a training folder (no state.pt)",
                     str(source), "give a folder written by benchmarks/train_camvid.py, or "
                     "remove the key to train inside the experiment")
    if st["identity"] != identity:
        theirs = _identity_diff(st["identity"], identity)
        raise _error(f"network.train.state_from holds another run ({theirs})", str(source),
                     "its settings or data differ from this experiment's network.train "
                     "and data: train with the same ones, or remove the key")
    mine = _state(folder)
    if mine is not None and mine["step"] >= st["step"]:
        log(f"network: the cache's state (step {mine['step']}) is not behind "
            f"{source} (step {st['step']}); keeping it")
        return
    tmp = folder.with_name(f".{folder.name}.adopt")
    shutil.rmtree(tmp, ignore_errors=True)
    shutil.copytree(source, tmp, ignore=shutil.ignore_patterns(".*", "*.tmp"))
    if folder.exists():
        shutil.rmtree(folder)
    tmp.rename(folder)
    log(f"network: took the training state of {source} (step {st['step']})")


def _identity_diff(a: str | None, b: str) -> str:
    try:
        da, db = json.loads(a or "{}"), json.loads(b)
    except ValueError:
        return "unreadable identity"
    bad = []
    for k in sorted(set(da) | set(db)):
        if k == "config" and isinstance(da.get(k), dict):
            bad += [f"{k}.{c}: {da[k].get(c)!r} != {db[k].get(c)!r}"
                    for c in sorted(set(da[k]) | set(db[k])) if da[k].get(c) != db[k].get(c)]
        elif da.get(k) != db.get(k):
            bad.append(f"{k}: {da.get(k)!r} != {db.get(k)!r}")
    return "; ".join(bad[:4]) or "identity differs"


def train_network(ctx, stop_after: int | None = None):
    """The network of ``network.train`` (resumable): ``(model, meta, key, info)``.

    ``stop_after`` stops the training once that many steps are done (a test's
    interruption); the experiment is then interrupted (:class:`TrainingStopped`)."""
    from pslc.scenes.classes import NAMES
    from pslc.vision.checkpoint import load_checkpoint

    cfg = ctx.config
    tt = cfg.network.train
    t0 = time.perf_counter()
    train, val = cfg.data.train, cfg.data.val
    size = (int(tt.input_size[0]), int(tt.input_size[1]))
    ident_data = data_identity(train, val)
    n_train = len(ctx.train.ids())
    rc = resumable_config(tt, n_train)
    identity = run_identity(rc, list(NAMES), ident_data, size)
    key = content_hash(STAGE, identity)
    folder = ctx.cache.folder(STAGE, key)
    pick = "best.pt" if val is not None else "last.pt"
    # one experiment at a time trains (or takes over) the state of a cache's run
    with exclusive_lock(ctx.cache.root / f".lock-{STAGE}-{key}"):
        if tt.state_from:
            _adopt(Path(tt.state_from), folder, identity, ctx.log)
        st = _state(folder)
        if st is not None and st["identity"] != identity:
            raise _error("the cache's training folder holds another run", str(folder),
                         "delete the folder")
        done_before = st is not None and st["step"] >= rc.steps and (folder / pick).is_file()
        if not done_before:
            _train(ctx, folder, rc, ident_data, size, stop_after)
    history = json.loads((folder / "history.json").read_text(encoding="utf-8"))
    model, meta = load_checkpoint(folder / pick, device="cpu")
    ctx.cache.records.append(StageRecord("network", key, done_before,
                                         time.perf_counter() - t0))
    net_key = content_hash("network", key, file_hash(folder / pick))
    info = {"source": "train", "resumable": True, "checkpoint": str(folder / pick),
            "state_folder": str(folder), "steps": rc.steps,
            "best": history.get("best"), "curve": history.get("val") or [],
            "meta": _meta(meta, history, rc, n_train), "crops": False}
    info["meta"]["n_params"] = int(sum(p.numel() for p in model.parameters()))
    return model, meta, net_key, info


def _train(ctx, folder: Path, rc, ident_data: str, size, stop_after: int | None) -> None:
    from pslc.scenes.classes import NAMES
    from pslc.vision.resumable import train_resumable

    cfg = ctx.config
    _, x, y = training_arrays(cfg.data.train, size)
    val = None
    if cfg.data.val is not None:
        _, vx, vy = training_arrays(cfg.data.val, size)
        val = (vx, vy)
    classes = eval_classes(cfg.data.train, y)
    bar = None
    if not ctx.quiet:
        from pslc.progress import progress

        bar = progress(total=rc.steps, desc="train network", unit="step")

    def log(s: str) -> None:
        if bar is not None and s.startswith("step "):
            bar.set_postfix_str(s, refresh=False)
        ctx.log(f"network: {s}")

    try:
        hist = train_resumable(folder, x, y, list(NAMES), rc, val, classes, ident_data,
                               stop_after=stop_after, log=log,
                               on_step=(lambda s: bar.update(1)) if bar is not None else None)
    finally:
        if bar is not None:
            bar.close()
    if not hist["done"]:
        step = hist["train"][-1]["step"] if hist["train"] else 0
        raise TrainingStopped(f"training stopped at step {step} of {rc.steps} (its state "
                                f"is in {folder}; run the experiment again to continue)")


def _meta(meta: dict, history: dict, rc, n_train: int) -> dict:
    rep = meta.get("report") or {}
    train = history.get("train") or []
    return {"n_classes": meta.get("n_classes"), "width": meta.get("width"),
            "input_size": meta.get("input_size"),
            "steps": train[-1]["step"] if train else 0, "steps_planned": rc.steps,
            "epochs_completed": (train[-1]["step"] if train else 0) // max(1, rc.eval_every),
            # wall seconds of every run of the folder (a folder written before they were
            # recorded: those of its last validation, since its last start)
            "seconds": history.get("seconds") or (history.get("val") or [{}])[-1].get("seconds"),
            "cpu_seconds": history.get("cpu_seconds"),
            "stopped_early": False, "n_params": None, "device": "cpu",
            "best_step": (history.get("best") or {}).get("step"),
            "final_loss": train[-1]["loss"] if train else None,
            "val_miou": rep.get("val_miou"), "train_frames": n_train,
            "epoch_losses": None}
