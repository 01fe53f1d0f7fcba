"""The two PSL models (rules alone, rules + network prior), their databases, MAP inference.

Rule files are named ``paper``, ``cleaned`` or ``prior`` (``rules/street/<name>.psl``)
or given as paths. The prior model's ``PRIOR`` predicate is declared here when the
schema found beside the file does not declare it (``rules/street/`` shares one
schema, ``paper.schema.toml``, among its rule files).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

import numpy as np

from pslc.model import ir
from pslc.shipped import rules_root
from pslc.scenes.classes import COLOURS, PSL_CLASSES, REGIONS

PRIOR = "PRIOR"
"""The prior predicate: PRIOR(object, class, image) = the network's score of the class."""




def rule_path(name: str) -> Path:
    """``paper`` / ``cleaned`` / ``prior`` -> rules/street/<name>.psl; anything else is a path."""
    if re.fullmatch(r"[A-Za-z_][\w-]*", name):
        return rules_root() / "street" / f"{name}.psl"
    return Path(name)


def _prior_schema(path: Path):
    """The schema found beside ``path``, with PRIOR declared if it is missing."""
    from pslc.api import resolve_schema
    from pslc.model.schema import PredicateDecl, Schema

    schema, diags = resolve_schema(None, str(path))
    if diags:
        from pslc.errors import ConfigError

        raise ConfigError(diags)
    if schema is not None and schema.get(PRIOR) is not None:
        return schema
    preds = dict(schema.predicates) if schema is not None else {}
    preds[PRIOR] = PredicateDecl(name=PRIOR, args=["object", "class", "image"], open=False,
                                 domains={"class": list(PSL_CLASSES)})
    return Schema(predicates=preds, origin=(schema.origin if schema else None))


def load_model(name: str, prior: bool = False) -> ir.Model:
    """Load a rule file by name or path (the prior model with PRIOR declared)."""
    from pslc.api import load

    path = rule_path(name)
    if prior:
        return load(path, schema=_prior_schema(path))
    return load(path)


def rule_key(model: ir.Model, rule) -> str:
    """A rule's text without its weight and with whitespace normalised (to match the
    same rule across two files)."""
    text = model.rule_text(rule)
    text = re.sub(r"^\s*[-+0-9.eE]+\s*:\s*", "", text)
    return re.sub(r"\s+", " ", text).strip()


def transfer_weights(src: ir.Model, weights: np.ndarray, dst: ir.Model,
                     extra: float) -> np.ndarray:
    """``dst``'s weight vector: each rule that is also in ``src`` gets its weight there;
    the other weighted rules (the prior's) get ``extra``; hard rules NaN."""
    by_key = {rule_key(src, r): float(w) for r, w in zip(src.rules, weights)}
    out = np.empty(len(dst.rules))
    for i, r in enumerate(dst.rules):
        k = rule_key(dst, r)
        if r.weight is None:
            out[i] = np.nan
        elif k in by_key:
            out[i] = by_key[k]
        else:
            out[i] = extra
    return out


# ---------------------------------------------------------------- databases ----
@dataclass
class Rows:
    """Observed atoms, targets and truth of one data set, as string rows + values."""

    under: list[tuple[str, str, str, float]]
    behind: list[tuple[str, str, str, float]]
    colour: list[tuple[str, str, str, float]]
    distance: list[tuple[str, str, str, float]]
    targets: list[tuple[str, str, str]]
    truth: list[tuple[str, str, str, float]]
    prior: list[tuple[str, str, str, float]]

    @classmethod
    def empty(cls) -> Rows:
        return cls([], [], [], [], [], [], [])

    def add_frame(self, image: str, objects, feats, prior: dict | None = None) -> None:
        """Add one frame: ``feats`` a FrameFeatures, ``prior`` object id -> {class: score}."""
        for obj in objects:
            for reg in REGIONS:
                self.under.append((obj.id, reg, image, clip_unit(feats.under[obj.id][reg])))
            self.behind.append((obj.id, "bckgr", image, clip_unit(feats.behind[obj.id]["bckgr"])))
            for col in COLOURS:
                self.colour.append((obj.id, col, image, clip_unit(feats.colour[obj.id][col])))
            for c in PSL_CLASSES:
                self.targets.append((obj.id, c, image))
                self.truth.append((obj.id, c, image, 1.0 if c == obj.cls else 0.0))
                if prior is not None:
                    self.prior.append((obj.id, c, image, clip_unit(prior[obj.id][c])))
        for a, b, v in feats.distance:
            self.distance.append((a, b, image, clip_unit(v)))

    def database(self, truth: bool = False, prior: bool = False):
        from pslc.data.database import ObjectDatabase

        db = ObjectDatabase()

        def obs(name, rows, arity=3):
            db.add_observations(name, [r[:3] for r in rows], [r[3] for r in rows], arity=arity)

        obs("INTERSECTIONUNDER", self.under)
        obs("INTERSECTIONBEHIND", self.behind)
        obs("HASCOLOR", self.colour)
        obs("DISTANCE", self.distance)
        if prior:
            obs(PRIOR, self.prior)
        db.add_targets("ISTYPE", self.targets, arity=3)
        if truth:
            db.add_truth("ISTYPE", [r[:3] for r in self.truth], [r[3] for r in self.truth],
                         arity=3)
        return db

    # TSV files of a PSL data directory (the layout of pslc extract)
    FILES: ClassVar[dict[str, str]] = {"under": "intersectionunder_obs", "behind": "intersectionbehind_obs",
             "colour": "hascolor_obs", "distance": "distance_obs", "targets": "istype_targets",
             "truth": "istype_truth", "prior": "prior_obs"}

    def write(self, folder: Path) -> None:
        folder.mkdir(parents=True, exist_ok=True)
        for attr, stem in self.FILES.items():
            rows = getattr(self, attr)
            if attr == "prior" and not rows:
                continue
            with open(folder / f"{stem}.tsv", "w", encoding="utf-8", newline="\n") as fh:
                for r in rows:
                    *args, v = r if attr != "targets" else (*r, None)
                    fh.write("\t".join(args) + ("" if v is None else f"\t{v:.4f}") + "\n")

    @classmethod
    def read(cls, folder: Path) -> Rows:
        out = cls.empty()
        for attr, stem in cls.FILES.items():
            p = folder / f"{stem}.tsv"
            if not p.is_file():
                continue
            rows = []
            for line in p.read_text(encoding="utf-8").splitlines():
                parts = line.split("\t")
                if attr == "targets":
                    rows.append(tuple(parts[:3]))
                else:
                    rows.append((*parts[:3], float(parts[3])))
            setattr(out, attr, rows)
        return out


def clip_unit(v: float) -> float:
    return round(min(1.0, max(0.0, float(v))), 4)


def solve(model: ir.Model, db, weights: np.ndarray, solver=None) -> dict[tuple[str, str, str], float]:
    """MAP values of every ISTYPE target: ``(object, class, image) -> value`` (``solver``: a
    SolverConfig, default settings when ``None``)."""
    from pslc.pipeline import compile as compile_model

    compiled = compile_model(model, db, weights=weights, solver=solver)
    sol = compiled.solve()
    return {args: v for name, args, v in sol.iter_atoms() if name == "ISTYPE"}
