"""Benchmark ERFNet on CPU: parameter counts, inference time, training step time.

Usage::

    python benchmarks/bench_erfnet.py [--threads 1,2] [--reps 5] [--classes 13]

Prints one line per measurement. Timings are medians over ``--reps`` runs after
two warm-up runs, batch 1 for inference, fp32, for each CPU thread count given
(on a busy 2-core machine 1 thread is often faster than 2: OpenMP threads wait
for each other when one of them is descheduled). The training step is measured
through :func:`pslc.vision.train.train_segmenter` at ``TrainConfig.quick()``
settings (includes augmentation and the optimiser step).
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

from pslc.vision.erfnet import ERFNet, count_parameters
from pslc.vision.train import TrainConfig, train_segmenter


def _inference_ms(model: ERFNet, size: tuple[int, int], reps: int) -> float:
    x = torch.rand(1, 3, *size)
    times = []
    with torch.inference_mode():
        for i in range(reps + 2):
            t0 = time.perf_counter()
            model(x)
            if i >= 2:
                times.append(time.perf_counter() - t0)
    return 1000 * statistics.median(times)


def _train_step_seconds(config: TrainConfig, n_classes: int, steps: int) -> float:
    h, w = config.input_size
    rng = np.random.default_rng(0)
    n = config.batch_size * steps
    images = rng.integers(0, 256, (n, h, w, 3), dtype=np.uint8)
    labels = rng.integers(0, n_classes, (n, h, w))
    marks: list[float] = []
    train_segmenter(
        images,
        labels,
        [f"c{i}" for i in range(n_classes)],
        config.model_copy(update={"epochs": 1, "max_steps": None}),
        progress=lambda e: marks.append(e.seconds),
    )
    deltas = np.diff(marks)  # the first step (warm-up, data preparation) is left out
    return float(np.median(deltas))


def main() -> None:
    """Run the benchmark and print the results."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--threads", default="1,2", help="torch CPU thread counts, comma-separated")
    parser.add_argument("--reps", type=int, default=5, help="timed repetitions")
    parser.add_argument("--classes", type=int, default=13, help="number of classes")
    parser.add_argument("--train-steps", type=int, default=6, help="training steps timed")
    args = parser.parse_args()
    threads = [int(t) for t in str(args.threads).split(",")]
    torch.manual_seed(0)
    quick = TrainConfig.quick(device="cpu")

    print(f"torch {torch.__version__}, {args.classes} classes, quick input {quick.input_size}")
    for n_classes in sorted({args.classes, 20}):
        model = ERFNet(n_classes)
        head = count_parameters(model.encoder_head)
        print(
            f"params ERFNet(C={n_classes}, width=1.0): {count_parameters(model):,} "
            f"(full forward uses {count_parameters(model) - head:,}; encoder head {head:,})"
        )
    for width in (0.5, 0.25):
        model = ERFNet(args.classes, width=width)
        print(f"params ERFNet(C={args.classes}, width={width}): {count_parameters(model):,}")

    sizes = [(256, 512), tuple(quick.input_size)]
    for n_threads in threads:
        torch.set_num_threads(n_threads)
        for width in (1.0, 0.5):
            model = ERFNet(args.classes, width=width).eval()
            for size in sizes:
                ms = _inference_ms(model, size, args.reps)
                print(
                    f"inference threads={n_threads} width={width} {size[0]}x{size[1]}: "
                    f"{ms:.1f} ms/image"
                )
        for width in (1.0, 0.5):
            cfg = quick.model_copy(update={"width": width, "num_threads": n_threads})
            sec = _train_step_seconds(cfg, args.classes, args.train_steps)
            h, w = cfg.input_size
            print(
                f"train step threads={n_threads} width={width} batch {cfg.batch_size} x {h}x{w}: "
                f"{sec:.3f} s/step ({sec / cfg.batch_size * 1000:.0f} ms/image)"
            )


if __name__ == "__main__":
    main()
