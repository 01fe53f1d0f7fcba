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
    assert cfg.network.source == "train" and cfg.network.train.resumable
    assert cfg.data.val is not None and cfg.data.val.options["split"] == "val"
    if name != "camvid-quick":      # the settings of the lead's benchmarks/train_camvid.py run
        t = cfg.network.train
        assert (t.max_steps, t.input_size, t.width, t.lr, t.batch_size, t.seed,
                t.class_weight_c) == (4140, (176, 240), 0.5, 2e-3, 8, 0, 1.10)
    if name == "camvid":
        assert cfg.data.test.options["split"] == "test"


def _context(cfg, cache_dir):
    from pslc.experiment.cache import Cache
    from pslc.experiment.data import Split
    from pslc.experiment.run import Context

    notes: list[str] = []
    ctx = Context(cfg, cache_dir.parent, Cache(cache_dir), lambda it, *a, **k: it,
                  notes.append, quiet=True)
    ctx.train, ctx.test = Split("train", cfg.data.train), Split("test", cfg.data.test)
    return ctx, notes


def _weights(path):
    import torch

    from pslc.vision.checkpoint import load_checkpoint

    model, _ = load_checkpoint(path)
    return {k: v.clone() for k, v in model.state_dict().items()}, torch


def test_stopped_and_resumed_training_gives_the_same_network(camvid_quick, tmp_path):
    """The experiment's network stage stopped after 3 of its 8 steps and started again
    ends with the network of the uninterrupted run (the fixture's, inside `pslc
    experiment`): the same weights, the same validation curve and model choice."""
    import torch

    from pslc.experiment.config import load_config
    from pslc.experiment.resumable_net import TrainingStopped, train_network

    cfg = load_config(ROOT / "configs" / "experiment-camvid-quick.yaml")
    threads = torch.get_num_threads()
    torch.set_num_threads(cfg.runtime.num_threads)      # as the experiment does
    try:
        ctx, _ = _context(cfg, tmp_path / "cache")
        with pytest.raises(TrainingStopped, match="step 3 of 8"):
            train_network(ctx, stop_after=3)
        (folder,) = (tmp_path / "cache").glob("network-run-*")
        assert json.loads((folder / "history.json").read_text())["train"][-1]["step"] == 3
        ctx, _ = _context(cfg, tmp_path / "cache")
        _, _, _, info = train_network(ctx)
    finally:
        torch.set_num_threads(threads)
    (ref,) = (camvid_quick / "cache").glob("network-run-*")
    assert ref.name == folder.name                       # the same run's identity
    mine, _ = _weights(folder / "best.pt")
    theirs, _ = _weights(ref / "best.pt")
    assert mine.keys() == theirs.keys()
    assert all(torch.equal(mine[k], theirs[k]) for k in mine)
    h_mine = json.loads((folder / "history.json").read_text())
    h_ref = json.loads((ref / "history.json").read_text())
    assert [v["miou"] for v in h_mine["val"]] == [v["miou"] for v in h_ref["val"]]
    assert [t["loss"] for t in h_mine["train"]] == [t["loss"] for t in h_ref["train"]]
    assert h_mine["best"] == h_ref["best"] == info["best"]
    assert len(info["curve"]) == 8                      # validated every epoch (= step)


def test_a_finished_training_folder_is_taken_over_after_its_identity_check(camvid_quick,
                                                                           tmp_path):
    """`network.train.state_from`: a finished folder of the same run is copied into the
    cache and used without training (the folder given is left as it was); a folder of
    another run is refused with PSL752 naming what differs."""
    import shutil

    from pslc.errors import DataError
    from pslc.experiment.config import load_config
    from pslc.experiment.resumable_net import train_network

    (ref,) = (camvid_quick / "cache").glob("network-run-*")
    theirs = tmp_path / "theirs"
    shutil.copytree(ref, theirs)
    before = sorted((p.name, p.stat().st_mtime_ns) for p in theirs.iterdir())
    cfg_file = tmp_path / "adopt.yaml"
    text = (ROOT / "configs" / "experiment-camvid-quick.yaml").read_text(encoding="utf-8")
    text = text.replace("../../shared", str(ROOT.parent / "shared"))
    cfg_file.write_text(text.replace("    max_steps: 8\n",
                                     f"    max_steps: 8\n    state_from: {theirs}\n"))
    cfg = load_config(cfg_file)
    ctx, notes = _context(cfg, tmp_path / "cache")
    _, _, _, info = train_network(ctx)
    assert ctx.cache.records[-1].cached                  # nothing trained
    assert any("took the training state" in n for n in notes)
    mine, torch = _weights(Path(info["checkpoint"]))
    ref_w, _ = _weights(ref / "best.pt")
    assert all(torch.equal(mine[k], ref_w[k]) for k in mine)
    assert sorted((p.name, p.stat().st_mtime_ns) for p in theirs.iterdir()) == before

    cfg_file.write_text(cfg_file.read_text().replace("max_steps: 8", "max_steps: 9"))
    ctx, _ = _context(load_config(cfg_file), tmp_path / "cache2")
    with pytest.raises(DataError) as e:
        train_network(ctx)
    assert e.value.diagnostics[0].code == "PSL752" and "config.steps: 8 != 9" in str(e.value)
