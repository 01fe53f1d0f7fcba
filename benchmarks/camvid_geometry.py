"""Estimate CamVid's horizon and camera height from labelled pedestrians; check on cars.

    python benchmarks/camvid_geometry.py /work/data/camvid [--split train]

Prints the fit on the pedestrians of the split (horizon row, camera height for an
assumed pedestrian height of 1.70 m), per CamVid sequence (frame-id prefix), the car
heights that fit implies (a car is about 1.5 m), the spread of the implied pedestrian
heights (an upper bound on the relative error of flat-ground distances, since real
heights vary too), and the per-frame "top of the road region" horizon of the old adapter
for comparison. See pslc.scenes.camvid_geometry and docs/scenes.md.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np


def _spread(x: np.ndarray) -> float:
    q = np.percentile(x, [25, 50, 75])
    return float((q[2] - q[0]) / 2 / q[1])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("root")
    ap.add_argument("--split", nargs="+", default=["train", "val"])
    args = ap.parse_args(argv)
    from pslc.scenes.adapters.camvid import CamVidSource
    from pslc.scenes.camvid_geometry import (
        CAR_HEIGHT_M,
        PEDESTRIAN_HEIGHT_M,
        fit_ground_line,
        footed_objects,
    )

    src = CamVidSource(args.root, split=args.split)
    peds, cars, road_top = [], [], []
    for fid in src.ids():
        raw = src.load_index(fid)
        peds += footed_objects(fid, raw, 9, (3, 4))
        cars += footed_objects(fid, raw, 8, (3,), min_area=400)
        rows = np.flatnonzero((raw == 3).sum(axis=1) > 0.01 * raw.shape[1])
        if rows.size:
            road_top.append(rows[0] / raw.shape[0])
    h = 360.0
    fit = fit_ground_line(peds)
    cam = fit.camera_height(PEDESTRIAN_HEIGHT_M)
    print(f"{'+'.join(args.split)}: {len(src.ids())} frames, {len(peds)} pedestrians and {len(cars)} cars "
          f"with a visible foot")
    print(f"pedestrians: horizon row {fit.horizon:.1f} of 360 ({fit.horizon / h:.3f} of the "
          f"height), camera height {cam:.2f} m for {PEDESTRIAN_HEIGHT_M} m pedestrians "
          f"(residual MAD {fit.residual_mad:.1f} px)")
    ph = fit.implied_heights(peds, cam)
    q = np.percentile(ph, [10, 25, 50, 75, 90])
    print(f"implied pedestrian heights: median {q[2]:.2f} m, IQR {q[1]:.2f}-{q[3]:.2f}, "
          f"10-90 % {q[0]:.2f}-{q[4]:.2f} (relative IQR/2 {(q[3] - q[1]) / 2 / q[2]:.1%})")
    ch = fit.implied_heights(cars, cam)
    q = np.percentile(ch, [25, 50, 75])
    print(f"implied car heights: median {q[1]:.2f} m (IQR {q[0]:.2f}-{q[2]:.2f}; a car is "
          f"about {CAR_HEIGHT_M} m)")
    cfit = fit_ground_line(cars)
    print(f"cars alone: horizon row {cfit.horizon:.1f}, camera height "
          f"{cfit.camera_height(CAR_HEIGHT_M):.2f} m for {CAR_HEIGHT_M} m cars")
    for seq in sorted({p.frame.split("_")[0] for p in peds}):
        sp = [p for p in peds if p.frame.startswith(seq + "_")]
        if len(sp) >= 10:
            f = fit_ground_line(sp)
            c = f.camera_height(PEDESTRIAN_HEIGHT_M)
            sc = [x for x in cars if x.frame.startswith(seq + "_")]
            pi = f.implied_heights(sp, c)
            ci = f.implied_heights(sc, c)
            print(f"  sequence {seq:7}: {len(sp):4d} pedestrians, horizon {f.horizon:6.1f} "
                  f"({f.horizon / h:.3f}), camera height {c:.2f} m; implied pedestrian "
                  f"heights IQR/2 {_spread(pi):.1%}; {len(sc)} cars: median "
                  f"{np.median(ci):.2f} m" if len(ci) else "")
    rt = np.asarray(road_top)
    print(f"old adapter (top of the road region per frame): horizon fraction median "
          f"{np.median(rt):.3f}, 10-90 % {np.percentile(rt, 10):.3f}-{np.percentile(rt, 90):.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
