"""rules/street/camvid.psl: lint-clean, its prior variant, and what it changes."""

from __future__ import annotations

from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
STREET = ROOT / "rules" / "street"


def test_camvid_rules_are_lint_clean():
    from pslc.api import lint_file

    assert lint_file(STREET / "camvid.psl", schema=STREET / "camvid-schema.toml") == []
    assert lint_file(STREET / "camvid-prior.psl",
                     schema=STREET / "camvid-prior-schema.toml") == []


def test_camvid_prior_is_camvid_plus_the_prior_rule():
    from pslc.experiment.psl import load_model, rule_key
    from pslc.model.schema import load_schema_file

    rules = load_model("camvid")
    prior = load_model("camvid-prior", prior=True)
    a = [rule_key(rules, r) for r in rules.rules]
    b = [rule_key(prior, r) for r in prior.rules]
    assert [k for k in b if "PRIOR" not in k] == a
    assert [k for k in b if "PRIOR" in k] == ["PRIOR(O, C, I) >> ISTYPE(O, C, I) ^2"]
    s = load_schema_file(STREET / "camvid-schema.toml")
    p = load_schema_file(STREET / "camvid-prior-schema.toml")
    assert set(p.predicates) == set(s.predicates) | {"PRIOR"}
    assert all(p.predicates[k] == v for k, v in s.predicates.items())


def test_no_ground_and_no_separate_signal():
    from pslc.experiment.psl import Rows, load_model, solve

    m = load_model("camvid")
    text = " ".join(m.rule_text(r) for r in m.rules)
    assert "'gr'" not in text and text.count("'tr_signal'") == 1       # only the constraint
    rows = Rows.empty()
    img, o = "img", "o1"
    rows.under = [(o, "r", img, 0.0), (o, "pw", img, 0.0), (o, "gr", img, 1.0)]
    rows.behind = [(o, "bckgr", img, 1.0)]
    rows.colour = [(o, c, img, 1.0 if c == "yellow" else 0.0)
                   for c in ("white", "blue", "yellow", "red")]
    rows.targets = [(o, c, img) for c in ("ped", "tr_sign", "tr_signal")]
    w = np.array([np.nan if r.weight is None else r.weight for r in m.rules])
    v = solve(m, rows.database(), w)
    assert abs(v[(o, "tr_signal", img)]) < 1e-6
    assert abs(v[(o, "ped", img)] + v[(o, "tr_sign", img)] - 1) < 1e-6
    assert v[(o, "tr_sign", img)] > 0.5             # yellow, in front of the background


def test_background_classes_option():
    import pytest
    from pydantic import ValidationError

    from pslc.scenes.config import FeatureConfig
    from pslc.scenes.features import extract_features
    from pslc.scenes.objects import find_objects
    from pslc.scenes.segmentation import ground_truth

    lab = np.full((60, 80), 5, np.uint8)              # sky
    lab[40:, :] = 0                                    # road
    lab[15:30, 30:40] = 7                              # a sign against the sky
    objs = find_objects(lab)
    for o in objs:
        o.position = (0.0, 10.0)
    seg = ground_truth(lab)
    rgb = np.zeros((60, 80, 3), np.uint8)
    paper = extract_features(rgb, objs, seg, FeatureConfig())
    sky = extract_features(rgb, objs, seg, FeatureConfig(background=("building", "nature",
                                                                      "sky")))
    sign = next(o for o in objs if o.cls == "tr_sign")
    assert paper.behind[sign.id]["bckgr"] == 0.0 and sky.behind[sign.id]["bckgr"] > 0.9
    with pytest.raises(ValidationError, match="group13 class names"):
        FeatureConfig(background=("skies",))
