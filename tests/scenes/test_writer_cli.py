"""The PSL data directory and the command line (exit codes via pslc.cli.main)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from pslc.cli import main
from pslc.scenes.generator.store import write_scenes
from pslc.scenes.imageio import read_image, write_png
from pslc.scenes.pipeline import process_frame
from pslc.scenes.writer import FILES, write_psl_data


@pytest.fixture(scope="module")
def gen_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("gen")
    assert main(["generate", "-n", "4", "--seed", "2", "-o", str(d / "g"), "-q"]) == 0
    return d / "g"


def _rows(path):
    return [line.split("\t") for line in path.read_text().splitlines()]


def test_layout_matches_the_reference(tmp_path, scenes):
    results = [process_frame(f)[0] for f in scenes[:3]]
    counts = write_psl_data(results, tmp_path / "out")
    out = tmp_path / "out"
    assert {p.name for p in out.iterdir()} == {f"{n}.tsv" for n in FILES} | {"objects.json",
                                                                               "meta.json"}
    n = sum(len(r.objects) for r in results)
    assert counts["istype_targets"] == 3 * n and counts["intersectionunder_obs"] == 3 * n
    assert counts["hascolor_obs"] == 4 * n and counts["intersectionbehind_obs"] == n
    for name, arity in (("intersectionunder_obs", 4), ("distance_obs", 4), ("hascolor_obs", 4),
                        ("istype_targets", 3), ("istype_truth", 4)):
        for r in _rows(out / f"{name}.tsv"):
            assert len(r) == arity
            if arity == 4:
                assert len(r[3].split(".")[1]) == 4 and 0 <= float(r[3]) <= 1
    truth = _rows(out / "istype_truth.tsv")
    assert {r[1] for r in truth} == {"ped", "tr_sign", "tr_signal"}
    assert sum(float(r[3]) for r in truth) == n
    d = _rows(out / "distance_obs.tsv")
    pairs = {(r[0], r[1], r[2]) for r in d}
    assert all((b, a, i) in pairs for a, b, i in pairs)
    objs = json.loads((out / "objects.json").read_text())["objects"]
    assert {"id", "image", "class", "bbox", "pixels", "foot", "depth"} <= set(objs[0])


def test_extract_cli_and_refusal(gen_dir, tmp_path):
    out = tmp_path / "x"
    assert main(["extract", "--dataset", "generated", str(gen_dir), "-o", str(out), "-q",
                 "--overlay", str(tmp_path / "ov")]) == 0
    assert len(list((tmp_path / "ov").glob("*.png"))) == 4
    assert main(["extract", "--dataset", "generated", str(gen_dir), "-o", str(out), "-q"]) == 1
    assert main(["extract", "--dataset", "generated", str(gen_dir), "-o", str(out), "-q",
                 "--force", "--corruption", "fog", "--severity", "2"]) == 0
    meta = json.loads((out / "meta.json").read_text())
    assert meta["corruption"] == {"name": "fog", "severity": 2, "seed": 0}
    assert main(["extract", "--dataset", "generated", str(gen_dir), "-o", str(tmp_path / "y"),
                 "--corruption", "fog", "-q"]) == 1            # severity missing


def test_keep_going_reports_and_continues(gen_dir, tmp_path, capsys):
    import shutil

    broken = tmp_path / "g"
    shutil.copytree(gen_dir, broken)
    victim = sorted((broken / "rgb").iterdir())[1]
    victim.write_bytes(b"garbage")
    out = tmp_path / "x"
    assert main(["extract", "--dataset", "generated", str(broken), "-o", str(out), "-q"]) == 1
    err = capsys.readouterr().err
    assert "PSL601" in err and victim.name in err
    assert main(["extract", "--dataset", "generated", str(broken), "-o", str(out), "-q",
                 "--keep-going"]) == 1
    err = capsys.readouterr().err
    assert "PSL620" in err and victim.name in err
    meta = json.loads((out / "meta.json").read_text())
    assert meta["images"] == 3 and len(meta["failures"]) == 1


def test_corrupt_cli(tmp_path, scenes):
    src = tmp_path / "a.png"
    write_png(src, scenes[0].rgb)
    out = tmp_path / "b.png"
    args = ["corrupt", str(src), "--corruption", "snow", "--severity", "3", "--seed", "4",
            "-o", str(out)]
    assert main(args) == 0
    first = read_image(out)
    assert main(args) == 0 and np.array_equal(first, read_image(out))
    assert main(["corrupt", str(src), "--corruption", "snow", "--severity", "9", "-o",
                 str(out)]) == 2                               # usage error
    bad = tmp_path / "bad.png"
    bad.write_bytes(b"no")
    assert main(["corrupt", str(bad), "--corruption", "fog", "--severity", "1", "-o",
                 str(out)]) == 1


def test_generate_is_reproducible(gen_dir, tmp_path):
    assert main(["generate", "-n", "4", "--seed", "2", "-o", str(tmp_path / "h"), "-q"]) == 0
    for sub in ("rgb", "label", "depth"):
        for p in (gen_dir / sub).iterdir():
            assert p.read_bytes() == (tmp_path / "h" / sub / p.name).read_bytes()
    assert main(["generate", "-n", "1", "-o", str(tmp_path / "h"), "-q"]) == 1   # not empty


def test_import_pslc_scenes_stays_light():
    import subprocess
    import sys

    code = ("import sys, pslc, pslc.scenes, pslc.scenes.config, pslc.scenes.features, "
            "pslc.scenes.pipeline; print('cv2' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_write_scenes_refuses_non_empty(tmp_path, scenes):
    from pslc.errors import DataError

    (tmp_path / "x").mkdir()
    (tmp_path / "x" / "keep").write_text("1")
    with pytest.raises(DataError) as e:
        write_scenes(scenes[:1], tmp_path / "x")
    assert e.value.diagnostics[0].code == "PSL608"


def test_predictions_drive_the_region_features(gen_dir, tmp_path, capsys):
    from pslc.scenes.adapters.generated import GeneratedSource
    from pslc.scenes.classes import ROAD, SIDEWALK

    src = GeneratedSource(gen_dir)
    pred = tmp_path / "pred"
    pred.mkdir()
    for k, fid in enumerate(src.ids()):
        lab = src.load(fid).labels13.copy()
        lab[lab == SIDEWALK] = ROAD                  # a network that never sees sidewalks
        if k % 2:
            write_png(pred / f"{fid}.png", lab)
        else:
            probs = np.eye(13, dtype=np.float32)[np.where(lab == 255, 0, lab)]
            np.save(pred / f"{fid}.npy", np.moveaxis(probs, 2, 0))
    out = tmp_path / "x"
    assert main(["extract", "--dataset", "generated", str(gen_dir), "-o", str(out), "-q",
                 "--segmentation", str(pred)]) == 0
    pw = [float(r[3]) for r in _rows(out / "intersectionunder_obs.tsv") if r[1] == "pw"]
    assert max(pw) == 0.0
    victim = min(pred.iterdir())
    victim.unlink()
    assert main(["extract", "--dataset", "generated", str(gen_dir), "-o", str(tmp_path / "y"),
                 "-q", "--segmentation", str(pred)]) == 1
    assert "PSL611" in capsys.readouterr().err
