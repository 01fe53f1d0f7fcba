"""Check the CamVid adapter on the full data set: every frame loads, class histogram.

    python benchmarks/check_camvid.py /work/data/camvid

Loads every frame of train, val and test through ``pslc.scenes.adapters.camvid``
(image and label sizes, label ids 0..11), prints the frame counts (published: 367 /
101 / 233), the class pixel fractions per split, and the median-frequency class
weights of the training split next to the values SegNet publishes for them
(``class_weighting`` in SegNet-Tutorial's Models/segnet_train.prototxt, copied in
``shared/data/classmaps/camvid11_classes.json``): w_c = median(f) / f_c with f_c the
pixels of class c over the pixels of the training images that contain c (Eigen &
Fergus 2015). Measured (docs/scenes.md): the weights agree with SegNet's up to a common
scale of 1.076 and -5..+12 %, except SignSymbol (0.37 after the scale). Exit code 1 if a frame fails or a count differs.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

PUBLISHED = {"train": 367, "val": 101, "test": 233}
NAMES = ("Sky", "Building", "Pole", "Road", "Pavement", "Tree", "SignSymbol", "Fence", "Car",
         "Pedestrian", "Bicyclist")


def histogram(root: str, split: str) -> tuple[np.ndarray, np.ndarray, int, list[str]]:
    """(pixels per class 0..11, image pixels of the images holding each class, frames,
    failures) of one split."""
    from pslc.errors import PslcError
    from pslc.scenes.adapters.camvid import CamVidSource

    src = CamVidSource(root, split=split)
    counts = np.zeros(12, np.int64)
    present = np.zeros(12, np.int64)
    bad = []
    for fid in src.ids():
        try:
            frame = src.load(fid)
            raw = src.load_index(fid)
        except PslcError as e:
            bad.append(f"{fid}: {e}")
            continue
        if frame.rgb.shape != (360, 480, 3):
            bad.append(f"{fid}: image {frame.rgb.shape}")
        c = np.bincount(raw.ravel(), minlength=12)[:12]
        counts += c
        present += np.where(c > 0, raw.size, 0)
    return counts, present, len(src.ids()), bad


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("root")
    ap.add_argument("--classmap", default=str(Path(__file__).resolve().parents[1] / ".." /
                                               "shared/data/classmaps/camvid11_classes.json"))
    args = ap.parse_args(argv)
    ok = True
    train = None
    print(f"{'split':6} {'frames':>6} {'published':>9}  " + " ".join(f"{n[:7]:>7}" for n in NAMES)
          + "  unlab.")
    for split, n_pub in PUBLISHED.items():
        counts, present, n, bad = histogram(args.root, split)
        for b in bad:
            print("  FAIL", b)
        ok &= not bad and n == n_pub
        frac = counts / counts.sum()
        print(f"{split:6} {n:6d} {n_pub:9d}  " + " ".join(f"{v:7.4f}" for v in frac[:11])
              + f"  {frac[11]:.4f}")
        if split == "train":
            train = (counts, present)
    counts, present = train
    f = counts[:11] / np.maximum(present[:11], 1)
    w = np.median(f) / f
    pub = None
    p = Path(args.classmap)
    if p.is_file():
        pub = json.loads(p.read_text(encoding="utf-8")).get("segnet_class_weighting")
    print("\nmedian-frequency weights of the training split (ours / SegNet's published):")
    for i, name in enumerate(NAMES):
        extra = f"{pub[i]:8.4f}  ratio {w[i] / pub[i]:.3f}" if pub else ""
        print(f"  {name:11} {w[i]:8.4f}  {extra}")
    if pub:
        r = w / np.asarray(pub)
        scale = float(np.median(r))
        rest = np.delete(r / scale, 6)
        print(f"ratios over their median ({scale:.3f}, a common scale): "
              f"{rest.min():.3f}..{rest.max():.3f} for every class but SignSymbol "
              f"({r[6] / scale:.3f}: its published weight implies 2.5x fewer sign pixels)")
    print("all frames load" if ok else "FAILURES (see above)")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
