"""The camera and the street layout of a generated scene (geometry only, no pixels).

World frame: X to the right, Y up, Z forward, metres; the ground is Y = 0 and
the camera sits at (0, h, 0), pitched down by ``pitch``. The camera is in the
right-hand lane (traffic drives on the right).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from pslc.scenes.generator.config import GeneratorConfig


@dataclass
class Camera:
    """A pinhole camera over flat ground (OpenCV convention: pixel i's centre is at i)."""

    height_px: int
    width_px: int
    f: float
    cx: float
    cy: float
    h: float
    pitch: float

    def project(self, x, y, z):
        """World points -> (u, v, camera depth); arrays broadcast."""
        c, s = np.cos(self.pitch), np.sin(self.pitch)
        yd = self.h - np.asarray(y, np.float64)
        z = np.asarray(z, np.float64)
        ycam = yd * c - z * s
        zcam = yd * s + z * c
        zc = np.maximum(zcam, 1e-3)
        return self.cx + self.f * np.asarray(x, np.float64) / zc, self.cy + self.f * ycam / zc, zcam

    def rays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per-pixel ray components (right, down, forward) per unit camera depth."""
        u = (np.arange(self.width_px, dtype=np.float32) - self.cx) / self.f
        v = (np.arange(self.height_px, dtype=np.float32) - self.cy) / self.f
        c, s = np.float32(np.cos(self.pitch)), np.float32(np.sin(self.pitch))
        down = (v * c + s)[:, None]
        fwd = (-v * s + c)[:, None]
        return np.broadcast_to(u[None, :], (self.height_px, self.width_px)), down, fwd


@dataclass
class Block:
    """A building along one side: Z span, height, colours and window grid."""

    z0: float
    z1: float
    height: float
    colour: tuple[int, int, int]
    window: tuple[int, int, int]
    floor_m: float
    bay_m: float


@dataclass
class Street:
    """The ground layout and the building rows."""

    road: tuple[float, float]
    lane_w: float
    lanes: int
    sidewalk: tuple[float, float]          # widths left, right (0 = none)
    verge: tuple[float, float]             # widths left, right
    verge_kind: tuple[str, str]            # "grass" | "gravel"
    facade: tuple[float | None, float | None]
    blocks: tuple[list[Block], list[Block]]
    crosswalk: tuple[float, float] | None
    colours: dict[str, tuple[int, int, int]] = field(default_factory=dict)

    def walk_side(self, side: int) -> int:
        """``side`` if it has a sidewalk, else the other side if that has one."""
        i = 0 if side < 0 else 1
        if self.sidewalk[i] > 0 or self.sidewalk[1 - i] == 0:
            return side
        return -side

    def walk_x(self, side: int, frac: float) -> float:
        """X at fraction ``frac`` across the sidewalk of ``side`` (-1 left, +1 right)."""
        i = 0 if side < 0 else 1
        w = self.sidewalk[i] if self.sidewalk[i] > 0 else self.verge[i]
        edge = self.road[i]
        return edge + side * (0.45 + frac * max(w - 0.8, 0.2))

    def clamp_walk(self, side: int, x: float) -> float:
        """Keep ``x`` on the sidewalk of ``side``."""
        i = 0 if side < 0 else 1
        lo, hi = sorted((self.road[i] + side * 0.4,
                         self.road[i] + side * max(self.sidewalk[i] - 0.3, 0.45)))
        return float(np.clip(x, lo, hi))

    def verge_x(self, side: int, frac: float) -> float:
        i = 0 if side < 0 else 1
        edge = self.road[i] + side * self.sidewalk[i]
        return edge + side * (0.3 + frac * max(self.verge[i] - 0.6, 0.2))


@dataclass
class Thing:
    """One placed object; ``kind`` selects its drawing, ``z`` sorts the painter."""

    kind: str
    x: float
    z: float
    params: dict = field(default_factory=dict)


def _u(rng: np.random.Generator, r) -> float:
    return float(rng.uniform(r[0], r[1]))


def _grey(rng, lo, hi) -> tuple[int, int, int]:
    g = int(rng.integers(lo, hi))
    return (g, g, g)


def sample_camera(rng: np.random.Generator, cfg: GeneratorConfig) -> Camera:
    hfov = np.deg2rad(_u(rng, cfg.hfov_deg))
    f = cfg.width / 2 / np.tan(hfov / 2)
    cx = cfg.width / 2 + rng.normal(0, 0.01 * cfg.width)
    cy = cfg.height / 2 + rng.normal(0, 0.02 * cfg.height)
    return Camera(cfg.height, cfg.width, float(f), float(cx), float(cy),
                  _u(rng, cfg.camera_height_m), float(np.deg2rad(_u(rng, cfg.pitch_deg))))


def _blocks(rng: np.random.Generator, cfg: GeneratorConfig) -> list[Block]:
    out, z = [], float(rng.uniform(-5, 10))
    facade_colours = [(200, 190, 170), (170, 160, 150), (220, 215, 205), (150, 120, 100),
                      (190, 170, 140), (120, 120, 125), (210, 200, 180), (175, 95, 80)]
    while z < 220:
        length = float(rng.uniform(10, 45))
        base = facade_colours[int(rng.integers(len(facade_colours)))]
        col = tuple(int(np.clip(c + rng.normal(0, 12), 0, 255)) for c in base)
        win = _grey(rng, 30, 90) if rng.random() < 0.7 else (70, 90, 120)
        out.append(Block(z, z + length, _u(rng, cfg.building_height_m), col, win,
                         float(rng.uniform(2.8, 3.5)), float(rng.uniform(2.0, 3.5))))
        z += length + (float(rng.uniform(2, 14)) if rng.random() < 0.4 else 0.0)
    return out


def sample_street(rng: np.random.Generator, cfg: GeneratorConfig) -> Street:
    lanes = int(rng.integers(cfg.lanes[0], cfg.lanes[1] + 1))
    lw = _u(rng, cfg.lane_width_m)
    right = lw * 0.5 + float(rng.uniform(0, 0.4))          # camera in the right lane
    road = (right - lanes * lw, right)
    sw = [_u(rng, cfg.sidewalk_m) if rng.random() < cfg.sidewalk_prob else 0.0
          for _ in range(2)]
    if max(sw) == 0:                                       # people need somewhere to walk
        sw[1] = _u(rng, cfg.sidewalk_m)
    sw = tuple(sw)
    verge = tuple(_u(rng, cfg.verge_m) for _ in range(2))
    kinds = tuple("gravel" if rng.random() < cfg.gravel_prob else "grass" for _ in range(2))
    facade, blocks = [], []
    for i, side in enumerate((-1, 1)):
        if rng.random() < cfg.building_prob:
            facade.append(road[i] + side * (sw[i] + verge[i] + 0.01))
            blocks.append(_blocks(rng, cfg))
        else:
            facade.append(None)
            blocks.append([])
    cw = None
    if rng.random() < cfg.crosswalk_prob:
        z0 = _u(rng, cfg.crosswalk_z_m)
        cw = (z0, z0 + float(rng.uniform(3.0, 5.0)))
    asphalt = int(rng.integers(70, 125))
    pav = [(150, 150, 150), (165, 140, 130), (180, 170, 150), (135, 135, 140)]
    colours = {
        "asphalt": (asphalt, asphalt, asphalt + int(rng.integers(0, 8))),
        "paver": pav[int(rng.integers(len(pav)))],
        "curb": _grey(rng, 170, 210),
        "grass": (int(rng.integers(60, 110)), int(rng.integers(110, 150)), int(rng.integers(40, 70))),
        "gravel": (int(rng.integers(130, 160)), int(rng.integers(120, 145)), int(rng.integers(100, 125))),
        "marking": _grey(rng, 200, 240),
    }
    return Street(road, lw, lanes, sw, verge, kinds, tuple(facade), tuple(blocks), cw, colours)
