"""The quick CamVid experiment (the shared 12-frame subset) runs end to end."""

from __future__ import annotations

import csv
import json
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "scenes"))
from scene_helpers import real


@pytest.fixture(scope="module")
def camvid_quick(tmp_path_factory):
    real("camvid")
    import importlib.util  # noqa: F401  (the CLI needs it loaded)

    from pslc.cli import main

    out = tmp_path_factory.mktemp("camvid") / "quick"
    cfg = ROOT / "configs" / "experiment-camvid-quick.yaml"
    assert main(["experiment", str(cfg), "-q", "-o", str(out)]) == 0
    return out


def test_objects_are_camvid_classes(camvid_quick):
    with open(camvid_quick / "objects.csv", encoding="utf-8", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert rows and {r["true_class"] for r in rows} <= {"ped", "tr_sign"}
    assert {r["image"] for r in rows} == {p.stem for p in real("camvid", "test").glob("*.png")}
    # the rules never call anything a separate traffic signal on CamVid
    assert all(abs(float(r["rules_tr_signal"])) < 1e-4 for r in rows if r["rules_tr_signal"])
    assert len({r["condition"] for r in rows}) == 21


def test_robustness_measures_are_reported(camvid_quick):
    s = json.loads((camvid_quick / "summary.json").read_text(encoding="utf-8"))
    rob = s["robustness"]
    net = rob["network"]
    assert set(net["classes"]) <= {"road", "sidewalk", "building", "nature", "sky",
                                   "pedestrian", "traffic_sign", "car", "other_vehicle",
                                   "pole", "other_object"}
    assert net["rpc"] == pytest.approx(net["mpc"] / net["clean"])
    claims = {c["class"]: c for c in rob["claims"]}
    assert "all" in claims and "tr_signal" not in claims
    d = claims["all"]["network_drop"]
    assert d["lo"] <= d["mean"] <= d["hi"]
    text = (camvid_quick / "report.html").read_text(encoding="utf-8")
    for needle in ("mPC", "rPC", "95 % interval", "The paper's claims, with intervals",
                   "every corruption and severity", "camvid-quick"):
        assert needle in text, needle


@pytest.mark.parametrize("name", ["camvid", "camvid-quick", "camvid-shift-a2d2",
                                  "camvid-shift-cityscapes"])
def test_camvid_configs_are_valid(name):
    from pslc.experiment.config import load_config
    from pslc.experiment.psl import rule_path

    cfg = load_config(ROOT / "configs" / f"experiment-{name}.yaml")
    assert cfg.data.train.source == "camvid" and cfg.data.train.options["split"] == "train"
    assert cfg.data.train.count is None and cfg.data.test.count is None
    assert rule_path(cfg.rules.rules).is_file() and rule_path(cfg.rules.prior_rules).is_file()
    assert "sky" in cfg.scenes.features.background
    if name == "camvid":
        assert cfg.data.test.options["split"] == "test" and cfg.network.source == "checkpoint"
