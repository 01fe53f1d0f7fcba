"""`pslc experiment`: configuration, network scores, the quick run's outputs, caching.

The quick preset runs once per session (in-process, through the CLI) into a temporary
folder; the other tests read its outputs, rerun it with --resume (every stage must
come from the cache), and change one setting to see that only the stages depending on
it are recomputed.
"""

from __future__ import annotations

import base64
import csv
import json
import re
import struct
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("torch", reason="the experiment needs torch (the [vision] extra)")
pytest.importorskip("cv2", reason="the experiment needs opencv (the [vision] extra)")
pytest.importorskip("matplotlib", reason="the figures need matplotlib (the [vision] extra)")

from pslc.cli import main
from pslc.experiment.config import ExperimentConfig, load_config

ROOT = Path(__file__).resolve().parents[1]
CLASSES = ("ped", "tr_sign", "tr_signal")
METHODS = ("network", "rules", "combined")
N_CONDITIONS = 1 + 4 * 5
N_STAGES = 3 + 2 * N_CONDITIONS          # network, train-data, weights, predict-*, infer-*

pytestmark = pytest.mark.vision


# ------------------------------------------------------------------ configuration ----
def test_config_files_are_the_presets():
    # stale? run: python -m pslc.experiment.config configs/
    assert load_config(ROOT / "configs" / "experiment.yaml") == ExperimentConfig()
    assert load_config(ROOT / "configs" / "experiment-quick.yaml") == ExperimentConfig.quick()
    q = ExperimentConfig.quick()
    assert q.conditions.corruptions == ("brightness", "fog", "frost", "snow")
    assert q.conditions.severities == (1, 2, 3, 4, 5)


def test_quick_flag_merges_a_file_over_the_quick_preset(tmp_path):
    p = tmp_path / "c.yaml"
    p.write_text("rules:\n  prior_weight: 3.5\n", encoding="utf-8")
    cfg = load_config(p, quick=True)
    assert cfg.rules.prior_weight == 3.5
    assert cfg.data.train.count == ExperimentConfig.quick().data.train.count


@pytest.mark.parametrize("text, key", [
    ("network:\n  train:\n    widht: 0.5\n", "network.train.widht"),
    ("conditions:\n  severities: [0, 6]\n", "conditions.severities"),
    ("data:\n  test:\n    source: kitti\n", "data.test.source"),
    ("figures:\n  histograms: [rain-3]\n", "figures.histograms"),
    ("runtime: [1, 2]\n", "runtime"),
])
def test_bad_config_names_the_key(tmp_path, capsys, text, key):
    p = tmp_path / "bad.yaml"
    p.write_text(text, encoding="utf-8")
    assert main(["experiment", str(p), "-o", str(tmp_path / "out")]) == 1
    err = capsys.readouterr().err
    assert "PSL750" in err and key in err
    assert not (tmp_path / "out").exists()


def test_unparsable_config(tmp_path, capsys):
    p = tmp_path / "bad.yaml"
    p.write_text("data: [unclosed\n", encoding="utf-8")
    assert main(["experiment", str(p)]) == 1
    assert "not valid YAML" in capsys.readouterr().err


def test_refuses_a_foreign_non_empty_folder(tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / "thesis.tex").write_text("precious", encoding="utf-8")
    assert main(["experiment", "--quick", "-q", "-o", str(out)]) == 1
    assert "PSL608" in capsys.readouterr().err
    assert sorted(p.name for p in out.iterdir()) == ["thesis.tex"]


# ------------------------------------------------------------------ the cache ----
def test_cache_keys_and_interrupted_stages(tmp_path):
    from pslc.experiment.cache import Cache, content_hash

    assert content_hash({"a": 1, "b": (2, 3)}) == content_hash({"b": [2, 3], "a": 1})
    assert content_hash(np.zeros(3)) != content_hash(np.ones(3))
    cache = Cache(tmp_path / "c", reuse=True)
    calls = []

    def compute(folder):
        calls.append(1)
        (folder / "x.txt").write_text("42")
        return 42

    def load(folder):
        return int((folder / "x.txt").read_text())

    assert cache.run("s", "k1", compute, load) == 42
    assert cache.run("s", "k1", compute, load) == 42 and len(calls) == 1
    assert [r.cached for r in cache.records] == [False, True]

    def broken(folder):
        (folder / "x.txt").write_text("half")
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        cache.run("s", "k2", broken, load)
    assert not cache.has("s", "k2") and not list((tmp_path / "c").glob(".*tmp*"))
    assert Cache(tmp_path / "c", reuse=False).run("s", "k1", compute, load) == 42
    assert len(calls) == 2                                   # no --resume: recomputed


# ------------------------------------------------------------------ network scores ----
def test_object_scores_on_a_hand_made_mask():
    from pslc.experiment.measure import object_scores
    from pslc.scenes.objects import SceneObject
    from pslc.vision.scores import network_score

    # a 4x3 object at rows 2..5, cols 1..3, with one pixel cut out: 11 pixels
    mask = np.ones((4, 3), bool)
    mask[0, 0] = False
    obj = SceneObject("o00", "ped", 6, 1, 2, 4, 6, mask, int(mask.sum()))
    pred = np.zeros((8, 6), np.uint8)              # road everywhere
    pred[2:6, 1:4] = 6                             # pedestrian on the object's box ...
    pred[5, 1:4] = 7                               # ... except its bottom row: traffic sign
    pred[2, 1] = 8                                 # the cut-out pixel (not the object's)
    probs = np.zeros((8, 6, 13), np.float32)
    probs[..., 0] = 1.0
    probs[2:6, 1:4, 0] = 0.2
    probs[2:6, 1:4, 6] = 0.8
    s = object_scores(obj, pred, probs)
    assert s["fraction"] == pytest.approx({"ped": 8 / 11, "tr_sign": 3 / 11, "tr_signal": 0.0})
    assert s["mean"] == pytest.approx({"ped": 0.8, "tr_sign": 0.0, "tr_signal": 0.0})
    full = obj.full_mask(pred.shape)
    assert s["fraction"]["ped"] == pytest.approx(network_score(full, 6, labels=pred))
    assert s["fraction"]["tr_sign"] == pytest.approx(network_score(full, 7, labels=pred))


# ------------------------------------------------------------------ the prior ----
def _one_object(prior: dict[str, float]):
    from pslc.experiment.psl import Rows

    rows = Rows.empty()
    img, o = "img", "o00"
    rows.under = [(o, r, img, 0.2) for r in ("r", "pw", "gr")]
    rows.behind = [(o, "bckgr", img, 0.5)]
    rows.colour = [(o, c, img, 0.0) for c in ("white", "blue", "yellow", "red")]
    rows.targets = [(o, c, img) for c in CLASSES]
    rows.prior = [(o, c, img, prior[c]) for c in CLASSES]
    return rows


def test_prior_schema_is_the_paper_schema_plus_prior():
    from pslc.api import lint_file
    from pslc.model.schema import load_schema_file

    street = ROOT / "rules" / "street"
    paper = load_schema_file(street / "paper.schema.toml")
    prior = load_schema_file(street / "prior-schema.toml")
    assert set(prior.predicates) == set(paper.predicates) | {"PRIOR"}
    for name, decl in paper.predicates.items():
        assert prior.predicates[name] == decl
    diags = lint_file(street / "prior.psl", schema=street / "prior-schema.toml")
    assert not [d for d in diags if d.severity.value == "error"]


def test_prior_lifts_istype_towards_the_network_and_is_neutral_without_it():
    from pslc.experiment.psl import load_model, solve, transfer_weights

    rules = load_model("paper")
    prior = load_model("prior", prior=True)
    assert len(prior.rules) == len(rules.rules) + 1
    w = np.array([np.nan if r.weight is None else r.weight for r in rules.rules])
    wp = transfer_weights(rules, w, prior, 5.0)
    assert wp[-2] == 5.0 and np.isnan(wp[-1])
    assert np.allclose(np.nan_to_num(wp[:-2]), np.nan_to_num(w[:-1]))

    def values(model, weights, rows, with_prior):
        out = solve(model, rows.database(prior=with_prior), weights)
        return {c: out[("o00", c, "img")] for c in CLASSES}

    seen = _one_object({"ped": 0.0, "tr_sign": 0.0, "tr_signal": 0.9})
    alone = values(rules, w, seen, False)
    both = values(prior, wp, seen, True)
    assert both["tr_signal"] > alone["tr_signal"] + 0.3
    assert sum(both.values()) == pytest.approx(1.0, abs=1e-5)
    unseen = _one_object({c: 0.0 for c in CLASSES})     # the network saw nothing
    assert values(prior, wp, unseen, True) == pytest.approx(alone, abs=1e-5)


# ------------------------------------------------------------------ the quick run ----
@pytest.fixture(scope="session")
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp("experiment") / "quick"
    assert main(["experiment", "--quick", "-q", "-o", str(out)]) == 0
    return out


def _csv(path: Path) -> list[dict]:
    with open(path, encoding="utf-8", newline="") as fh:
        return list(csv.DictReader(fh))


def _f(x: str) -> float:
    return float("nan") if x == "" else float(x)


def test_quick_run_writes_every_output(quick):
    for name in ("objects.csv", "scores.csv", "summary.csv", "segmentation.csv",
                 "weights.csv", "summary.json", "experiment.json", "config.yaml",
                 "report.html", "learned.psl"):
        assert (quick / name).is_file(), name
    marker = json.loads((quick / "experiment.json").read_text())
    assert marker["format"] == "pslc-experiment" and marker["status"] == "complete"
    assert marker["stages_computed"] == N_STAGES and marker["stages_cached"] == 0


def test_csv_columns_and_conditions(quick):
    rows = _csv(quick / "scores.csv")
    assert list(rows[0]) == ["condition", "corruption", "severity", "image", "object",
                             "true_class", "class", "right", "network", "rules", "combined"]
    conds = {r["condition"] for r in rows}
    assert conds == {"clean"} | {f"{c}-{s}" for c in ("brightness", "fog", "frost", "snow")
                                 for s in range(1, 6)}
    objs = _csv(quick / "objects.csv")
    for col in ("network_score", "rules_score", "combined_score", "prob_ped", "rules_tr_sign",
                "combined_tr_signal", "network_pred", "pixels"):
        assert col in objs[0]
    # three rows per object and condition; each object's ISTYPE values sum to 1
    assert len(rows) == 3 * len(objs)
    for o in objs:
        for m in ("rules", "combined"):
            assert sum(_f(o[f"{m}_{c}"]) for c in CLASSES) == pytest.approx(1.0, abs=1e-3)
        assert 0.0 <= _f(o["network_score"]) <= 1.0
        assert _f(o["network_score"]) == _f(o[f"network_{o['true_class']}"])
    # every object of the test split is scored in every condition
    per_cond = {}
    for o in objs:
        per_cond.setdefault(o["condition"], set()).add((o["image"], o["object"]))
    assert len({frozenset(v) for v in per_cond.values()}) == 1
    summary = _csv(quick / "summary.csv")
    assert {"network_mean", "rules_mean", "combined_mean", "rules_accuracy"} <= set(summary[0])


def test_summary_is_the_mean_of_the_object_scores(quick):
    objs = _csv(quick / "objects.csv")
    for row in _csv(quick / "summary.csv"):
        sel = [o for o in objs if o["condition"] == row["condition"]
               and row["class"] in ("all", o["true_class"])]
        assert int(row["objects"]) == len(sel)
        for m in METHODS:
            if sel:
                assert _f(row[f"{m}_mean"]) == pytest.approx(
                    np.mean([_f(o[f"{m}_score"]) for o in sel]), abs=1e-5)


def _png_size(path: Path) -> tuple[int, int]:
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    return struct.unpack(">II", data[16:24])


def test_figures_are_drawn_from_the_numbers(quick):
    scores = _csv(quick / "scores.csv")
    figs = sorted((quick / "figures").glob("*.png"))
    assert len(figs) == 2 * 3 + 4 * 4 + 1            # histograms, severity curves, grid
    for png in figs:
        w, h = _png_size(png)
        assert w >= 300 and h >= 200 and png.stat().st_size > 8000, png.name
        assert png.with_suffix(".json").is_file()
    for cond in ("clean", "brightness-5"):
        for cls in CLASSES:
            data = json.loads((quick / "figures" / f"hist_{cond}_{cls}.json").read_text())
            edges = np.asarray(data["bins"])
            for panel, right in (("right", "1"), ("wrong", "0")):
                sel = [r for r in scores if r["condition"] == cond and r["true_class"] == cls
                       and r["right"] == right]
                for m in METHODS:
                    vals = np.clip([_f(r[m]) for r in sel], 0, 1)
                    counts, _ = np.histogram(vals, bins=edges)
                    d = data["panels"][panel][m]
                    assert d["counts"] == counts.tolist(), (cond, cls, panel, m)
                    assert d["n"] == len(sel)
                    if sel:
                        assert d["mean"] == pytest.approx(float(np.mean(vals)), abs=1e-5)
    summary = {(r["condition"], r["class"]): r for r in _csv(quick / "summary.csv")}
    for corr in ("brightness", "fog", "frost", "snow"):
        for cls in (*CLASSES, "all"):
            data = json.loads((quick / "figures" / f"severity_{corr}_{cls}.json").read_text())
            assert data["severity"] == [0, 1, 2, 3, 4, 5]
            for m in METHODS:
                for s, y in zip(data["severity"], data[m]):
                    row = summary[("clean" if s == 0 else f"{corr}-{s}", cls)]
                    if y is None:
                        assert int(row["objects"]) == 0
                    else:
                        assert y == pytest.approx(_f(row[f"{m}_mean"]), abs=1e-5)


def test_report_embeds_figures_and_tables(quick):
    text = (quick / "report.html").read_text(encoding="utf-8")
    imgs = re.findall(r"src='data:image/png;base64,([A-Za-z0-9+/=]+)'", text)
    assert len(imgs) == len(list((quick / "figures").glob("*.png")))
    assert all(base64.b64decode(i)[:8] == b"\x89PNG\r\n\x1a\n" for i in imgs)
    assert "src='http" not in text and "<script" not in text      # self-contained
    for needle in ("The paper's comparison", "brightness-5: network", "frost-5: rules",
                   "Rule weights", "Configuration", "INTERSECTIONUNDER", "prior_weight"):
        assert needle in text, needle
    assert text.count("<table>") >= 6


def test_weights_are_learned_and_reported(quick):
    rows = _csv(quick / "weights.csv")
    assert len(rows) == 20 and rows[-1]["learned"] == ""                 # the hard constraint
    learned = [_f(r["learned"]) for r in rows[:-1]]
    initial = [_f(r["initial"]) for r in rows[:-1]]
    assert all(w >= 0 for w in learned) and learned != initial
    text = (quick / "learned.psl").read_text(encoding="utf-8")
    paper = (ROOT / "rules" / "street" / "paper.psl").read_text(encoding="utf-8")
    # the paper's rule file with only the weights changed
    strip = re.compile(r"^[0-9.eE+-]+:", re.M)
    assert strip.sub("W:", text) == strip.sub("W:", paper)


def test_a_second_run_from_scratch_is_byte_identical_next_to_a_busy_process(quick, tmp_path):
    """Training is budgeted in steps and everything is seeded: a run that shares the machine
    with a CPU-bound process gets the same network and the same numbers, byte for byte."""
    import subprocess
    import sys

    hog = subprocess.Popen([sys.executable, "-c", "while True: pass"])
    try:
        again = tmp_path / "again"
        assert main(["experiment", "--quick", "-q", "-o", str(again)]) == 0
    finally:
        hog.kill()
        hog.wait()
    for name in ("summary.csv", "scores.csv", "objects.csv", "segmentation.csv", "weights.csv"):
        assert (again / name).read_bytes() == (quick / name).read_bytes(), name
    a = json.loads((quick / "summary.json").read_text())["info"]["network"]["meta"]
    b = json.loads((again / "summary.json").read_text())["info"]["network"]["meta"]
    assert a["steps"] == b["steps"] == 300 and a["epoch_losses"] == b["epoch_losses"]


def test_resume_reuses_every_stage(quick):
    before = (quick / "scores.csv").read_bytes()
    assert main(["experiment", "--quick", "-q", "-o", str(quick), "--resume"]) == 0
    marker = json.loads((quick / "experiment.json").read_text())
    assert marker["stages_cached"] == N_STAGES and marker["stages_computed"] == 0
    assert (quick / "scores.csv").read_bytes() == before


def test_changed_prior_weight_recomputes_only_inference(quick, tmp_path):
    p = tmp_path / "c.yaml"
    p.write_text("rules:\n  prior_weight: 5.0\n", encoding="utf-8")
    assert main(["experiment", str(p), "--quick", "-q", "-o", str(quick), "--resume"]) == 0
    marker = json.loads((quick / "experiment.json").read_text())
    computed = sorted({s["stage"].split("-")[0] for s in marker["stages"] if not s["cached"]})
    assert computed == ["infer"] and marker["stages_computed"] == N_CONDITIONS
    assert "prior_weight: 5.0" in (quick / "config.yaml").read_text(encoding="utf-8")
    assert "(weight 5)" in (quick / "report.html").read_text(encoding="utf-8")


# ------------------------------------------------------------------ real frames ----
@pytest.mark.shared
def test_a2d2_config_runs_and_renders(quick, tmp_path):
    import yaml

    cfg = load_config(ROOT / "configs" / "experiment-a2d2.yaml", quick=True)
    root = Path(cfg.data.test.path)
    if not root.is_dir():
        pytest.skip(f"real A2D2 frames not available: {root}")
    # the A2D2 test split with the quick preset's network, from the quick run's cache
    over = tmp_path / "a2d2.yaml"
    over.write_text(yaml.safe_dump({
        "name": "a2d2", "data": {"test": cfg.data.test.model_dump(mode="json")},
        "runtime": {"cache_dir": str(quick / "cache")}}), encoding="utf-8")
    out = tmp_path / "a2d2"
    assert main(["experiment", str(over), "--quick", "-q", "-o", str(out), "--resume"]) == 0
    objs = _csv(out / "objects.csv")
    assert len(objs) > 0
    assert {o["image"] for o in objs} <= {p.stem for p in root.glob("camera/*.png")}
    text = (out / "report.html").read_text(encoding="utf-8")
    assert "a2d2" in text and text.count("data:image/png;base64,") == 23
    marker = json.loads((out / "experiment.json").read_text())
    cached = {s["stage"] for s in marker["stages"] if s["cached"]}
    assert {"network", "train-data", "weights"} <= cached
