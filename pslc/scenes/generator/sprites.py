"""Drawing the scene's objects: world polygons projected and filled far to near.

Each polygon is filled into the RGB image, the label image, the depth map and
the instance map at once (OpenCV ``fillPoly`` with 1/16-pixel precision), so
nearer objects occlude farther ones exactly as in the labels.
"""

from __future__ import annotations

import numpy as np

from pslc.scenes.classes import CAR, NATURE, PEDESTRIAN, POLE, TRAFFIC_SIGN, TRAFFIC_SIGNAL
from pslc.scenes.generator.layout import Camera, Thing

RED, WHITE, BLUE, YELLOW, BLACK = (200, 30, 35), (238, 238, 235), (25, 75, 170), (245, 190, 20), (25, 25, 25)
POLE_GREY = (150, 152, 155)


class Canvas:
    """The four images being painted, and the camera that projects onto them."""

    def __init__(self, cam: Camera, rgb: np.ndarray, lab: np.ndarray, dep: np.ndarray):
        self.cam, self.rgb, self.lab, self.dep = cam, rgb, lab, dep
        self.inst = np.zeros(lab.shape, np.uint16)

    def poly(self, pts: np.ndarray, colour, cls: int, inst: int = 0) -> None:
        """Fill a world polygon ``pts`` (N, 3)."""
        import cv2

        u, v, z = self.cam.project(pts[:, 0], pts[:, 1], pts[:, 2])
        if (z <= 0.5).any():
            return
        H, W = self.lab.shape
        if u.max() < -1 or u.min() > W or v.max() < -1 or v.min() > H:
            return
        p = [np.round(np.stack([u, v], axis=1) * 16).astype(np.int32)]
        cv2.fillPoly(self.rgb, p, tuple(float(c) for c in colour), cv2.LINE_8, 4)
        cv2.fillPoly(self.lab, p, int(cls), cv2.LINE_8, 4)
        cv2.fillPoly(self.dep, p, float(z.mean()), cv2.LINE_8, 4)
        cv2.fillPoly(self.inst, p, int(inst), cv2.LINE_8, 4)

    def bill(self, x: float, z: float, pts2: np.ndarray, colour, cls: int, inst: int = 0) -> None:
        """Fill a polygon on the upright plane through ``(x, z)`` facing the camera."""
        pts2 = np.asarray(pts2, np.float64)
        pts = np.stack([x + pts2[:, 0], pts2[:, 1], np.full(len(pts2), z)], axis=1)
        self.poly(pts, colour, cls, inst)


def rect(x0, y0, x1, y1) -> np.ndarray:
    return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], np.float64)


def ngon(cx, cy, r, n=20, rot=0.0, sy=1.0) -> np.ndarray:
    a = rot + np.arange(n) * 2 * np.pi / n
    return np.stack([cx + r * np.cos(a), cy + sy * r * np.sin(a)], axis=1)


def draw_ped(cv: Canvas, t: Thing, inst: int) -> None:
    p, H, x, z = t.params, t.params["height"], t.x, t.z
    st = p["stride"] * H
    lw = 0.075 * H
    for side, s in ((-1, st), (1, -st)):
        hx, fx = x + side * 0.055 * H, x + side * 0.055 * H + 0.5 * s
        cv.bill(0, z, [[hx - lw / 2, 0.5 * H], [hx + lw / 2, 0.5 * H], [fx + lw / 2, 0.04 * H],
                       [fx - lw / 2, 0.04 * H]], p["trousers"], PEDESTRIAN, inst)
        cv.bill(0, z, rect(fx - lw * 0.6, 0, fx + lw * 0.7, 0.045 * H), BLACK, PEDESTRIAN, inst)
    cv.bill(0, z, [[x - 0.13 * H, 0.49 * H], [x + 0.13 * H, 0.49 * H], [x + 0.15 * H, 0.81 * H],
                   [x - 0.15 * H, 0.81 * H]], p["shirt"], PEDESTRIAN, inst)
    for side in (-1, 1):
        sw = -side * st * 0.4
        ax = x + side * 0.16 * H
        cv.bill(0, z, [[ax - 0.035 * H, 0.8 * H], [ax + 0.035 * H, 0.8 * H],
                       [ax + 0.03 * H + sw, 0.47 * H], [ax - 0.03 * H + sw, 0.47 * H]],
                p["shirt"], PEDESTRIAN, inst)
        cv.bill(0, z, ngon(ax + sw, 0.45 * H, 0.03 * H, 8), p["skin"], PEDESTRIAN, inst)
    cv.bill(0, z, rect(x - 0.03 * H, 0.8 * H, x + 0.03 * H, 0.86 * H), p["skin"], PEDESTRIAN, inst)
    cv.bill(0, z, ngon(x, 0.91 * H, 0.062 * H, 14), p["skin"], PEDESTRIAN, inst)
    cv.bill(0, z, ngon(x, 0.935 * H, 0.064 * H, 14, sy=0.6), p["hair"], PEDESTRIAN, inst)
    if p["bag"]:
        cv.bill(0, z, rect(x + 0.14 * H, 0.5 * H, x + 0.24 * H, 0.63 * H), BLACK, PEDESTRIAN, inst)


def _face(cv: Canvas, kind: str, x: float, yc: float, z: float, s: float, inst: int) -> None:
    C = TRAFFIC_SIGN
    h = s / 2
    if kind in ("give_way", "warning"):
        sgn = -1 if kind == "give_way" else 1
        tri = np.array([[-h, -sgn * 0.43 * s], [h, -sgn * 0.43 * s], [0, sgn * 0.43 * s]])
        cv.bill(x, z, tri + [0, yc], RED, C, inst)
        cv.bill(x, z, tri * 0.66 + [0, yc - sgn * 0.05 * s], WHITE, C, inst)
        if kind == "warning":
            cv.bill(x, z, rect(-0.03 * s, yc - 0.1 * s, 0.03 * s, yc + 0.08 * s), BLACK, C, inst)
    elif kind == "stop":
        cv.bill(x, z, ngon(0, yc, h, 8, np.pi / 8), RED, C, inst)
        cv.bill(x, z, rect(-0.3 * s, yc - 0.06 * s, 0.3 * s, yc + 0.06 * s), WHITE, C, inst)
    elif kind in ("prohibitory", "no_entry"):
        cv.bill(x, z, ngon(0, yc, h, 22), RED, C, inst)
        if kind == "prohibitory":
            cv.bill(x, z, ngon(0, yc, 0.78 * h, 22), WHITE, C, inst)
            for dx in (-0.12, 0.12):
                cv.bill(x, z, ngon(dx * s, yc, 0.1 * s, 10, sy=1.6), BLACK, C, inst)
        else:
            cv.bill(x, z, rect(-0.34 * s, yc - 0.09 * s, 0.34 * s, yc + 0.09 * s), WHITE, C, inst)
    elif kind == "mandatory":
        cv.bill(x, z, ngon(0, yc, h, 22), BLUE, C, inst)
        arrow = np.array([[-0.07, -0.3], [0.07, -0.3], [0.07, 0.05], [0.2, 0.05], [0, 0.32],
                          [-0.2, 0.05], [-0.07, 0.05]]) * s
        cv.bill(x, z, arrow + [0, yc], WHITE, C, inst)
    elif kind in ("info", "crossing"):
        cv.bill(x, z, rect(-h, yc - h, h, yc + h), BLUE, C, inst)
        if kind == "crossing":
            cv.bill(x, z, np.array([[-0.38, -0.3], [0.38, -0.3], [0, 0.38]]) * s + [0, yc],
                    WHITE, C, inst)
            cv.bill(x, z, rect(-0.04 * s, yc - 0.2 * s, 0.04 * s, yc + 0.05 * s), BLACK, C, inst)
        else:
            cv.bill(x, z, rect(-0.3 * s, yc - 0.3 * s, 0.3 * s, yc + 0.3 * s), WHITE, C, inst)
            cv.bill(x, z, rect(-0.1 * s, yc - 0.2 * s, 0.1 * s, yc + 0.2 * s), BLUE, C, inst)
    elif kind == "priority":
        cv.bill(x, z, ngon(0, yc, h, 4), WHITE, C, inst)
        cv.bill(x, z, ngon(0, yc, 0.7 * h, 4), YELLOW, C, inst)
    else:                                                 # direction sign
        cv.bill(x, z, rect(-0.7 * s, yc - 0.27 * s, 0.7 * s, yc + 0.27 * s), YELLOW, C, inst)
        for k in (-0.1, 0.1):
            cv.bill(x, z, rect(-0.5 * s, yc + k * s - 0.03 * s, 0.45 * s, yc + k * s + 0.03 * s),
                    BLACK, C, inst)


def draw_sign(cv: Canvas, t: Thing, inst: int) -> None:
    p = t.params
    s, bottom = p["size"], p["bottom"]
    cv.bill(t.x, t.z, rect(-0.035, 0, 0.035, bottom + s), POLE_GREY, POLE)
    _face(cv, p["type"], t.x, bottom + s / 2, t.z - 0.04, s, inst)
    if p["second"]:
        s2 = s * 0.8
        _face(cv, p["second_type"], t.x, bottom - 0.08 - s2 / 2, t.z - 0.04, s2, inst)


def draw_signal(cv: Canvas, t: Thing, inst: int) -> None:
    p = t.params
    ped = p["ped"]
    w, hh = (0.3, 0.62) if ped else (0.32, 0.95)
    bottom = p["bottom"]
    x = t.x
    if p["mast"]:
        side = 1 if t.x > 0 else -1
        cv.bill(t.x, t.z + 0.05, rect(-0.08, 0, 0.08, bottom + hh + 0.5), POLE_GREY, POLE)
        x = t.x - side * 3.0
        cv.bill(0, t.z + 0.05, rect(min(x, t.x), bottom + hh + 0.3, max(x, t.x), bottom + hh + 0.42),
                POLE_GREY, POLE)
    else:
        cv.bill(t.x, t.z + 0.05, rect(-0.05, 0, 0.05, bottom + 0.05), POLE_GREY, POLE)
    if p["backplate"]:
        cv.bill(x, t.z, rect(-w * 0.85, bottom - 0.12, w * 0.85, bottom + hh + 0.12),
                WHITE if p["frame"] else BLACK, TRAFFIC_SIGNAL, inst)
        cv.bill(x, t.z, rect(-w * 0.75, bottom - 0.06, w * 0.75, bottom + hh + 0.06), BLACK,
                TRAFFIC_SIGNAL, inst)
    elif p["frame"]:
        cv.bill(x, t.z, rect(-w / 2 - 0.03, bottom - 0.03, w / 2 + 0.03, bottom + hh + 0.03),
                (150, 150, 150), TRAFFIC_SIGNAL, inst)
    cv.bill(x, t.z - 0.01, rect(-w / 2, bottom, w / 2, bottom + hh), (32, 33, 35), TRAFFIC_SIGNAL,
            inst)
    lit_colours = ((255, 45, 30), (255, 185, 0), (40, 235, 120))
    lamps = (0, 2) if ped else (0, 1, 2)                 # red/green or red/yellow/green
    lit = (0 if p["lit"] < 2 else 1) if ped else p["lit"]
    for k, c in enumerate(lamps):
        ly = bottom + hh - (k + 0.5) * hh / len(lamps)
        colour = lit_colours[c] if k == lit else (48, 48, 50)
        cv.bill(x, t.z - 0.02, ngon(0, ly, 0.1 if ped else 0.11, 14), colour, TRAFFIC_SIGNAL, inst)


def draw_tree(cv: Canvas, t: Thing, rng: np.random.Generator) -> None:
    p = t.params
    H, r = p["height"], p["crown"]
    cv.bill(t.x, t.z, rect(-0.14, 0, 0.14, 0.55 * H), (85, 62, 45), NATURE)
    g = np.array(p["green"], np.float64)
    for _ in range(int(rng.integers(4, 8))):
        cx, cy = rng.normal(0, 0.35 * r), 0.55 * H + r * 0.8 + rng.normal(0, 0.3 * r)
        col = np.clip(g * rng.uniform(0.8, 1.2), 0, 255)
        cv.bill(t.x, t.z, ngon(cx, cy, r * rng.uniform(0.55, 0.9), 16, sy=rng.uniform(0.8, 1.1)),
                col, NATURE)


def draw_lamp(cv: Canvas, t: Thing) -> None:
    H = t.params["height"]
    side = 1 if t.x > 0 else -1
    cv.bill(t.x, t.z, rect(-0.06, 0, 0.06, H), POLE_GREY, POLE)
    cv.bill(t.x, t.z, rect(min(0, -side * 1.5), H - 0.1, max(0, -side * 1.5), H), POLE_GREY, POLE)
    cv.bill(t.x - side * 1.5, t.z, rect(-0.25, H - 0.25, 0.25, H), (90, 90, 95), POLE)


def draw_car(cv: Canvas, t: Thing) -> None:
    p = t.params
    W, L, Hc = p["width"], p["length"], p["hgt"]
    col = np.array(p["colour"], np.float64)
    glass = (38, 44, 55)
    x, z = t.x, t.z
    xs = x - W / 2 if x > 0 else x + W / 2                 # the side facing the camera axis
    if abs(x) > W / 2:
        side = lambda y0, y1, z0, z1: np.array([[xs, y0, z0], [xs, y0, z1], [xs, y1, z1], [xs, y1, z0]])
        cv.poly(side(0.25, 0.95, z, z + L), col * 0.85, CAR)
        cv.poly(np.array([[xs, 0.95, z + 0.7], [xs, 0.95, z + L - 0.8], [xs, Hc, z + L - 1.3],
                          [xs, Hc, z + 1.3]]), col * 0.8, CAR)
        cv.poly(np.array([[xs, 1.0, z + 0.85], [xs, 1.0, z + L - 0.95], [xs, Hc - 0.06, z + L - 1.35],
                          [xs, Hc - 0.06, z + 1.35]]), glass, CAR)
        for wz in (z + 0.8, z + L - 0.8):
            a = np.linspace(0, 2 * np.pi, 12, endpoint=False)
            cv.poly(np.stack([np.full(12, xs), 0.32 + 0.32 * np.sin(a), wz + 0.32 * np.cos(a)], 1),
                    (22, 22, 24), CAR)
    cv.bill(x, z, rect(-W / 2, 0.25, W / 2, 0.95), col, CAR)
    cv.bill(x, z, [[-W / 2, 0.95], [W / 2, 0.95], [0.4 * W, Hc], [-0.4 * W, Hc]], col * 0.95, CAR)
    cv.bill(x, z, [[-0.42 * W, 1.0], [0.42 * W, 1.0], [0.36 * W, Hc - 0.06], [-0.36 * W, Hc - 0.06]],
            glass, CAR)
    for s in (-1, 1):
        cv.bill(x, z, rect(s * 0.46 * W - 0.1, 0.7, s * 0.46 * W + 0.1, 0.85), (180, 20, 20), CAR)
        cv.bill(x, z, rect(s * 0.4 * W - 0.13, 0.0, s * 0.4 * W + 0.13, 0.3), (22, 22, 24), CAR)
    cv.bill(x, z, rect(-0.25, 0.38, 0.25, 0.5), (225, 225, 225), CAR)
