"""The experiment's configuration: one validated pydantic model, read from YAML.

Every key has a default, so ``pslc experiment`` with no file runs the default
experiment; ``--quick`` starts from :meth:`ExperimentConfig.quick` instead. A file
holds any subset of the keys and is merged over the chosen base (nested mappings
key by key). Unknown keys and bad values are errors that name the key
(:class:`~pslc.errors.ConfigError`, code PSL750).

``configs/experiment.yaml`` and ``configs/experiment-quick.yaml`` write the two
presets out in full (a test checks that they equal these defaults).
"""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from pslc.experiment.through_rules import ThroughRulesConfig
from pslc.learn.config import LearnConfig
from pslc.scenes.config import SceneConfig

CONFIG_CODE = "PSL750"
"""Diagnostic code of an invalid experiment configuration."""

CORRUPTIONS = ("brightness", "fog", "frost", "snow")
SOURCES = ("generated", "a2d2", "cityscapes", "camvid", "generic")


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class SplitConfig(_Strict):
    """Where the frames of one split come from."""

    source: Literal["generated", "a2d2", "cityscapes", "camvid", "generic"] = Field(
        "generated", description="Data-set adapter (pslc.scenes.adapters): generated street "
                                 "scenes by default, or a labelled data set under `path`.")
    path: str | None = Field(
        None, description="Root folder of the data set (not used for generated scenes). "
                          "Relative paths are relative to the configuration file.")
    count: int | None = Field(
        None, ge=1, description="Generated: number of scenes (required). Data sets: use only "
                                "the first `count` frames (null: all).")
    seed: int = Field(0, description="Generated: seed of the scene set (train and test must "
                                     "differ, so that no test scene was seen in training).")
    size: tuple[int, int] | None = Field(
        None, description="(height, width) the frames are rendered at (generated) or resized "
                          "to (data sets; null keeps their size). Objects, features and "
                          "corruptions are measured at this size.")
    options: dict[str, Any] = Field(
        default_factory=dict, description="Adapter options (e.g. `geometry` for A2D2, "
                                          "`classmap` for generic).")

    @field_validator("size")
    @classmethod
    def _size(cls, value: tuple[int, int] | None) -> tuple[int, int] | None:
        if value is not None and (value[0] < 32 or value[1] < 32):
            raise ValueError("size must be at least 32x32 (corruptions need it)")
        return value

    @model_validator(mode="after")
    def _generated_needs_count(self) -> SplitConfig:
        if self.source == "generated" and self.count is None:
            raise ValueError("generated scenes need `count`")
        if self.source != "generated" and not self.path:
            raise ValueError(f"source {self.source!r} needs `path`")
        return self


class DataConfig(_Strict):
    """The training split (network and rule weights) and the test split (evaluation)."""

    train: SplitConfig = Field(default_factory=lambda: SplitConfig(
        count=200, seed=0, size=(256, 512)))
    test: SplitConfig = Field(default_factory=lambda: SplitConfig(
        count=60, seed=1, size=(256, 512)))
    val: SplitConfig | None = Field(
        None, description="Validation split for the network's model selection (resumable "
                          "training: validated every epoch, the best step kept; null: none).")


class NetworkTrainConfig(_Strict):
    """ERFNet training (pslc.vision.train.TrainConfig; unlisted fields keep its defaults)."""

    epochs: int = Field(60, ge=1, description="Planned epochs (`max_steps` may stop earlier).")
    batch_size: int = Field(8, ge=1)
    lr: float = Field(2e-3, gt=0,
                      description="Adam learning rate (the paper's recipe has 5e-4 for 200 "
                                  "epochs; a few CPU minutes need a larger one).")
    input_size: tuple[int, int] = Field(
        (128, 256), description="Network input (height, width) in training, multiples of 8.")
    crops: bool = Field(
        True, description="Train on crops of `input_size` cut from the frames at their own "
                          "resolution (half of them centred on a pedestrian, sign or signal) "
                          "and predict at the frames' resolution; false: whole frames resized "
                          "to `input_size` for training and prediction. ERFNet has no skip "
                          "connections: at half resolution the small objects vanish.")
    crops_per_frame: int = Field(2, ge=1, le=16, description="Crops cut from each frame.")
    width: float = Field(0.5, gt=0, le=1.0,
                         description="ERFNet channel multiplier (1.0 = the paper's network; "
                                     "0.5 learns much more within a CPU budget).")
    max_steps: int | None = Field(
        1200, ge=1, description="Budget of training in optimiser steps (null: all the planned "
                                "epochs). Steps, not seconds: the network is the same on a busy "
                                "machine as on a quiet one (1,200 steps take about 9.5 minutes "
                                "on a quiet 2-core machine; 700 left the traffic signal at IoU "
                                "0.02, below the quality gate).")
    poly_by: Literal["epoch", "step"] = Field(
        "step", description="Poly learning-rate decay over the epochs, or over the steps of "
                            "the budget (reaching ~0 at its end).")
    @model_validator(mode="before")
    @classmethod
    def _no_time_budget(cls, values: Any) -> Any:
        if isinstance(values, dict) and "max_seconds" in values:
            raise ValueError("`max_seconds` was removed: training is budgeted in optimiser steps "
                             "(`max_steps`), so that the network does not depend on how busy the "
                             "machine is; 1,200 steps take about 9.5 minutes on a quiet 2-core machine")
        return values

    class_weight_c: float = Field(
        1.02, gt=1.0, description="c of the class weights 1/ln(c + p_k) (ERFNet: 1.10); "
                                  "smaller weighs the rare object classes more.")
    seed: int = 0
    resumable: bool = Field(
        False, description="Train with pslc.vision.resumable: whole frames resized to "
                           "`input_size`, `max_steps` steps, the state saved every 10 steps "
                           "in the cache (`network-run-<key>`) and continued when the "
                           "experiment is run again; validated on `data.val` every epoch, "
                           "the best step kept (`pslc docs experiment`, \"Resumable training\").")
    state_from: str | None = Field(
        None, description="Resumable: a training folder of benchmarks/train_camvid.py (or "
                          "another cache's `network-run-<key>`) holding the same run; its "
                          "identity is checked (PSL752), it is copied into the cache and "
                          "continued there (not part of the run's identity).")

    @model_validator(mode="after")
    def _resumable(self) -> NetworkTrainConfig:
        if self.resumable and (self.crops or self.max_steps is None):
            raise ValueError("resumable training needs `crops: false` and `max_steps`")
        if self.state_from and not self.resumable:
            raise ValueError("`state_from` needs `resumable: true`")
        return self

    def train_config(self, device: str, num_threads: int | None):
        from pslc.vision.train import TrainConfig

        return TrainConfig(epochs=self.epochs, batch_size=self.batch_size, lr=self.lr,
                           input_size=self.input_size, width=self.width,
                           max_steps=self.max_steps, poly_by=self.poly_by, seed=self.seed,
                           class_weight_c=self.class_weight_c, device=device,
                           num_threads=num_threads)


class QualityGate(_Strict):
    """The least the network must reach on the clean test split for the run to count.

    Below it the run still writes every output, but says so on stderr and in a red box at
    the top of the report, and ``pslc experiment`` exits with code 3 unless
    ``--allow-weak-network`` is given: rules compared with a network that learned nothing
    say nothing about the paper's claim."""

    min_miou: float | None = Field(0.40, ge=0, le=1,
                                   description="Least clean mIoU (null: not checked).")
    min_object_iou: float | None = Field(
        0.10, ge=0, le=1, description="Least clean IoU of each object class the rules reason "
                                      "about (pedestrian, traffic sign, traffic signal; null: "
                                      "not checked).")
    object_classes: tuple[Literal["ped", "tr_sign", "tr_signal"], ...] = Field(
        ("ped", "tr_sign", "tr_signal"),
        description="The object classes `min_object_iou` checks (CamVid has no separate "
                    "traffic signal: its configuration checks ped and tr_sign).")


class NetworkConfig(_Strict):
    """The segmentation network whose predictions are evaluated."""

    source: Literal["train", "checkpoint", "predictions"] = Field(
        "train", description="train: an ERFNet trained on the training split (cached by "
                             "content hash); checkpoint: load `checkpoint`; predictions: "
                             "another network's outputs on disk under `predictions`.")
    checkpoint: str | None = Field(None, description="ERFNet checkpoint file (source: checkpoint).")
    predictions: str | None = Field(
        None, description="Folder with one sub-folder per condition (`clean`, `fog-3`, ...) "
                          "holding `<frame id>.npy` probabilities or `.png` label maps "
                          "(source: predictions; see pslc.vision.predictions).")
    train: NetworkTrainConfig = Field(default_factory=NetworkTrainConfig)
    train_through_rules: ThroughRulesConfig = Field(
        default_factory=ThroughRulesConfig,
        description="Fine-tune the network through the rules + prior model (loss: map | energy | "
                    "segmentation (the control) | off; pslc.experiment.through_rules, `pslc docs torch`).")
    quality: QualityGate = Field(default_factory=QualityGate)
    batch_size: int = Field(8, ge=1, description="Images per forward pass at prediction.")
    predict_size: tuple[int, int] | None = Field(
        None, description="Network input (height, width) at prediction, multiples of 8 "
                          "(null: the frame's size for a network trained on crops, else the "
                          "training input size).")

    @field_validator("predict_size")
    @classmethod
    def _mult8(cls, value: tuple[int, int] | None) -> tuple[int, int] | None:
        if value is not None and (value[0] < 8 or value[1] < 8 or value[0] % 8 or value[1] % 8):
            raise ValueError("predict_size must be positive multiples of 8")
        return value

    @model_validator(mode="after")
    def _paths(self) -> NetworkConfig:
        if self.source == "checkpoint" and not self.checkpoint:
            raise ValueError("source 'checkpoint' needs `checkpoint`")
        if self.source == "predictions" and not self.predictions:
            raise ValueError("source 'predictions' needs `predictions`")
        if self.source == "predictions" and self.train_through_rules.loss != "off":
            raise ValueError("train_through_rules needs a network to fine-tune (source train or "
                             "checkpoint), not predictions on disk")
        return self


class RulesConfig(_Strict):
    """The two PSL models: the rules alone, and the rules with the network's prior."""

    rules: str = Field("paper", description="Rule file of the rules-alone model: `paper`, "
                                            "`cleaned` (rules/street/) or a path.")
    prior_rules: str = Field("prior", description="Rule file of the rules + prior model: "
                                                  "`prior` (rules/street/prior.psl) or a path.")
    learn: bool = Field(True, description="Learn the rule weights on the training split (with "
                                          "ground-truth observations); false keeps the file's.")
    prior_weight: float = Field(
        1.0, ge=0, description="Weight of the rule PRIOR(O, C, I) >> ISTYPE(O, C, I) (not "
                               "learned: the training split has no network outputs on "
                               "unseen images). The paper's rules keep their learned weights.")
    prior_method: Literal["fraction", "mean"] = Field(
        "fraction", description="PRIOR(o, c) = the fraction of the object's pixels the "
                                "network predicts as c (its network score, as the paper) or "
                                "its mean predicted probability of c.")


class ConditionsConfig(_Strict):
    """The test conditions: clean, and every corruption at every severity."""

    corruptions: tuple[Literal["brightness", "fog", "frost", "snow"], ...] = Field(
        CORRUPTIONS, description="Corruptions (Michaelis et al.), applied to the test images.")
    severities: tuple[int, ...] = Field((1, 2, 3, 4, 5), description="Severities 1..5.")
    seed: int = Field(0, description="Seed of the corruptions' random draws (per frame).")
    frost_dir: str | None = Field(None, description="Ice photos for frost (default: procedural).")

    @field_validator("severities")
    @classmethod
    def _sev(cls, value: tuple[int, ...]) -> tuple[int, ...]:
        if not value or any(not 1 <= s <= 5 for s in value) or len(set(value)) != len(value):
            raise ValueError("severities must be distinct integers in 1..5")
        return tuple(sorted(value))

    @field_validator("corruptions")
    @classmethod
    def _corr(cls, value: tuple[str, ...]) -> tuple[str, ...]:
        if len(set(value)) != len(value):
            raise ValueError("corruptions must be distinct")
        return value

    def names(self) -> list[str]:
        """Condition names in order: ``clean``, then ``<corruption>-<severity>``."""
        return ["clean"] + [f"{c}-{s}" for c in self.corruptions for s in self.severities]


class FiguresConfig(_Strict):
    """What the figures show."""

    histograms: tuple[str, ...] = Field(
        ("clean", "brightness-5"),
        description="Conditions of the score histograms (the paper: clean and brightness-5).")
    bins: int = Field(20, ge=2, le=200, description="Histogram bins over [0, 1].")
    dpi: int = Field(90, ge=30, le=300)


class RuntimeConfig(_Strict):
    """Where and how it runs."""

    device: str = Field("auto", description="auto (CUDA when present), cpu or cuda[:N].")
    num_threads: int | None = Field(
        1, ge=1, description="torch threads (1 is fastest on a busy 2-core machine).")
    cache_dir: str | None = Field(
        None, description="Cache of intermediate results (default: OUTDIR/cache).")
    executor: Literal["local", "ray"] = Field(
        "local", description="Where the per-condition stages (corrupt, predict, features, infer) run: "
                             "local processes or a Ray cluster (`pslc docs scale`); results are the same.")
    workers: int = Field(1, ge=1, le=256, description="Local worker processes (executor local; 1: in this "
                                                      "process, as before).")
    address: str | None = Field(None, description="The Ray cluster (executor ray; None: RAY_ADDRESS or a "
                                                  "new local one).")

    @field_validator("device")
    @classmethod
    def _device(cls, value: str) -> str:
        if value not in ("auto", "cpu") and not value.startswith("cuda"):
            raise ValueError(f"device must be auto, cpu or cuda[:N], got {value!r}")
        return value


class ExperimentConfig(_Strict):
    """The whole experiment (see docs/experiment.md)."""

    name: str = Field("default", description="Label shown in the report.")
    data: DataConfig = Field(default_factory=DataConfig)
    network: NetworkConfig = Field(default_factory=NetworkConfig)
    rules: RulesConfig = Field(default_factory=RulesConfig)
    learn: LearnConfig = Field(
        default_factory=LearnConfig,
        description="Weight learning (pslc.learn.LearnConfig): method mle (MaxLikelihoodMPE, "
                    "the reference 2.x default), steps, step_size, ...")
    scenes: SceneConfig = Field(default_factory=SceneConfig)
    conditions: ConditionsConfig = Field(default_factory=ConditionsConfig)
    figures: FiguresConfig = Field(default_factory=FiguresConfig)
    runtime: RuntimeConfig = Field(default_factory=RuntimeConfig)

    @model_validator(mode="after")
    def _histograms_known(self) -> ExperimentConfig:
        names = set(self.conditions.names())
        bad = [h for h in self.figures.histograms if h not in names]
        if bad:
            raise ValueError(f"figures.histograms: unknown condition(s) {bad} "
                             f"(known: clean, <corruption>-<severity>)")
        return self

    @classmethod
    def quick(cls) -> ExperimentConfig:
        """The ``--quick`` preset (what CI runs, about 2 minutes on 2 cores)."""
        return cls.model_validate(QUICK_OVERRIDES)


QUICK_OVERRIDES: dict[str, Any] = {
    "name": "quick",
    "data": {"train": {"source": "generated", "count": 40, "seed": 0, "size": [256, 512]},
             "test": {"source": "generated", "count": 6, "seed": 1, "size": [256, 512]}},
    "network": {"train": {"epochs": 30, "input_size": [128, 256], "width": 0.25,
                          "max_steps": 300},
                "quality": {"min_miou": 0.06, "min_object_iou": None}},
    "learn": {"method": "mle", "steps": 10},
}
"""What ``--quick`` changes: 40 training and 6 test scenes, a quarter-width ERFNet
trained for 300 steps (30 epochs), 10 learning steps. Its quality gate only catches a
network that learned nothing (clean mIoU 0.06; predicting one class everywhere gives about
0.03): such a small network does not separate the three object classes (it reaches mIoU 0.09),
so the quick run tests the pipeline, not the paper's claim. All 4 corruptions x 5 severities run."""


def merge(base: dict[str, Any], over: dict[str, Any]) -> dict[str, Any]:
    """``over`` merged into ``base``: nested mappings key by key, anything else replaced."""
    out = copy.deepcopy(base)
    for k, v in over.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def _error(message: str, path: str | None, notes: tuple[str, ...] = (), help: str | None = None):
    from pslc.diagnostics import Diagnostic
    from pslc.errors import ConfigError

    return ConfigError(Diagnostic(CONFIG_CODE, message, path=path, notes=notes,
                                  help=help or "`pslc docs experiment` lists every key"))


def _loc(err: dict) -> str:
    parts = [str(x) for x in err["loc"] if not str(x).startswith("function-")]
    return ".".join(parts) or "(top level)"


def validate(data: dict[str, Any], path: str | None = None) -> ExperimentConfig:
    """Validate a mapping, raising PSL750 that names the first bad key."""
    try:
        return ExperimentConfig.model_validate(data)
    except ValidationError as e:
        msgs = []
        for err in e.errors():
            msg = err["msg"]
            if err["type"] == "extra_forbidden":
                msg = "unknown key"
            msgs.append(f"{_loc(err)}: {msg}")
        raise _error(f"invalid experiment configuration: {msgs[0]}", path,
                     tuple(msgs[1:])) from None


def _absolute(data: dict[str, Any], root: Path) -> dict[str, Any]:
    """Relative paths in a configuration file are relative to the file."""
    out = copy.deepcopy(data)

    def fix(d: dict, key: str) -> None:
        v = d.get(key)
        if isinstance(v, str) and v and not Path(v).expanduser().is_absolute():
            d[key] = str((root / v).resolve())
        elif isinstance(v, str):
            d[key] = str(Path(v).expanduser())

    for split in ("train", "test", "val"):
        s = (out.get("data") or {}).get(split)
        if isinstance(s, dict):
            fix(s, "path")
            opts = s.get("options")
            if isinstance(opts, dict):
                for k in ("classmap", "class_list", "cams_lidars"):
                    fix(opts, k)
    net = out.get("network")
    if isinstance(net, dict):
        fix(net, "checkpoint")
        fix(net, "predictions")
        if isinstance(net.get("train"), dict):
            fix(net["train"], "state_from")
    rules = out.get("rules")
    if isinstance(rules, dict):
        for k in ("rules", "prior_rules"):
            v = rules.get(k)
            if isinstance(v, str) and (v.endswith(".psl") or "/" in v):
                fix(rules, k)
    cond = out.get("conditions")
    if isinstance(cond, dict):
        fix(cond, "frost_dir")
    rt = out.get("runtime")
    if isinstance(rt, dict):
        fix(rt, "cache_dir")
    return out


def load_config(path: str | Path | None = None, quick: bool = False) -> ExperimentConfig:
    """The configuration: the default (or quick) preset, with a YAML file merged over it.

    Raises:
        ConfigError: PSL750 for an unreadable or unparsable file, a file that is not a
            mapping, an unknown key or a bad value (the message names the key).
    """
    base = ExperimentConfig.quick() if quick else ExperimentConfig()
    if path is None:
        return base
    p = Path(path)
    from pslc.textio import not_a_regular_file

    kind = not_a_regular_file(p)
    if kind not in (None, "missing"):  # a FIFO would block, /dev/zero never end
        raise _error(f"cannot read configuration: `{p}` is {kind}, not a file", str(p))
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as e:
        raise _error(f"cannot read configuration: {e.strerror or e}", str(p)) from None
    except UnicodeDecodeError as e:
        raise _error(f"cannot read configuration: not UTF-8 text (byte {e.start})", str(p)) from None
    import yaml

    from pslc.textio import StructuredError, load_yaml

    try:
        data = load_yaml(text)  # strict: duplicate keys, deep nesting are errors too
    except StructuredError as e:
        raise _error(f"configuration is not valid YAML (line {e.line}): {e.msg}", str(p)) from None
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f" (line {mark.line + 1})" if mark is not None else ""
        raise _error(f"configuration is not valid YAML{where}: "
                     f"{getattr(e, 'problem', None) or e}", str(p)) from None
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise _error("configuration must be a mapping of keys", str(p))
    data = _absolute(data, p.resolve().parent)
    merged = merge(base.model_dump(mode="json"), data)
    return validate(merged, str(p))


def dump_yaml(config: ExperimentConfig, own_keys_only: bool = False) -> str:
    """The configuration as YAML (every key).

    ``own_keys_only`` writes ``learn`` and ``scenes`` (the settings of pslc.learn and
    pslc.scenes, documented there) only where they differ from their defaults, as the
    preset files in ``configs/`` do.
    """
    import yaml

    data = config.model_dump(mode="json")
    if own_keys_only:
        from pslc.learn.config import LearnConfig

        for key, default in (("learn", LearnConfig()), ("scenes", SceneConfig())):
            data[key] = _diff(data[key], default.model_dump(mode="json"))
        data["learn"].setdefault("method", config.learn.method)
    return yaml.safe_dump(data, sort_keys=False, default_flow_style=False, width=100)


def _diff(value: dict, default: dict) -> dict:
    out = {}
    for k, v in value.items():
        d = default.get(k)
        if isinstance(v, dict) and isinstance(d, dict):
            sub = _diff(v, d)
            if sub:
                out[k] = sub
        elif v != d:
            out[k] = v
    return out


_PRESET_HEADERS = {
    "experiment.yaml": """\
# The default experiment (`pslc experiment`, or `pslc experiment configs/experiment.yaml`):
# every key of its own with its default value; `learn` (pslc.learn.LearnConfig) and
# `scenes` (pslc.scenes.config.SceneConfig, docs/scenes.md) list only what differs from
# their defaults. A configuration file may hold any subset of the keys; the rest keep
# their defaults. See docs/experiment.md for every key.
# Generated by `python -m pslc.experiment.config configs/`; a test checks it is current.
""",
    "experiment-quick.yaml": """\
# The quick preset (`pslc experiment --quick`): what CI runs, about a minute on 2 cores.
# Few scenes and a quarter-width network trained for 45 s, but every corruption at
# every severity. `pslc experiment FILE --quick` merges FILE over this preset.
# Generated by `python -m pslc.experiment.config configs/`; a test checks it is current.
""",
}


def write_presets(folder: str | Path) -> list[Path]:
    """Write ``experiment.yaml`` and ``experiment-quick.yaml`` (the two presets) to ``folder``."""
    out = []
    for name, cfg in (("experiment.yaml", ExperimentConfig()),
                      ("experiment-quick.yaml", ExperimentConfig.quick())):
        p = Path(folder) / name
        p.write_text(_PRESET_HEADERS[name] + dump_yaml(cfg, own_keys_only=True),
                     encoding="utf-8")
        out.append(p)
    return out


if __name__ == "__main__":  # pragma: no cover
    import sys

    for p in write_presets(sys.argv[1] if len(sys.argv) > 1 else "configs"):
        print(p)


def parse_condition(name: str) -> tuple[str, int]:
    """``clean`` -> ("clean", 0); ``fog-3`` -> ("fog", 3)."""
    if name == "clean":
        return "clean", 0
    corr, sev = name.rsplit("-", 1)
    return corr, int(sev)
