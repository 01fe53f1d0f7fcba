"""Synthetic object databases for the paper's schema (no images needed).

Each image holds ``n_objects`` objects of class ``ped`` (half), ``tr_sign`` or
``tr_signal``; observations are drawn so that they carry signal about the class,
as the paper's features do: pedestrians stand on sidewalk, road or ground and
walk in groups; signs are elevated, have background behind them and strong
colour schemes (white+blue, yellow, red+white); signals are elevated, dark,
and often stand near pedestrians (at crossings). A fraction of objects gets
random observations. Deterministic for a seed (numpy's PCG64).

Writes the directory layout ``pslc infer`` reads (``<pred>_obs.tsv``,
``istype_targets.tsv``, ``istype_truth.tsv``), with zero-padded ids so that
``%`` (string order) is numeric order.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

CLASSES = ("ped", "tr_sign", "tr_signal")
REGIONS = ("r", "pw", "gr")
COLOURS = ("white", "blue", "yellow", "red")


@dataclass(frozen=True)
class SyntheticConfig:
    class_probs: tuple[float, float, float] = (0.5, 0.25, 0.25)
    noise: float = 0.1  # fraction of objects with random observations
    close: float = 0.3  # objects closer than this (scene units) get a DISTANCE row
    scale: float = 0.15  # distance kernel scale: closeness = exp(-d / scale)


def _clip(x):
    return np.clip(x, 0.0, 1.0)


def generate(n_images: int, n_objects: int, seed: int = 0, config: SyntheticConfig | None = None) -> dict:
    """Rows per file name (``"distance_obs"`` -> list of tuples), plus ``"classes"``."""
    cfg = config or SyntheticConfig()
    rng = np.random.default_rng(seed)
    width = max(2, len(str(n_objects - 1)))
    iw = max(4, len(str(n_images - 1)))
    rows: dict[str, list] = {k: [] for k in ("intersectionunder_obs", "intersectionbehind_obs", "distance_obs",
                                             "hascolor_obs", "istype_targets", "istype_truth")}
    classes = []
    for i in range(n_images):
        img = f"img{i:0{iw}d}"
        cls = rng.choice(3, size=n_objects, p=cfg.class_probs)
        noisy = rng.random(n_objects) < cfg.noise
        # positions: pedestrians in a few groups, signals near a group half of the time
        groups = rng.random((2, 2))
        pos = rng.random((n_objects, 2))
        ped = cls == 0
        pos[ped] = groups[rng.integers(0, 2, ped.sum())] + rng.normal(0, 0.06, (ped.sum(), 2))
        near = (cls == 2) & (rng.random(n_objects) < 0.5)
        pos[near] = groups[rng.integers(0, 2, near.sum())] + rng.normal(0, 0.08, (near.sum(), 2))
        oid = [f"o{k:0{width}d}" for k in range(n_objects)]
        for k in range(n_objects):
            c = int(cls[k])
            classes.append(c)
            if noisy[k]:
                under = rng.random(3) * 0.6
                behind = rng.random()
                colour = rng.random(4) * 0.5
            elif c == 0:
                under = np.zeros(3)
                under[rng.choice(3, p=(0.25, 0.55, 0.2))] = rng.uniform(0.5, 1.0)
                behind = rng.uniform(0.0, 0.35)
                colour = rng.uniform(0.0, 0.3, 4)
            else:
                under = rng.uniform(0.0, 0.15, 3)
                behind = rng.uniform(0.55, 1.0)
                if c == 1:
                    scheme = rng.integers(0, 3)
                    colour = rng.uniform(0.0, 0.15, 4)
                    if scheme == 0:
                        colour[[0, 1]] = rng.uniform(0.5, 1.0, 2)
                    elif scheme == 1:
                        colour[2] = rng.uniform(0.5, 1.0)
                    else:
                        colour[[0, 3]] = rng.uniform(0.5, 1.0, 2)
                else:
                    colour = rng.uniform(0.0, 0.25, 4)
                    colour[[2, 3]] = rng.uniform(0.1, 0.45, 2)
            for r, v in zip(REGIONS, _clip(under)):
                rows["intersectionunder_obs"].append((oid[k], r, img, round(float(v), 4)))
            rows["intersectionbehind_obs"].append((oid[k], "bckgr", img, round(float(_clip(behind)), 4)))
            for col, v in zip(COLOURS, _clip(colour)):
                rows["hascolor_obs"].append((oid[k], col, img, round(float(v), 4)))
            for j, name in enumerate(CLASSES):
                rows["istype_targets"].append((oid[k], name, img))
                rows["istype_truth"].append((oid[k], name, img, 1.0 if j == c else 0.0))
        d = np.sqrt(((pos[:, None, :] - pos[None, :, :]) ** 2).sum(-1))
        a, b = np.nonzero((d < cfg.close) & ~np.eye(n_objects, dtype=bool))
        for x, y in zip(a, b):
            rows["distance_obs"].append((oid[x], oid[y], img, round(float(np.exp(-d[x, y] / cfg.scale)), 4)))
    rows["classes"] = classes
    return rows


def write(rows: dict, out: Path) -> Path:
    """Write the rows of :func:`generate` as a PSL data directory."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    for name, data in rows.items():
        if name == "classes":
            continue
        lines = ["\t".join(f"{v:.4f}" if isinstance(v, float) else str(v) for v in r) for r in data]
        (out / f"{name}.tsv").write_text("\n".join(lines) + ("\n" if lines else ""), encoding="utf-8")
    return out


def generate_paper_data(out: Path, n_images: int, n_objects: int, seed: int = 0,
                        config: SyntheticConfig | None = None) -> Path:
    """Generate and write a paper-schema data directory; returns ``out``."""
    return write(generate(n_images, n_objects, seed, config), out)


PREDICATES = {"intersectionunder_obs": "INTERSECTIONUNDER", "intersectionbehind_obs": "INTERSECTIONBEHIND",
              "hascolor_obs": "HASCOLOR", "distance_obs": "DISTANCE"}


def paper_database(n_images: int, n_objects: int, seed: int = 0, *, prior: float | None = None,
                   truth: bool = False, config: SyntheticConfig | None = None):
    """The rows of :func:`generate` as an :class:`~pslc.data.database.ObjectDatabase`
    (ISTYPE targets). With ``prior=q`` it also observes ``PRIOR(o, c, img)``, a simulated
    network score: ``(1 - q)·truth + q·u`` with ``u`` uniform on [0, 1] (seeded), rounded to 4 digits."""
    from pslc.data.database import ObjectDatabase

    rows = generate(n_images, n_objects, seed, config)
    db = ObjectDatabase()
    for stem, pred in PREDICATES.items():
        db.add_observations(pred, [r[:3] for r in rows[stem]], [r[3] for r in rows[stem]], arity=3)
    db.add_targets("ISTYPE", rows["istype_targets"], arity=3)
    y = np.array([r[3] for r in rows["istype_truth"]])
    if truth:
        db.add_truth("ISTYPE", rows["istype_targets"], y, arity=3)
    if prior is not None:
        u = np.random.default_rng([seed, 1]).random(len(y))
        db.add_observations("PRIOR", rows["istype_targets"], np.round((1 - prior) * y + prior * u, 4), arity=3)
    return db
