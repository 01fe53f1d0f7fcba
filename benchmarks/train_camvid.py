"""Train ERFNet on CamVid train (model selection on val), resumably, on the CPU.

    nice -n 19 python benchmarks/train_camvid.py /work/data/camvid -o runs/camvid-net \\
        --steps 1000 --size 176 240            # run again to continue after a stop

Frames are resized to ``--size`` (images antialiased, labels nearest) and the network
is trained on whole frames with pslc.vision.resumable (step budget, seeded, state
saved every 10 steps, val mIoU every epoch, ``best.pt`` = the best val step). The
network has the 13 group13 outputs the experiment needs; CamVid's 11 classes map to 11
of them (no ``ground``, no separate ``traffic_signal``), and the mIoU is over those 11.
``--time-steps N`` only measures N steps and prints seconds per step; ``--curve`` prints
the learning curve of the folder (validation mIoU and pedestrian IoU per epoch) and a
log-linear extrapolation of the steps that would reach the targets (mIoU 0.50, pedestrian
IoU 0.30): a rough guide, since the poly schedule bends the curve at its end.
The data stays outside the repository (CamVid is research-only: commit nothing of it).
"""

from __future__ import annotations

import argparse
import json
import sys
import time


def load_split(root: str, split: str, size: tuple[int, int]):
    """The frames of a CamVid split as the experiment's resumable stage reads them."""
    from pslc.experiment.config import SplitConfig
    from pslc.experiment.resumable_net import training_arrays

    return training_arrays(SplitConfig(source="camvid", path=root, options={"split": split}),
                           size)


def curve(folder: str) -> int:
    import numpy as np

    with open(f"{folder}/history.json", encoding="utf-8") as fh:
        h = json.load(fh)
    val, train = h["val"], h["train"]
    print(f"{len(train)} steps of {h['identity']['config']['steps']}; best {h['best']}")
    print(f"{'step':>5} {'epoch':>6} {'loss':>7} {'val mIoU':>8} {'ped IoU':>7} {'sign IoU':>8} "
          f"{'car IoU':>7} {'seconds':>8}")
    for v in val:
        loss = np.mean([t["loss"] for t in train if v["step"] - 46 < t["step"] <= v["step"]])
        print(f"{v['step']:5d} {v['epoch']:6.2f} {loss:7.3f} {v['miou']:8.3f} "
              f"{v['iou']['pedestrian']:7.3f} {v['iou']['traffic_sign']:8.3f} "
              f"{v['iou']['car']:7.3f} {v['seconds']:8.0f}")
    late = val[len(val) // 2:]
    if len(late) >= 2:
        x = np.log([v["step"] for v in late])
        for key, target in (("miou", 0.50), ("pedestrian", 0.30)):
            y = np.array([v["miou"] if key == "miou" else v["iou"][key] for v in late])
            a, b = np.polyfit(x, y, 1)
            need = float(np.exp((target - b) / a)) if a > 0 else float("inf")
            print(f"{key} {target}: log-linear fit over the last {len(late)} validations "
                  f"reaches it at about {need:.0f} steps ({need / 46:.0f} epochs)")
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("root")
    ap.add_argument("-o", "--out", required=True)
    ap.add_argument("--steps", type=int, default=1000)
    ap.add_argument("--size", type=int, nargs=2, default=(176, 240))
    ap.add_argument("--width", type=float, default=0.5)
    ap.add_argument("--lr", type=float, default=2e-3)
    ap.add_argument("--batch-size", type=int, default=8)
    ap.add_argument("--class-weight-c", type=float, default=1.10)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--stop-after", type=int, default=None)
    ap.add_argument("--time-steps", type=int, default=None)
    ap.add_argument("--curve", action="store_true")
    args = ap.parse_args(argv)
    if args.curve:
        return curve(args.out)

    import torch

    from pslc.experiment.resumable_net import camvid_identity
    from pslc.scenes.classes import NAMES, camvid_lut
    from pslc.vision.resumable import ResumableConfig, train_resumable

    torch.set_num_threads(args.threads)
    size = (int(args.size[0]), int(args.size[1]))
    t = time.perf_counter()
    ids, x, y = load_split(args.root, "train", size)
    vids, vx, vy = load_split(args.root, "val", size)
    print(f"loaded {len(ids)} train, {len(vids)} val frames at {size} "
          f"in {time.perf_counter() - t:.0f} s", flush=True)
    lut = camvid_lut()
    classes = sorted({int(v) for v in lut[:11]})
    ident = camvid_identity(args.root, ("train", "val"))  # = the experiment's (same run)
    per_epoch = -(-len(ids) // args.batch_size)
    cfg = ResumableConfig(steps=args.steps, batch_size=args.batch_size, lr=args.lr,
                          width=args.width, class_weight_c=args.class_weight_c,
                          seed=args.seed, eval_every=per_epoch)
    if args.time_steps:
        out = f"{args.out}/.timing"
        import shutil

        shutil.rmtree(out, ignore_errors=True)
        t = time.perf_counter()
        train_resumable(out, x, y, NAMES, cfg, None, classes, ident, stop_after=args.time_steps)
        dt = (time.perf_counter() - t) / args.time_steps
        print(f"{dt:.2f} s/step ({dt / args.batch_size:.3f} s/frame) at {size}, "
              f"width {args.width}; epoch = {per_epoch} steps = {dt * per_epoch / 60:.1f} min")
        shutil.rmtree(out, ignore_errors=True)
        return 0
    hist = train_resumable(args.out, x, y, NAMES, cfg, (vx, vy), classes, ident,
                           stop_after=args.stop_after,
                           log=lambda s: print(time.strftime("%H:%M:%S"), s, flush=True))
    print(json.dumps({"best": hist["best"], "done": hist["done"]}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
