"""Where the cars, people, signs, signals, trees and lamps of a scene stand."""

from __future__ import annotations

import numpy as np

from pslc.scenes.generator.config import GeneratorConfig
from pslc.scenes.generator.layout import Street, Thing

SIGN_TYPES = ("give_way", "stop", "prohibitory", "no_entry", "mandatory", "info", "priority",
              "direction", "warning", "crossing")
"""German sign families: red/white (give way, stop, prohibitory, no entry, warning),
blue/white (mandatory, info, pedestrian crossing), yellow (priority road, direction)."""
CAR_COLOURS = ((235, 235, 235), (25, 25, 28), (120, 122, 125), (175, 178, 182), (150, 20, 25),
               (30, 50, 120), (60, 70, 60), (200, 190, 160), (90, 20, 20))


def _count(rng, r) -> int:
    return int(rng.integers(r[0], r[1] + 1))


def _ped(rng: np.random.Generator, x: float, z: float, where: str) -> Thing:
    child = rng.random() < 0.12
    shirt = tuple(int(v) for v in rng.integers(0, 256, 3))
    if rng.random() < 0.35:
        shirt = tuple(int(v) for v in (rng.integers(15, 70, 3)))
    trousers = [(30, 35, 60), (25, 25, 28), (80, 75, 70), (50, 60, 90), (120, 100, 80)]
    skin = [(235, 200, 170), (200, 150, 115), (140, 95, 65), (90, 60, 45)]
    return Thing("ped", x, z, {
        "height": float(rng.uniform(1.05, 1.4) if child else rng.uniform(1.55, 1.95)),
        "shirt": shirt, "trousers": trousers[int(rng.integers(len(trousers)))],
        "skin": skin[int(rng.integers(len(skin)))], "hair": tuple(int(v) for v in rng.integers(10, 90, 3)),
        "stride": float(rng.uniform(-0.18, 0.18)), "bag": bool(rng.random() < 0.3),
        "where": where})


def _parked(rng, st: Street, cfg: GeneratorConfig) -> list[Thing]:
    out = []
    n = _count(rng, cfg.parked_cars)
    for _ in range(n):
        side = 1 if rng.random() < 0.65 else -1
        x = st.road[1] - 1.1 if side > 0 else st.road[0] + 1.1
        z = float(rng.uniform(cfg.min_z_m + 2, 55))
        out.append(Thing("car", x, z, {"colour": CAR_COLOURS[int(rng.integers(len(CAR_COLOURS)))],
                                       "length": float(rng.uniform(3.9, 4.8)),
                                       "width": float(rng.uniform(1.7, 1.9)),
                                       "hgt": float(rng.uniform(1.4, 1.6)), "parked": True}))
    return out


def _moving(rng, st: Street, cfg: GeneratorConfig) -> list[Thing]:
    out = []
    for _ in range(_count(rng, cfg.moving_cars)):
        lane = int(rng.integers(0, st.lanes))
        x = st.road[0] + (lane + 0.5) * st.lane_w + float(rng.normal(0, 0.2))
        z = float(rng.uniform(9, 70))
        out.append(Thing("car", x, z, {"colour": CAR_COLOURS[int(rng.integers(len(CAR_COLOURS)))],
                                       "length": float(rng.uniform(3.9, 4.9)),
                                       "width": float(rng.uniform(1.7, 1.95)),
                                       "hgt": float(rng.uniform(1.4, 1.7)), "parked": False}))
    return out


def _people(rng, st: Street, cfg: GeneratorConfig, parked: list[Thing]) -> list[Thing]:
    out = []
    places = list(cfg.ped_place)
    probs = np.array([cfg.ped_place[p] for p in places])
    n = _count(rng, cfg.pedestrians)
    anchor = None
    for _ in range(n):
        where = places[int(rng.choice(len(places), p=probs))]
        side = 1 if rng.random() < 0.6 else -1
        z = float(rng.uniform(cfg.min_z_m + 1, 45))
        if where == "crosswalk" and st.crosswalk is not None:
            x = float(rng.uniform(st.road[0] + 0.5, st.road[1] - 0.5))
            z = float(rng.uniform(*st.crosswalk))
        elif where == "ground" and "gravel" in st.verge_kind:
            i = st.verge_kind.index("gravel")
            if st.verge[i] < 0.8:
                x = st.walk_x(-1 if i == 0 else 1, float(rng.random()))
                where = "sidewalk"
            else:
                x = st.verge_x(-1 if i == 0 else 1, float(rng.random()))
        elif where == "road":
            x = float(rng.uniform(st.road[0] + 0.4, st.road[1] - 0.4))
        elif where == "behind_car" and parked:
            car = parked[int(rng.integers(len(parked)))]
            s = st.walk_side(1 if car.x > 0 else -1)
            x = st.walk_x(s, float(rng.uniform(0.0, 0.4)))
            z = car.z + float(rng.uniform(0.5, car.params["length"] - 0.3))
        else:
            where = "sidewalk"
            side = st.walk_side(side)
            x = st.walk_x(side, float(rng.random()))
            if anchor is not None and anchor.params["where"] == "sidewalk" and rng.random() < 0.35:
                side = 1 if anchor.x > 0 else -1
                x = st.clamp_walk(side, anchor.x + float(rng.normal(0, 0.4)))
                z = anchor.z + float(rng.normal(0, 1.0))
        t = _ped(rng, x, max(z, cfg.min_z_m), where)
        out.append(t)
        anchor = t
    return out


def _sign(rng, x: float, z: float) -> Thing:
    kind = SIGN_TYPES[int(rng.integers(len(SIGN_TYPES)))]
    size = float(rng.uniform(0.55, 0.9))
    return Thing("sign", x, z, {"type": kind, "size": size, "bottom": float(rng.uniform(1.9, 2.7)),
                                "second": bool(rng.random() < 0.2),
                                "second_type": SIGN_TYPES[int(rng.integers(len(SIGN_TYPES)))]})


def _signal(rng, x: float, z: float, mast: bool = False, ped: bool = False) -> Thing:
    return Thing("signal", x, z, {"lit": int(rng.integers(0, 3)), "ped": ped,
                                  "bottom": float(rng.uniform(4.6, 5.4) if mast else rng.uniform(2.0, 2.6)),
                                  "mast": mast, "frame": bool(rng.random() < 0.4),
                                  "backplate": bool(rng.random() < 0.3)})


def place_things(rng: np.random.Generator, st: Street, cfg: GeneratorConfig) -> list[Thing]:
    """Every object of the scene, near to far order not yet applied."""
    parked = _parked(rng, st, cfg)
    things = parked + _moving(rng, st, cfg) + _people(rng, st, cfg, parked)
    for _ in range(_count(rng, cfg.signs)):
        side = 1 if rng.random() < 0.7 else -1
        things.append(_sign(rng, st.road[1 if side > 0 else 0] + side * 0.45,
                            float(rng.uniform(cfg.min_z_m + 2, 60))))
    if st.crosswalk is not None and rng.random() < cfg.signals_at_crosswalk_prob:
        z = st.crosswalk[0] - 0.5
        things.append(_signal(rng, st.road[1] + 0.5, z))
        things.append(_signal(rng, st.road[0] - 0.5, z))
        things.append(_signal(rng, st.road[1] + 0.6, z + 0.3, ped=True))
        if rng.random() < 0.5:
            things.append(_signal(rng, st.road[1] + 0.5, z - 0.2, mast=True))
        for _ in range(int(rng.integers(0, 3))):       # people waiting at the crossing
            x = st.walk_x(st.walk_side(1 if rng.random() < 0.6 else -1), float(rng.uniform(0, 0.5)))
            things.append(_ped(rng, x, z + float(rng.normal(0, 0.8)), "sidewalk"))
    for _ in range(_count(rng, cfg.extra_signals)):
        side = 1 if rng.random() < 0.6 else -1
        things.append(_signal(rng, st.road[1 if side > 0 else 0] + side * 0.5,
                              float(rng.uniform(25, 70)), mast=rng.random() < 0.4))
    for _ in range(_count(rng, cfg.trees)):
        side = 1 if rng.random() < 0.5 else -1
        i = 0 if side < 0 else 1
        x = st.verge_x(side, float(rng.random())) if st.verge[i] > 1.2 else \
            st.road[i] + side * max(st.sidewalk[i] - 0.4, 0.6)
        things.append(Thing("tree", x, float(rng.uniform(cfg.min_z_m + 2, cfg.max_z_m)),
                            {"height": float(rng.uniform(4, 11)), "crown": float(rng.uniform(1.5, 3.2)),
                             "green": (int(rng.integers(40, 90)), int(rng.integers(80, 140)),
                                       int(rng.integers(30, 70)))}))
    for _ in range(_count(rng, cfg.lamps)):
        side = 1 if rng.random() < 0.5 else -1
        things.append(Thing("lamp", st.road[1 if side > 0 else 0] + side * 0.5,
                            float(rng.uniform(cfg.min_z_m + 3, 80)),
                            {"height": float(rng.uniform(6, 9))}))
    return [t for t in things if cfg.min_z_m <= t.z <= cfg.max_z_m]
