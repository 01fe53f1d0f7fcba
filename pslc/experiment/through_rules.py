"""Fine-tuning the network through the rules (``network.train_through_rules``).

The paper applies the rules after the network. This stage fine-tunes the experiment's
ERFNet, starting from the network stage's result, with the segmentation loss plus a
loss on the rules + prior model of the training split's oracle objects (docs/torch.md):

* every step takes ``frames_per_step`` training frames (a seeded draw, epoch by epoch)
  at their own size, the network's softmax gives ``PRIOR(o, c)`` = the mean probability
  of class c over object o's ground-truth pixels (differentiable), and the observations
  of the rules are the training split's ground-truth ones (the train-data stage, the
  same that the weights are learned on);
* ``loss: map``: the squared distance of the rules + prior MAP state of ISTYPE
  (:class:`pslc.torch.MAPLayer`, one per frame, built once) from the objects' true
  classes; ``loss: energy``: the NeuPSL energy loss, the rules + prior model's energy
  at the true classes as a function of PRIOR; ``loss: segmentation``: the same
  fine-tune with the segmentation loss alone (the fair control: same start, frames,
  steps, seeds); ``off`` (default): no fine-tuning;
* Adam with a poly-decayed learning rate over ``steps`` optimiser steps; batch-norm
  statistics frozen (a step sees one or two frames), dropout seeded per step; a checkpoint every
  ``checkpoint_every`` steps beside the cache entry, from which an interrupted run goes
  on bit for bit.

The fine-tuned network replaces the network for every later stage (its key becomes this
stage's key, so predictions and inference are recomputed for it). The comparison of the
arms is printed by ``python -m pslc.experiment.through_rules_compare RUN...``.
"""

from __future__ import annotations

import copy
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field

CODE = ("pslc.experiment.through_rules", "pslc.torch", "pslc.learn.implicit", "pslc.vision",
        "pslc.ground", "pslc.backend", "pslc.model", "pslc.data", "pslc.pipeline",
        "pslc.experiment.psl", "pslc.experiment.measure")


class ThroughRulesConfig(BaseModel):
    """Fine-tuning ERFNet through the rules + prior model (docs/torch.md)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    loss: Literal["off", "map", "energy", "segmentation"] = Field(
        "off", description="off: no fine-tuning; map: segmentation loss + squared error of the "
                           "rules + prior MAP of ISTYPE against the true classes (pslc.torch."
                           "MAPLayer); energy: segmentation loss + the NeuPSL energy loss (the "
                           "model's energy at the true classes); segmentation: the same "
                           "fine-tune with the segmentation loss alone (the control).")
    steps: int = Field(100, ge=1, description="Optimiser steps (the budget: steps, not seconds).")
    frames_per_step: int = Field(1, ge=1, description="Training frames per step (whole frames).")
    lr: float = Field(1e-4, gt=0, description="Adam learning rate, poly-decayed over the steps.")
    segmentation_weight: float = Field(1.0, ge=0, description="Weight of the cross-entropy.")
    rules_weight: float = Field(1.0, ge=0, description="Weight of the rules loss (map or energy), "
                                                       "per object.")
    prox: float = Field(1e-3, ge=0, description="The layer's proximal term ρ (unique MAP state).")
    seed: int = Field(0, description="Seed of the frame draws and the dropout.")
    checkpoint_every: int = Field(25, ge=1, description="Steps between resumable checkpoints.")


# ------------------------------------------------------------------ per frame ----
@dataclass
class _Item:
    """One training frame, ready for a step."""

    image: Any  # torch uint8 [3, H, W]
    labels: Any  # torch long [H, W]
    boxes: list  # per object: (y0, y1, x0, x1, bool mask tensor)
    layer: Any  # MAPLayer or None (a frame without objects)
    in_obj: Any = None  # layer input k -> object index
    in_cls: Any = None  # layer input k -> class index
    truth: Any = None  # ISTYPE target values of the true classes, in layer.targets order
    energy: tuple | None = None  # (z0, P, w, squared, hinge) of the energy at the truth


def frame_rows(rows, image: str):
    """The train-data rows of one frame (a :class:`pslc.experiment.psl.Rows`)."""
    from pslc.experiment.psl import Rows

    out = Rows.empty()
    for attr in ("under", "behind", "colour", "distance", "targets", "truth"):
        setattr(out, attr, [r for r in getattr(rows, attr) if r[2] == image])
    return out


def build_item(frame, objects, rows, prior_model, prior_weights, prox: float) -> _Item:
    """A frame's tensors and its MAP layer (rules + prior over its oracle objects)."""
    import numpy as np
    import torch

    from pslc.pipeline import compile as compile_model
    from pslc.scenes.classes import PSL_CLASSES
    from pslc.torch import MAPLayer

    image = torch.from_numpy(np.ascontiguousarray(frame.rgb)).permute(2, 0, 1)
    labels = torch.from_numpy(frame.labels13.astype(np.int64))
    boxes = [(o.y0, o.y1, o.x0, o.x1, torch.from_numpy(o.mask.copy())) for o in objects]
    if not objects:
        return _Item(image, labels, boxes, None)
    fr = frame_rows(rows, frame.id)
    fr.prior = [(o.id, c, frame.id, 0.5) for o in objects for c in PSL_CLASSES]
    layer = MAPLayer(compile_model(prior_model, fr.database(prior=True), weights=prior_weights),
                     "PRIOR", prox=prox)
    pos = {o.id: i for i, o in enumerate(objects)}
    cls = {c: j for j, c in enumerate(PSL_CLASSES)}
    in_obj = torch.tensor([pos[args[0]] for _, args in layer.inputs])
    in_cls = torch.tensor([cls[args[1]] for _, args in layer.inputs])
    true = {o.id: o.cls for o in objects}
    truth = np.array([1.0 if true[a[0]] == a[1] else 0.0 for _, a in layer.targets])
    return _Item(image, labels, boxes, layer, in_obj, in_cls, torch.from_numpy(truth),
                 energy_terms(layer, truth))


def energy_terms(layer, truth) -> tuple:
    """``(z0, P, w, squared, hinge)``: each weighted potential of the layer's program at the
    target values ``truth`` is ``w·h(z0 + P·v)^k`` in the input values ``v``."""
    import numpy as np
    import torch

    prog = layer.program
    w = np.nan_to_num(layer.rule_weights)[prog.pot_rule]
    z0 = prog.pots.A @ truth + prog.pots.c
    return (torch.from_numpy(z0), torch.from_numpy(prog.pot_param.toarray()), torch.from_numpy(w),
            torch.from_numpy(prog.pots.power == 2), torch.from_numpy(prog.pots.hinge))


def object_prior(probs, boxes, class_ids):
    """``[objects, classes]`` mean probability of each class over each object's pixels;
    ``probs`` ``[13, H, W]`` (differentiable)."""
    import torch

    rows = []
    for y0, y1, x0, x1, mask in boxes:
        crop = probs[class_ids, y0:y1, x0:x1]
        rows.append(crop[:, mask].mean(dim=1))
    return torch.stack(rows)


def energy_at_truth(item: _Item, v):
    """The rules + prior model's energy (weighted potentials) at the true classes, as a
    function of the PRIOR values ``v`` (in ``item.layer.inputs`` order)."""
    import torch

    z0, P, w, squared, hinge = item.energy
    z = z0 + P @ v
    d = torch.where(hinge, torch.clamp(z, min=0.0), z)
    return (w * torch.where(squared, d * d, d)).sum()


def _rules_losses(item: _Item, probs, class_ids, want: str):
    """(map loss, energy loss) of one frame, per object; only ``want``'s has a graph."""
    import torch

    prior = object_prior(probs, item.boxes, class_ids)
    v = prior[item.in_obj, item.in_cls].to(torch.float64).clamp(0.0, 1.0)
    n = len(item.boxes)
    with torch.set_grad_enabled(want == "map" and torch.is_grad_enabled()):
        x = item.layer(v)
        map_loss = ((x - item.truth) ** 2).sum() / n
    with torch.set_grad_enabled(want == "energy" and torch.is_grad_enabled()):
        en = energy_at_truth(item, v) / n
    return map_loss, en


# ------------------------------------------------------------------ the loop ----
def step_frames(n: int, per_step: int, step: int, seed: int) -> list[int]:
    """The frames of step ``step`` (0-based): consecutive slices of seeded permutations."""
    import numpy as np

    out, k = [], step * per_step
    while len(out) < per_step:
        epoch, off = divmod(k, n)
        perm = np.random.default_rng([seed, epoch]).permutation(n)
        out.append(int(perm[off]))
        k += 1
    return out


def _set_lr(opt, cfg: ThroughRulesConfig, step: int) -> None:
    for g in opt.param_groups:
        g["lr"] = cfg.lr * max(0.0, 1.0 - step / cfg.steps) ** 0.9


def _train_mode(model) -> None:
    """Dropout on, batch-norm statistics frozen (a step sees only a few frames)."""
    from torch import nn

    model.train()
    for m in model.modules():
        if isinstance(m, nn.modules.batchnorm._BatchNorm):
            m.eval()


def finetune(model, items: list, cfg: ThroughRulesConfig, class_weights, input_size,
             partial: Path | None = None, progress=None) -> tuple[Any, dict]:
    """Fine-tune a copy of ``model`` for ``cfg.steps`` steps; ``items[i]()`` builds frame
    i's :class:`_Item` (called once, on first use); ``input_size(h, w)`` is the network
    input of an ``h × w`` frame. With ``partial`` a checkpoint is kept there every
    ``cfg.checkpoint_every`` steps and a run goes on from it. ``progress(step, history)``
    is called after every step. Returns the model and the history (losses per step)."""
    import torch
    from torch.nn import functional as F

    from pslc.experiment.measure import GROUP_OF
    from pslc.scenes.classes import PSL_CLASSES

    model = copy.deepcopy(model).to("cpu")
    class_ids = [GROUP_OF[c] for c in PSL_CLASSES]
    opt = torch.optim.Adam(model.parameters(), lr=cfg.lr, weight_decay=1e-4)
    cw = torch.as_tensor(class_weights, dtype=torch.float32)
    hist: dict = {"step": [], "segmentation": [], "map": [], "energy": []}
    start = 0
    if partial is not None and partial.is_file():
        state = torch.load(partial, weights_only=True)
        model.load_state_dict(state["model"])
        opt.load_state_dict(state["optimizer"])
        hist, start = state["history"], int(state["step"])
    built: dict[int, _Item] = {}
    for step in range(start, cfg.steps):
        torch.manual_seed(cfg.seed * 1_000_003 + step)
        _set_lr(opt, cfg, step)
        _train_mode(model)
        opt.zero_grad(set_to_none=True)
        sums = {"segmentation": 0.0, "map": 0.0, "energy": 0.0}
        chosen = step_frames(len(items), cfg.frames_per_step, step, cfg.seed)
        for i in chosen:
            if i not in built:
                built[i] = items[i]()
            it = built[i]
            h, w = it.labels.shape
            x = it.image[None].float().div(255.0)
            if tuple(input_size(h, w)) != (h, w):
                x = F.interpolate(x, size=input_size(h, w), mode="bilinear", align_corners=False)
            logits = model(x)
            if logits.shape[-2:] != (h, w):
                logits = F.interpolate(logits, size=(h, w), mode="bilinear", align_corners=False)
            seg = F.cross_entropy(logits, it.labels[None], weight=cw, ignore_index=255)
            loss = cfg.segmentation_weight * seg
            sums["segmentation"] += float(seg.detach())
            if it.layer is not None:
                probs = torch.softmax(logits[0], dim=0)
                m, e = _rules_losses(it, probs, class_ids, cfg.loss)
                sums["map"] += float(m.detach())
                sums["energy"] += float(e.detach())
                if cfg.loss in ("map", "energy"):
                    loss = loss + cfg.rules_weight * (m if cfg.loss == "map" else e).float()
            (loss / len(chosen)).backward()
        opt.step()
        hist["step"].append(step + 1)
        for k, v in sums.items():
            hist[k].append(round(v / len(chosen), 6))
        if partial is not None and ((step + 1) % cfg.checkpoint_every == 0) and step + 1 < cfg.steps:
            from pslc.outputs import atomic_file

            with atomic_file(partial, what="fine-tune checkpoint") as fh:
                torch.save({"model": model.state_dict(), "optimizer": opt.state_dict(),
                            "history": hist, "step": step + 1}, fh)
        if progress is not None:
            progress(step + 1, hist)
    model.eval()
    return model, hist


# ------------------------------------------------------------------ the stage ----
def stage_finetune(ctx, predict, net_key: str, net_info: dict, prior_model, prior_weights,
                   weights_key: str, train_rows, train_key: str) -> tuple[str, dict]:
    """Fine-tune the experiment's network through the rules when configured; returns the
    network key and info the later stages use (unchanged when ``loss`` is ``off``).

    ``predict`` is the network stage's predictor; its ``model`` gets the fine-tuned
    weights, so every later prediction uses the fine-tuned network."""
    cfg = ctx.config.network.train_through_rules
    if cfg.loss == "off":
        return net_key, net_info
    import numpy as np

    from pslc.experiment.cache import code_hash, content_hash, file_hash
    from pslc.experiment.measure import oracle
    from pslc.experiment.network import predict_input
    from pslc.experiment.psl import rule_path
    from pslc.outputs import write_atomic
    from pslc.scenes.classes import NAMES
    from pslc.vision.checkpoint import load_checkpoint, save_checkpoint
    from pslc.vision.train import class_frequencies, class_weights

    net = ctx.config.network
    key = content_hash("finetune", code_hash(*CODE), net_key, train_key, weights_key, cfg,
                       file_hash(rule_path(ctx.config.rules.prior_rules)), ctx.config.rules.prior_weight,
                       net.train.class_weight_c, net.predict_size)
    model = predict.model
    trained = tuple(getattr(model, "input_size", None) or ()) or None

    def size(h, w):
        return predict_input((h, w), net.predict_size, net_info.get("predict_scale"), trained)

    def compute(folder: Path):
        frames = ctx.train.frames(ctx.progress)
        freq = class_frequencies(np.stack([f.labels13 for f in frames]), len(NAMES))
        cw = class_weights(freq, net.train.class_weight_c)
        scenes = ctx.config.scenes

        def item(f):
            return lambda: build_item(f, oracle(f, scenes).objects, train_rows, prior_model,
                                      prior_weights, cfg.prox)

        partial = ctx.cache.root / f".finetune-{key}.partial.pt"
        ctx.cache.root.mkdir(parents=True, exist_ok=True)
        def note(step, hist):
            if step % 10 == 0 or step == cfg.steps:
                ctx.log(f"through rules ({cfg.loss}) step {step}/{cfg.steps}: segmentation "
                        f"{hist['segmentation'][-1]:.4f}, map {hist['map'][-1]:.4f}, "
                        f"energy {hist['energy'][-1]:.4f}")

        tuned, hist = finetune(model, [item(f) for f in frames], cfg, cw, size, partial, note)
        tuned.class_names, tuned.input_size = list(NAMES), getattr(model, "input_size", None)
        save_checkpoint(folder / "erfnet.pt", tuned, list(NAMES),
                        tuple(tuned.input_size or frames[0].shape), cfg, None)
        write_atomic(folder / "history.json", json.dumps(hist) + "\n", what="fine-tune history")
        partial.unlink(missing_ok=True)
        return tuned.state_dict(), hist

    def load(folder: Path):
        m, _ = load_checkpoint(folder / "erfnet.pt", device="cpu")
        return m.state_dict(), json.loads((folder / "history.json").read_text())

    state, hist = ctx.cache.run("finetune", key, compute, load)
    model.load_state_dict(state)
    model.eval()
    info = dict(net_info)
    info["through_rules"] = {**cfg.model_dump(mode="json"), "start_key": net_key,
                             "first": {k: v[0] for k, v in hist.items() if v},
                             "last": {k: v[-1] for k, v in hist.items() if v}}
    return key, info
