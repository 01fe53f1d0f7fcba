"""Procedural street scenes: RGB, group13 labels, depth, intrinsics and known objects.

Scene ``i`` of seed ``s`` depends only on ``(s, i)`` and the configuration
(``numpy.random.default_rng([s, i])``), so a scene is the same whether 5 or
500 are generated. The camera geometry is exactly the flat-ground pinhole of
the returned :class:`~pslc.scenes.frame.Intrinsics`, so flat-ground depth on
generated scenes is exact up to pixel rounding.
"""

from __future__ import annotations

import numpy as np

from pslc.scenes.classes import OBJECT_CLASSES, PEDESTRIAN, TRAFFIC_SIGN, TRAFFIC_SIGNAL
from pslc.scenes.frame import Frame, Intrinsics
from pslc.scenes.generator.background import render_background
from pslc.scenes.generator.config import GeneratorConfig
from pslc.scenes.generator.layout import sample_camera, sample_street
from pslc.scenes.generator.placement import place_things
from pslc.scenes.generator.sprites import (
    Canvas,
    draw_car,
    draw_lamp,
    draw_ped,
    draw_sign,
    draw_signal,
    draw_tree,
)

_GROUP = {"ped": PEDESTRIAN, "sign": TRAFFIC_SIGN, "signal": TRAFFIC_SIGNAL}


def scene_id(seed: int, index: int) -> str:
    """The frame id of scene ``index`` of ``seed`` (file-name safe, sortable)."""
    return f"g{seed}_{index:05d}"


def _light(rng: np.random.Generator, rgb: np.ndarray, lab: np.ndarray, cam, cfg: GeneratorConfig
           ) -> np.ndarray:
    """Exposure, white balance, a shadow band, optical blur and sensor noise -> uint8."""
    import cv2

    H, W = lab.shape
    gain = rng.uniform(*cfg.exposure)
    tint = 1 + rng.uniform(-cfg.tint, cfg.tint, 3)
    out = rgb * (gain * tint).astype(np.float32)
    if rng.random() < cfg.shadow_prob:                   # a building's shadow across the street
        u0 = rng.uniform(0, W)
        slope = rng.uniform(-1.5, 1.5)
        vv = np.arange(H, dtype=np.float32)[:, None]
        uu = np.arange(W, dtype=np.float32)[None, :]
        horizon = cam.cy - cam.f * np.tan(cam.pitch)
        shade = ((uu - u0 - slope * (vv - horizon)) > 0) & (vv > horizon)
        out *= np.where(shade, np.float32(rng.uniform(0.45, 0.75)), np.float32(1))[..., None]
    sigma = rng.uniform(*cfg.blur_sigma)
    if sigma > 0.2:
        out = cv2.GaussianBlur(out, (0, 0), float(sigma))
    out += rng.standard_normal(out.shape, dtype=np.float32) * np.float32(
        rng.uniform(*cfg.noise_sigma))
    return np.clip(out, 0, 255).astype(np.uint8)


def generate_scene(seed: int, index: int = 0, config: GeneratorConfig | None = None) -> Frame:
    """Render one scene.

    Returns:
        A :class:`Frame` with ``labels13``, ``depth`` (camera depth in metres, NaN for
        sky), ``intrinsics``, and ``meta["objects"]`` (every person, sign and signal:
        instance id, class, position) and ``meta["instances"]`` (uint16 instance map,
        0 = none).
    """
    cfg = config or GeneratorConfig()
    rng = np.random.default_rng([int(seed) & 0xFFFFFFFF, int(index)])
    cam = sample_camera(rng, cfg)
    street = sample_street(rng, cfg)
    things = place_things(rng, street, cfg)
    overcast = bool(rng.random() < cfg.overcast_prob)
    rgb, lab, dep = render_background(rng, cam, street, overcast)
    cv = Canvas(cam, rgb, lab, dep)
    truth = []
    for t in sorted(things, key=lambda t: -t.z):         # painter: far to near
        inst = 0
        if t.kind in _GROUP:
            inst = len(truth) + 1
            truth.append({"instance": inst, "class": OBJECT_CLASSES[_GROUP[t.kind]],
                          "x": round(t.x, 3), "z": round(t.z, 3),
                          **{k: v for k, v in t.params.items()
                             if k in ("type", "where", "height", "size", "mast", "ped")}})
        if t.kind == "ped":
            draw_ped(cv, t, inst)
        elif t.kind == "sign":
            draw_sign(cv, t, inst)
        elif t.kind == "signal":
            draw_signal(cv, t, inst)
        elif t.kind == "tree":
            draw_tree(cv, t, rng)
        elif t.kind == "lamp":
            draw_lamp(cv, t)
        else:
            draw_car(cv, t)
    image = _light(rng, rgb, lab, cam, cfg)
    intr = Intrinsics(cam.f, cam.f, cam.cx, cam.cy, cfg.width, cfg.height, cam.h, cam.pitch)
    visible = set(np.unique(cv.inst).tolist())
    for obj in truth:
        obj["visible_px"] = 0 if obj["instance"] not in visible else None
    if truth:
        counts = np.bincount(cv.inst.ravel(), minlength=len(truth) + 1)
        for obj in truth:
            obj["visible_px"] = int(counts[obj["instance"]])
    meta = {"dataset": "generated", "seed": int(seed), "index": int(index),
            "objects": truth, "instances": cv.inst,
            "street": {"lanes": street.lanes, "crosswalk": street.crosswalk is not None,
                       "overcast": overcast}}
    depth = np.where(np.isfinite(dep), dep, np.nan).astype(np.float32)
    return Frame(scene_id(seed, index), image, lab, intr, depth, meta)


def generate_scenes(n: int, seed: int = 0, size: tuple[int, int] | None = None,
                    config: GeneratorConfig | None = None) -> list[Frame]:
    """Render scenes ``0..n-1`` of ``seed``.

    Args:
        n: Number of scenes.
        seed: Seed of the whole set.
        size: ``(height, width)``; overrides the configuration's.
        config: Generator parameters.
    """
    cfg = config or GeneratorConfig()
    if size is not None:
        cfg = cfg.model_copy(update={"height": int(size[0]), "width": int(size[1])})
        cfg = GeneratorConfig.model_validate(cfg.model_dump())
    return [generate_scene(seed, i, cfg) for i in range(n)]
