"""Ground, building façades, far backdrop and sky: one vectorised ray cast per pixel."""

from __future__ import annotations

import numpy as np

from pslc.scenes.classes import BUILDING, GROUND, NATURE, ROAD, SIDEWALK, SKY
from pslc.scenes.generator.layout import Block, Camera, Street

FAR_Z = 230.0
"""Distance of the backdrop (distant trees and houses along the horizon)."""


def _noise(rng: np.random.Generator, shape: tuple[int, int], scale: int) -> np.ndarray:
    """Smooth noise in [-1, 1] with features about ``scale`` pixels across."""
    import cv2

    h, w = shape
    small = rng.uniform(-1, 1, (max(2, h // scale + 2), max(2, w // scale + 2))).astype(np.float32)
    return cv2.resize(small, (w, h), interpolation=cv2.INTER_CUBIC)


def _facade(cam: Camera, fx: float, blocks: list[Block], dx, down, fwd, best_t, rgb, lab, dep,
            gap_tree: float, green: tuple[int, int, int]) -> None:
    """Paint the building row on the plane X = fx where it is nearer than ``best_t``."""
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(dx * fx > 0, fx / dx, np.inf)
    z = t * fwd
    y = cam.h - t * down
    hit = np.isfinite(t) & (t < best_t) & (z > 0.5) & (y >= 0)
    if not hit.any() or not blocks:
        return
    z0 = np.array([b.z0 for b in blocks])
    z1 = np.array([b.z1 for b in blocks])
    hts = np.array([b.height for b in blocks])
    zi, yi, ti = z[hit], y[hit], t[hit]
    k = np.clip(np.searchsorted(z0, zi, side="right") - 1, 0, len(blocks) - 1)
    inside = (zi >= z0[k]) & (zi < z1[k]) & (zi >= z0[0])
    build = inside & (yi <= hts[k])
    tree = ~inside & (yi <= gap_tree) & (zi >= z0[0])
    idx = np.flatnonzero(hit)
    cols = np.array([b.colour for b in blocks], np.float32)
    wins = np.array([b.window for b in blocks], np.float32)
    floor = np.array([b.floor_m for b in blocks])[k]
    bay = np.array([b.bay_m for b in blocks])[k]
    win = ((yi % floor) > 0.35 * floor) & ((yi % floor) < 0.8 * floor) & \
          (((zi - z0[k]) % bay) > 0.3 * bay) & (((zi - z0[k]) % bay) < 0.8 * bay) & (yi > 0.6)
    colour = np.where(win[:, None], wins[k], cols[k])
    shade = 0.85 if fx < 0 else 1.0
    sel = idx[build]
    rgb.reshape(-1, 3)[sel] = colour[build] * shade
    lab.reshape(-1)[sel] = BUILDING
    dep.reshape(-1)[sel] = ti[build]
    best_t.reshape(-1)[sel] = ti[build]
    sel = idx[tree]
    rgb.reshape(-1, 3)[sel] = np.array(green, np.float32) * 0.8
    lab.reshape(-1)[sel] = NATURE
    dep.reshape(-1)[sel] = ti[tree]
    best_t.reshape(-1)[sel] = ti[tree]


# surface codes of the ground and sky (index into the palette built per scene)
_SKY, _ROAD, _MARK, _WALK, _JOINT, _CURB, _GRASS, _GRAVEL = range(8)
_CODE_CLASS = np.array([SKY, ROAD, ROAD, SIDEWALK, SIDEWALK, SIDEWALK, NATURE, GROUND], np.uint8)


def render_background(rng: np.random.Generator, cam: Camera, st: Street, overcast: bool
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """RGB (float32, 0..255), group13 labels and camera depth of the empty street."""
    H, W = cam.height_px, cam.width_px
    dx, down, fwd = cam.rays()
    horizon = cam.cy - cam.f * np.tan(cam.pitch)
    r0 = int(np.clip(np.floor(horizon) + 1, 0, H))
    while r0 < H and down[r0, 0] <= 1e-4:
        r0 += 1
    # sky: a vertical gradient with soft clouds
    rows = np.clip((np.arange(H, dtype=np.float32) - horizon) / max(H, 1), -1, 0)[:, None, None]
    if overcast:
        top, hor = np.array([175, 178, 185], np.float32), np.array([215, 215, 218], np.float32)
    else:
        top, hor = np.array([70, 130, 205], np.float32), np.array([185, 210, 235], np.float32)
    sky = hor + (hor - top) * rows * 1.6
    clouds = np.clip(_noise(rng, (H, W), max(8, W // 10)), 0, 1)[..., None]
    rgb = sky + clouds * (np.array([235, 235, 238], np.float32) - sky) * \
        np.float32(0.3 if overcast else 0.6)
    lab = np.full((H, W), SKY, np.uint8)
    dep = np.full((H, W), np.nan, np.float32)
    best_t = np.full((H, W), np.inf, np.float32)
    # ground: surface codes on the rows below the horizon
    if r0 < H:
        t = (cam.h / down[r0:]).astype(np.float32)
        xg = t * dx[r0:]
        zg = np.broadcast_to(t * fwd[r0:], xg.shape)
        code = np.full(xg.shape, _ROAD, np.uint8)
        l_road, r_road = st.road
        for i, side in enumerate((-1, 1)):
            off = (xg - st.road[i]) * side                # metres beyond the road edge
            sw, vg = st.sidewalk[i], st.verge[i]
            walk = (off > 0) & (off <= sw)
            joints = walk & (((np.abs(xg) * 3.3) % 1 < 0.08) | ((zg * 3.3) % 1 < 0.08))
            code[walk] = _WALK
            code[joints] = _JOINT
            if sw > 0:
                code[(off > 0) & (off <= min(0.18, sw))] = _CURB
            verge = (off > sw) & ((off <= sw + vg) | (st.facade[i] is None))
            code[verge] = _GRASS if st.verge_kind[i] == "grass" else _GRAVEL
        road = code == _ROAD
        mark = (np.abs(xg - (l_road + 0.3)) < 0.08) | (np.abs(xg - (r_road - 0.3)) < 0.08)
        for k in range(1, st.lanes):
            mark |= (np.abs(xg - (l_road + k * st.lane_w)) < 0.07) & ((zg % 9.0) < 3.0)
        if st.crosswalk is not None:
            z0, z1 = st.crosswalk
            mark |= (zg >= z0) & (zg <= z1) & (((xg - l_road) % 1.0) < 0.5)
        code[road & mark] = _MARK
        c = st.colours
        pal = np.array([(0, 0, 0), c["asphalt"], c["marking"], c["paver"],
                        tuple(0.85 * v for v in c["paver"]), c["curb"], c["grass"], c["gravel"]],
                       np.float32)
        tex = _noise(rng, xg.shape, 3) * 0.06 + _noise(rng, xg.shape, 25) * 0.06
        grass = code == _GRASS
        tex = np.where(grass, tex + 0.25 * _noise(rng, xg.shape, 4), tex)
        rgb[r0:] = pal[code] * (1 + tex)[..., None]
        lab[r0:] = _CODE_CLASS[code]
        dep[r0:] = t
        best_t[r0:] = t
    # backdrop: distant trees and roofs along the horizon (rows near it only)
    band = slice(max(0, int(horizon - 0.25 * H)), min(H, r0 + 2))
    tb = FAR_Z / np.maximum(fwd[band], 1e-3)
    yb = cam.h - tb * down[band]
    xb = tb * dx[band]
    prof = 6 + 10 * np.clip(_noise(rng, (1, W), max(4, W // 16))[0] * 0.5 + 0.5, 0, 1)
    backdrop = (yb < prof[None, :]) & (tb < best_t[band])
    treeish = (np.sin(xb / 17.0) + _noise(rng, (1, W), 30)[0][None, :]) > -0.2
    green = (int(rng.integers(40, 80)), int(rng.integers(80, 120)), int(rng.integers(40, 70)))
    sub_rgb, sub_lab = rgb[band], lab[band]
    sub_rgb[backdrop & treeish] = np.array(green, np.float32) * 0.9
    sub_lab[backdrop & treeish] = NATURE
    sub_rgb[backdrop & ~treeish] = np.array([150, 140, 135], np.float32)
    sub_lab[backdrop & ~treeish] = BUILDING
    tbb = np.broadcast_to(tb, backdrop.shape)
    dep[band][backdrop] = tbb[backdrop]
    best_t[band][backdrop] = tbb[backdrop]
    # façades (after the ground: they hide what lies behind them)
    down_f = np.broadcast_to(down, (H, W))
    fwd_f = np.broadcast_to(fwd, (H, W))
    for i in range(2):
        if st.facade[i] is not None:
            _facade(cam, st.facade[i], st.blocks[i], dx, down_f, fwd_f, best_t, rgb, lab, dep,
                    float(rng.uniform(4, 9)), green)
    return rgb, lab, dep
