"""Network scores and PSL priors on hand-made masks (numpy only)."""

from __future__ import annotations

import numpy as np
import pytest

from pslc.vision.scores import class_priors, network_score, network_scores

NAMES = ["road", "pedestrian", "traffic_sign", "traffic_signal"]


@pytest.fixture()
def case():
    mask = np.zeros((4, 5), dtype=bool)
    mask[1:3, 1:4] = True  # 6 pixels
    labels = np.zeros((4, 5), dtype=np.int64)
    labels[1, 1:4] = 1  # 3 pedestrian pixels
    labels[2, 1:3] = 2  # 2 sign pixels
    labels[2, 3] = 3  # 1 signal pixel
    labels[0, :] = 1  # outside the mask: must not count
    probs = np.zeros((4, 4, 5), dtype=np.float32)
    probs[labels, np.arange(4)[:, None], np.arange(5)] = 0.7
    probs += 0.1  # argmax = labels, each column sums to 1
    return mask, labels, probs


def test_network_score_is_fraction_of_correct_pixels(case):
    mask, labels, probs = case
    assert network_score(mask, 1, labels=labels) == 3 / 6
    assert network_score(mask, 2, labels=labels) == 2 / 6
    assert network_score(mask, "traffic_signal", labels=labels, class_names=NAMES) == 1 / 6
    assert network_score(mask, 0, labels=labels) == 0.0
    assert network_score(mask, 1, probs=probs) == 3 / 6
    assert network_scores([mask, mask], [1, 3], probs=probs).tolist() == [3 / 6, 1 / 6]


def test_priors_mean_probability_and_fraction(case):
    mask, labels, probs = case
    mean = class_priors(mask, NAMES, probs=probs)
    assert list(mean) == ["ped", "tr_sign", "tr_signal"]
    assert mean["ped"] == pytest.approx((3 * 0.8 + 3 * 0.1) / 6)
    assert mean["tr_sign"] == pytest.approx((2 * 0.8 + 4 * 0.1) / 6)
    assert mean["tr_signal"] == pytest.approx((1 * 0.8 + 5 * 0.1) / 6)
    frac = class_priors(mask, NAMES, labels=labels, method="fraction")
    assert frac == {"ped": 3 / 6, "tr_sign": 2 / 6, "tr_signal": 1 / 6}
    assert class_priors(mask, NAMES, probs=probs, method="fraction") == frac


def test_priors_with_merged_classes(case):
    mask, labels, _ = case
    pri = class_priors(
        mask,
        NAMES,
        {"ped": "pedestrian", "sign_or_signal": ["traffic_sign", "traffic_signal"]},
        labels=labels,
        method="fraction",
    )
    assert pri == {"ped": 0.5, "sign_or_signal": 0.5}


def test_errors(case):
    mask, labels, probs = case
    with pytest.raises(ValueError, match="empty"):
        network_score(np.zeros_like(mask), 1, labels=labels)
    with pytest.raises(ValueError, match="shape"):
        network_score(mask[:3], 1, labels=labels)
    with pytest.raises(ValueError, match="boolean"):
        network_score(mask.astype(int), 1, labels=labels)
    with pytest.raises(ValueError, match="exactly one"):
        network_score(mask, 1, labels=labels, probs=probs)
    with pytest.raises(ValueError, match="needs probs"):
        class_priors(mask, NAMES, labels=labels)
    with pytest.raises(ValueError, match="unknown class"):
        class_priors(mask, NAMES, {"ped": "person"}, probs=probs)
    with pytest.raises(ValueError, match="out of range"):
        network_score(mask, 9, probs=probs)
