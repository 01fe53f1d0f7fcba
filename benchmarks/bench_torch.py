"""Benchmark the differentiable MAP layer (pslc.torch.MAPLayer).

Usage::

    python benchmarks/bench_torch.py [--frames 16] [--objects 30] [--reps 3] [--skip-cvxpylayers]
                                     [--train-frames 8] [--threads 1]

Three measurements, each printed as one line:

1. ``layer``: forward + backward of ``MAPLayer`` on the paper's rules + PRIOR
   (rules/street/prior.psl) over ``--frames`` synthetic frames of ``--objects`` objects
   (``pslc.data.synthetic``, PRIOR a noisy copy of the truth), ρ = 1e-3, loss ``Σ g·x``
   with a fixed random ``g``; median of ``--reps`` after one warm-up.
2. ``cvxpylayers``: the same program, parameter and loss through cvxpylayers (diffcp with
   Clarabel at tolerance ``--cvx-eps``, default 1e-10, derivative mode ``--cvx-mode``, default
   diffcp's own ``lsqr``, which is inexact on this program (1e-2); ``lsmr``/``dense`` are exact
   and far slower: ``dense`` took 7.2 GB at 4 x 10), ``--cvx-reps`` calls, no warm-up call;
   each call's forward and backward are printed as they finish (wall and CPU), then the
   forward values' and gradients' largest differences from pslc's with the speed ratios.
3. ``train``: the layer's forward + backward over ``--train-frames`` frames (the experiment's
   batch size, 8) against one ERFNet training step on CPU at the experiment's settings
   (batch 8, input 128×256, width 0.5, 13 classes, Adam, cross-entropy), both medians.

All random numbers are seeded; timings depend on the machine (the figures in
docs/benchmarks.md name theirs).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # run from a checkout

import pslc.pipeline as pl
from pslc.data.synthetic import paper_database
from pslc.experiment.psl import load_model
from pslc.torch import MAPLayer


def _layer(frames: int, objects: int, prox: float = 1e-3) -> MAPLayer:
    model = load_model("prior", prior=True)
    db = paper_database(frames, objects, seed=0, prior=0.4)
    return MAPLayer(pl.compile(model, db), "PRIOR", prox=prox)


LAST: dict = {}  # wall/CPU seconds of the last _fw_bw's forward and backward


def _fw_bw(fn, v0: torch.Tensor, g: torch.Tensor, label: str = "") -> tuple[float, torch.Tensor, torch.Tensor]:
    v = v0.clone().requires_grad_(True)
    t0, c0 = time.perf_counter(), time.process_time()
    x = fn(v)
    t1, c1 = time.perf_counter(), time.process_time()
    if label:  # printed at once: a slow backward may never finish under a time cap
        print(f"{label}: forward {t1 - t0:.2f} s wall, {c1 - c0:.2f} s CPU", flush=True)
    (x * g).sum().backward()
    t2, c2 = time.perf_counter(), time.process_time()
    LAST.update(fw=t1 - t0, fw_cpu=c1 - c0, bw=t2 - t1, bw_cpu=c2 - c1, cpu=c2 - c0)
    return t2 - t0, x.detach(), v.grad


def _median(fn, v0, g, reps: int):
    """(median wall s, values, gradient, median CPU s) of ``reps`` calls after a warm-up."""
    _fw_bw(fn, v0, g)  # warm-up
    runs, cpus = [], []
    for _ in range(reps):
        runs.append(_fw_bw(fn, v0, g))
        cpus.append(LAST["cpu"])
    return statistics.median(r[0] for r in runs), runs[-1][1], runs[-1][2], statistics.median(cpus)


def bench_layer(args) -> None:
    t0 = time.perf_counter()
    layer = _layer(args.frames, args.objects)
    build = time.perf_counter() - t0
    g = torch.as_tensor(np.random.default_rng(0).normal(size=layer.n_targets))
    v0 = layer.default_input
    secs, x, grad, cpu = _median(layer, v0, g, args.reps)
    st = layer.last_stats
    d = torch.as_tensor(np.random.default_rng(1).normal(size=layer.n_inputs))
    with torch.no_grad():  # central difference of the loss along d (the forward is polished to ~1e-12)
        fd = float(((layer(v0 + 1e-6 * d) - layer(v0 - 1e-6 * d)) * g).sum()) / 2e-6
    print(f"layer: directional derivative {float(grad @ d):.8f}, central difference {fd:.8f}")
    print(f"layer: {args.frames} frames x {args.objects} objects, {layer.n_inputs} inputs, "
          f"{layer.n_targets} targets, {len(layer.program.pots.c)} potentials; build {build:.2f} s; "
          f"forward+backward {secs * 1000:.0f} ms wall, {cpu * 1000:.0f} ms CPU (solve {st['solve_s'] * 1000:.0f} ms, "
          f"polished {st['polished']}, {st['free']} free atoms, {st['active_rows']} active rows)")
    if args.skip_cvxpylayers:
        return
    from pslc.torch.reference import cvxpy_layer

    t0 = time.perf_counter()
    cvx, _ = cvxpy_layer(layer)
    e = args.cvx_eps
    opts = {"solve_method": "Clarabel", "tol_gap_abs": e, "tol_gap_rel": e, "tol_feas": e,
            "mode": args.cvx_mode}

    def run(v):
        return cvx(v, solver_args=opts)[0]

    build_c = time.perf_counter() - t0  # canonicalisation; no warm-up call (each call is minutes at 16x30)
    times, cpus = [], []
    for r in range(args.cvx_reps or args.reps):
        times.append(_fw_bw(run, v0, g, label=f"cvxpylayers ({args.cvx_mode}) call {r + 1}"))
        cpus.append(LAST["cpu"])
        print(f"cvxpylayers ({args.cvx_mode}) call {r + 1}: backward {LAST['bw']:.2f} s wall, "
              f"{LAST['bw_cpu']:.2f} s CPU", flush=True)
    secs_c = statistics.median(t[0] for t in times)
    xc, gc = times[-1][1], times[-1][2]
    print(f"cvxpylayers ({args.cvx_mode}): build {build_c:.1f} s; forward+backward {secs_c * 1000:.0f} ms "
          f"wall, {statistics.median(cpus) * 1000:.0f} ms CPU; pslc is {secs_c / secs:.1f}x faster (wall), "
          f"{statistics.median(cpus) / cpu:.1f}x (CPU); max |x diff| {float((x - xc).abs().max()):.1e}, "
          f"max |grad diff| {float((grad - gc).abs().max()):.1e} (max |grad| {float(grad.abs().max()):.2f}); "
          f"its directional derivative {float(gc @ d):.8f}")


def bench_train(args) -> None:
    from pslc.vision.erfnet import ERFNet

    torch.manual_seed(0)
    net = ERFNet(13, width=0.5)
    opt = torch.optim.Adam(net.parameters(), lr=5e-4)
    x = torch.rand(8, 3, 128, 256)
    y = torch.randint(0, 13, (8, 128, 256))
    times = []
    for i in range(args.reps + 1):
        t0 = time.perf_counter()
        opt.zero_grad()
        loss = torch.nn.functional.cross_entropy(net(x), y)
        loss.backward()
        opt.step()
        if i:
            times.append(time.perf_counter() - t0)
    step = statistics.median(times)
    layer = _layer(args.train_frames, args.objects)
    g = torch.as_tensor(np.random.default_rng(1).normal(size=layer.n_targets))
    secs, _, _, _ = _median(layer, layer.default_input, g, args.reps)
    print(f"train: ERFNet step (batch 8, 128x256, width 0.5, 13 classes) {step * 1000:.0f} ms; "
          f"layer forward+backward over {args.train_frames} frames x {args.objects} objects "
          f"{secs * 1000:.0f} ms = {100 * secs / step:.1f} % of the step")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--frames", type=int, default=16)
    ap.add_argument("--objects", type=int, default=30)
    ap.add_argument("--train-frames", type=int, default=8)
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--skip-cvxpylayers", action="store_true")
    ap.add_argument("--cvx-mode", default="lsqr", choices=["lsqr", "lsmr", "dense"],
                    help="diffcp's derivative mode (lsqr: its default; lsmr and dense are exact "
                         "and much slower, dense only for small programs)")
    ap.add_argument("--cvx-reps", type=int, default=0,
                    help="cvxpylayers calls (default: --reps); 1 for the large sizes")
    ap.add_argument("--cvx-eps", type=float, default=1e-10,
                    help="Clarabel's tolerances inside diffcp (gap abs/rel, feasibility)")
    ap.add_argument("--skip-train", action="store_true")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    print(f"torch {torch.__version__}, {args.threads} thread(s)")
    bench_layer(args)
    if not args.skip_train:
        bench_train(args)


if __name__ == "__main__":
    main()
