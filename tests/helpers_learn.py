"""Data for the learning tests: the paper's rules, small paper-schema data, and a small
model with known weights whose truth is drawn exactly from the model's distribution."""

from __future__ import annotations

from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
PAPER_PSL = ROOT / "rules" / "street" / "paper.psl"

def paper_rules_file(tmp: Path) -> Path:
    """The paper's rule file (``rules/street/paper.psl``; ``tmp`` is kept for callers)."""
    return PAPER_PSL


def paper_data(out: Path, images: int = 12, objects: int = 6, seed: int = 0) -> Path:
    """A small paper-schema data folder (``pslc.data.synthetic``)."""
    from pslc.data.synthetic import generate_paper_data

    return generate_paper_data(Path(out), images, objects, seed)


# -- a small model with known weights -----------------------------------------------------
KNOWN_WEIGHTS = (0.5, 1.0, 2.0, 4.0, 8.0)
PRIOR = 1.0


def known_rules(initial: float = 1.0) -> str:
    lines = [f"{initial}: OBS{k}(X) >> T(X) ^2" for k in range(len(KNOWN_WEIGHTS))]
    lines.append(f"{initial}: ~T(X) ^2")
    return "\n".join(lines) + "\n"


def known_database(n: int = 400, seed: int = 0):
    """Observations ``OBS_k(e)`` uniform on [0, 1]; the truth of ``T(e)`` drawn from
    the model's own density ``∝ exp(-Σ_k w_k max(0, o_k - t)² - PRIOR·t²)`` on [0, 1]
    (exactly, by the inverse CDF on a fine grid). The targets do not interact, so this
    is an exact sample of the HL-MRF with weights ``KNOWN_WEIGHTS``."""
    from pslc.data.database import ObjectDatabase

    rng = np.random.default_rng(seed)
    K = len(KNOWN_WEIGHTS)
    obs = rng.random((n, K))
    grid = np.linspace(0.0, 1.0, 4001)
    E = PRIOR * grid[None, :] ** 2 + sum(
        w * np.maximum(0.0, obs[:, k:k + 1] - grid[None, :]) ** 2 for k, w in enumerate(KNOWN_WEIGHTS))
    p = np.exp(-(E - E.min(axis=1, keepdims=True)))
    cdf = np.cumsum(p, axis=1)
    cdf /= cdf[:, -1:]
    u = rng.random(n)
    y = np.array([np.interp(u[i], cdf[i], grid) for i in range(n)])
    names = [(f"e{i:04d}",) for i in range(n)]
    db = ObjectDatabase()
    for k in range(K):
        db.add_observations(f"OBS{k}", names, obs[:, k])
    db.add_targets("T", names)
    db.add_truth("T", names, y)
    return db


def spearman(a, b) -> float:
    from scipy.stats import spearmanr

    return float(spearmanr(a, b).correlation)
