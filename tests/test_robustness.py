"""Robustness measures: mIoU per condition, mPC, rPC, bootstrap intervals, paired test."""

from __future__ import annotations

import numpy as np
import pytest

from pslc.experiment.robustness import (
    claims_with_intervals,
    corruption_robustness,
    interval,
    object_intervals,
    sign_flip_p,
    strip_boot,
)


def _conf(correct: float, n_cls: int = 13, present=(0, 1, 3)) -> np.ndarray:
    c = np.zeros((n_cls, n_cls), np.int64)
    for k in present:
        c[k, k] = round(100 * correct)
        c[k, (k + 1) % n_cls] = 100 - round(100 * correct)
    return c


def test_mpc_and_rpc():
    confs = {"clean": _conf(1.0), "fog-1": _conf(0.5), "fog-2": _conf(0.5),
             "snow-1": _conf(0.0)}
    r = corruption_robustness(confs)
    assert r["classes"] == ["road", "sidewalk", "building"]       # only classes with pixels
    assert r["clean"] == pytest.approx(1.0)
    # IoU of class k at 50 % correct: 50 / (100 + 50 predicted into it from k-1) = 1/3
    fog = r["conditions"]["fog-1"]["miou"]
    assert 0 < fog < 0.5
    assert r["mpc"] == pytest.approx((2 * fog + r["conditions"]["snow-1"]["miou"]) / 3)
    assert r["rpc"] == pytest.approx(r["mpc"] / r["clean"])
    assert r["mpc_by_corruption"]["fog"] == pytest.approx(fog)
    assert r["per_class"]["road"]["rpc"] == pytest.approx(r["per_class"]["road"]["mpc"])


def _records(n=60, seed=0, net_drop=0.5, comb_gain=0.1):
    rng = np.random.default_rng(seed)
    recs = []
    for i in range(n):
        base = rng.uniform(0.5, 1.0)
        rules = rng.uniform(0.3, 0.7)
        for cond, sev in (("clean", 0), ("fog-1", 1), ("fog-2", 2)):
            net = max(0.0, base - net_drop * sev / 2)
            recs.append({"condition": cond, "image": f"im{i // 3}", "object": f"o{i}",
                         "true_class": "ped" if i % 2 else "tr_sign", "network_score": net,
                         "rules_score": rules, "combined_score": min(1.0, net + comb_gain)})
    return recs


def test_intervals_and_paired_test():
    conds = ["clean", "fog-1", "fog-2"]
    res = object_intervals(_records(), conds, ("ped", "tr_sign"), draws=500, seed=1)
    again = object_intervals(_records(), conds, ("ped", "tr_sign"), draws=500, seed=1)
    allc = res["classes"]["all"]["conditions"]
    assert allc == again["classes"]["all"]["conditions"]          # seeded
    for cond in conds:
        for m in ("network", "rules", "combined"):
            d = allc[cond][m]
            assert d["lo"] <= d["mean"] <= d["hi"]
    diff = allc["fog-2"]["combined_minus_network"]
    assert diff["mean"] == pytest.approx(0.1, abs=0.02) and diff["lo"] > 0
    assert diff["p"] < 0.01
    assert res["classes"]["ped"]["objects"] == 30
    claims = claims_with_intervals(res, conds, top=2)
    row = next(c for c in claims if c["class"] == "all")
    assert row["network_drop"]["lo"] > 0.3                       # network drops
    assert row["rules_drop"]["lo"] <= 0 <= row["rules_drop"]["hi"]  # rules do not
    assert row["combined_minus_network"]["p"] < 0.01
    assert row["network_minus_rules_drop"]["lo"] > 0.3               # rules move less
    # rules that rise under corruption are not "unaffected" either
    risen = claims_with_intervals(object_intervals(
        [r if r["condition"] == "clean" else {**r, "rules_score": r["rules_score"] + 0.3}
         for r in _records(net_drop=0.0)], conds, ("ped", "tr_sign"), 300, 1), conds, 2)
    gap = next(c for c in risen if c["class"] == "all")["network_minus_rules_drop"]
    assert gap["hi"] < 0
    assert "_boot" not in strip_boot(res)["classes"]["all"]


def test_sign_flip_and_interval_edge_cases():
    rng = np.random.default_rng(0)
    sym = rng.normal(0, 1, 200)
    assert sign_flip_p(sym - sym.mean(), 999, 0) > 0.5
    assert sign_flip_p(np.full(30, 0.2) + rng.normal(0, 0.01, 30), 999, 0) == pytest.approx(
        1 / 1000)
    assert sign_flip_p(np.array([np.nan]), 99, 0) is None
    assert interval(np.array([np.nan])) == (None, None)
