"""Data for the learning tests: the paper's rules, small paper-schema data, and a small
model with known weights whose truth is drawn exactly from the model's distribution."""

from __future__ import annotations

from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
PAPER_PSL = ROOT / "rules" / "street" / "paper.psl"

# The appendix rule set of the paper, verbatim (used when rules/street/paper.psl is absent).
PAPER_RULES = """\
0.768: INTERSECTIONUNDER(O1, 'r', I) >> ISTYPE(O1, 'ped', I) ^2

0.957: INTERSECTIONUNDER(O1, 'pw', I) >> ISTYPE(O1, 'ped', I) ^2

0.789: INTERSECTIONUNDER(O1, 'gr', I) >> ISTYPE(O1, 'ped', I) ^2

3.2E-5: INTERSECTIONBEHIND(O1, 'bckgr', I) >> ISTYPE(O1, 'ped', I) ^2

0.234: ~INTERSECTIONBEHIND(O1, 'bckgr', I) & ~INTERSECTIONUNDER(O1, 'pw', I)
& ~INTERSECTIONUNDER(O1, 'gr', I) & ~INTERSECTIONUNDER(O1, 'r', I)
>> ~ISTYPE(O1, 'ped', I) ^2

0.372: (O1 % O2) & DISTANCE(O1, O2, I) & ISTYPE(O2, 'ped', I)
>> ISTYPE(O1, 'ped', I) ^2

0.278: (O1 % O2) & DISTANCE(O1, O2, I) & ISTYPE(O2, 'ped', I) & DISTANCE(O2, O3, I)
& ISTYPE(O3, 'tr_sign', I) >> ISTYPE(O1, 'ped', I) ^2

0.002: (O1 % O2) & DISTANCE(O1, O2, I) & ISTYPE(O2, 'ped', I)
& ISTYPE(O4, 'tr_signal', I) & DISTANCE(O2, O4, I) >> ISTYPE(O1, 'ped', I) ^2

0.899: ISTYPE(O3, 'tr_signal', I) & DISTANCE(O1, O3, I) & INTERSECTIONUNDER(O1, 'r', I)
>> ISTYPE(O1, 'ped', I) ^2

0.246: ISTYPE(O3, 'tr_signal', I) & DISTANCE(O1, O3, I) & INTERSECTIONUNDER(O1, 'pw', I)
>> ISTYPE(O1, 'ped', I) ^2

0.512: INTERSECTIONUNDER(O1, 'gr', I) & ISTYPE(O3, 'tr_signal', I) & DISTANCE(O1, O3, I)
>> ISTYPE(O1, 'ped', I) ^2

0.213: ISTYPE(O3, 'tr_signal', I) & DISTANCE(O1, O3, I)
& INTERSECTIONBEHIND(O1, 'bckgr', I) >> ISTYPE(O1, 'ped', I) ^2

1.4E-4: DISTANCE(O1, O3, I) & ISTYPE(O3, 'tr_sign', I) >> ISTYPE(O1, 'ped', I) ^2

0.317: ISTYPE(O4, 'tr_signal', I) & DISTANCE(O1, O4, I) >> ISTYPE(O1, 'ped', I) ^2

0.542: HASCOLOR(O3, 'white', I) & HASCOLOR(O3, 'blue', I) >> ISTYPE(O3, 'tr_sign', I) ^2

0.561: HASCOLOR(O3, 'yellow', I) >> ISTYPE(O3, 'tr_sign', I) ^2

0.841: HASCOLOR(O3, 'white', I) & HASCOLOR(O3, 'blue', I) >> ISTYPE(O3, 'tr_sign', I) ^2

0.181: HASCOLOR(O3, 'red', I) & HASCOLOR(O3, 'white', I) >> ISTYPE(O3, 'tr_sign', I) ^2

0.709: ~HASCOLOR(O3, 'white', I) & ~HASCOLOR(O3, 'blue', I)
& ~HASCOLOR(O3, 'yellow', I) & ~HASCOLOR(O3, 'red', I) >> ~ISTYPE(O3, 'tr_sign', I) ^2

0.476: ~INTERSECTIONBEHIND(O3, 'bckgr', I) >> ~ISTYPE(O3, 'tr_sign', I) ^2

1.0 * ISTYPE(O, +Type, I) = 1.0 .
"""


def paper_rules_file(tmp: Path) -> Path:
    """The paper's rule file: the repository's copy, else written from the string."""
    if PAPER_PSL.is_file():
        return PAPER_PSL
    p = Path(tmp) / "paper.psl"
    p.write_text(PAPER_RULES, encoding="utf-8")
    return p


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
