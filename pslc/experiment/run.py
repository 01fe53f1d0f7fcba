"""The experiment, stage by stage (each cached by content hash).

Stages and what their keys hash:

``network``            the training split, the training settings -> ERFNet checkpoint
``train-data``         the training split, the scene settings -> ground-truth observations
``weights``            train-data, the rules file, the learner settings -> learned weights
``predict-<cond>``     network, the test split, the scene settings, the condition ->
                       per-object network scores and the observations measured on the
                       network's prediction of the corrupted image
``infer-<cond>``       predict-<cond>, weights, both rule files, the prior settings ->
                       MAP values of ISTYPE with the rules alone and with the prior

Then the outputs are written from the stage results (always, they are cheap): CSV and
JSON of every number, the figures with their data, and the HTML report.
"""

from __future__ import annotations

import json
import os
import platform
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pslc.experiment.cache import Cache, code_hash, content_hash, file_hash
from pslc.experiment.config import ExperimentConfig, dump_yaml, parse_condition
from pslc.experiment.data import Split
from pslc.experiment.integrity import mark_failed, user_checkpoint
from pslc.scenes.classes import NAMES, PSL_CLASSES

MARKER = "experiment.json"
FORMAT = "pslc-experiment"
OUTPUT_CODE = "PSL608"

# the code each stage's result depends on (hashed into its key)
_SOLVE = ("pslc.ground", "pslc.backend", "pslc.model", "pslc.data", "pslc.pipeline",
          "pslc.experiment.psl")
CODE = {
    "network": ("pslc.vision", "pslc.scenes.generator", "pslc.experiment.network",
                "pslc.experiment.data"),
    "train-data": ("pslc.scenes", "pslc.experiment.measure", "pslc.experiment.data",
                   "pslc.experiment.psl"),
    "weights": ("pslc.learn", *_SOLVE),
    "predict": ("pslc.vision", "pslc.scenes", "pslc.experiment.measure",
                "pslc.experiment.network", "pslc.experiment.distributed"),
    "infer": (*_SOLVE, "pslc.experiment.distributed"),
}


# ------------------------------------------------------------------ output dir ----
def is_experiment_output(path: Path) -> bool:
    m = path / MARKER
    if not m.is_file():
        return False
    try:
        return json.loads(m.read_text(encoding="utf-8")).get("format") == FORMAT
    except (OSError, ValueError, AttributeError):
        return False


def check_output(path: Path, force: bool) -> None:
    """Refuse a non-empty folder that is not an earlier experiment output (unless force)."""
    from pslc.diagnostics import Diagnostic
    from pslc.errors import DataError

    if path.exists() and not path.is_dir():
        raise DataError(Diagnostic(OUTPUT_CODE, "output path exists and is not a directory",
                                   path=str(path)))
    if path.is_dir() and any(path.iterdir()) and not is_experiment_output(path) and not force:
        raise DataError(Diagnostic(
            OUTPUT_CODE, "output directory is not empty and is not an earlier experiment "
                         "output", path=str(path),
            help="choose another directory (or an earlier `pslc experiment` output), or pass "
                 "--force to write into it"))
    from pslc.outputs import check_creatable

    check_creatable(path, "output folder")  # under a file or in a read-only folder: PSL460


# ------------------------------------------------------------------ progress ----
def _progress_factory(quiet: bool):
    def bar(it, desc: str, total: int | None = None):
        if quiet:
            return it
        from pslc.progress import progress

        return progress(it, desc=desc, total=total)
    return bar


@dataclass
class Context:
    config: ExperimentConfig
    out: Path
    cache: Cache
    progress: Callable
    log: Callable[[str], None]
    quiet: bool = False
    timings: dict = field(default_factory=dict)
    train: Split | None = None
    test: Split | None = None
    _oracle_test: list | None = None
    prefetched: dict = field(default_factory=dict)  # stage results the executor computed (distributed.py)

    def oracle_test(self):
        """Oracle objects of the test frames (computed once, shared by every condition)."""
        if self._oracle_test is None:
            from pslc.experiment.measure import oracle

            frames = self.test.frames(self.progress)
            self._oracle_test = [oracle(f, self.config.scenes) for f in frames]
        return self._oracle_test


# --------------------------------------------------------------------- stages ----
def _device(cfg: ExperimentConfig) -> str:
    return cfg.runtime.device


def stage_network(ctx: Context):
    """The network: (predict function or None, key, info dict)."""
    cfg = ctx.config
    net = cfg.network
    if net.source == "predictions":
        from pslc.vision.predictions import PredictionSource

        root = Path(net.predictions)
        key = content_hash("predictions", str(root.resolve()))

        def predict_dir(cond: str, frames, rgbs):
            src = PredictionSource(root / cond, list(NAMES), resize=True)
            missing = src.missing([f.id for f in frames])
            if missing:
                from pslc.diagnostics import Diagnostic
                from pslc.errors import DataError

                raise DataError(Diagnostic("PSL611", f"{len(missing)} frame(s) of condition "
                                           f"{cond!r} have no prediction: "
                                           f"{', '.join(missing[:5])}", path=str(root / cond)))
            return [src.probabilities(f.id, f.shape) for f in frames]

        return predict_dir, key, {"source": "predictions", "path": str(root)}

    import torch

    from pslc.vision.checkpoint import load_checkpoint, save_checkpoint

    if cfg.runtime.num_threads:
        torch.set_num_threads(cfg.runtime.num_threads)      # restored by run_experiment
    scale = None
    if net.source == "checkpoint":
        path = Path(net.checkpoint)
        model, meta = user_checkpoint(path, load_checkpoint)
        key = content_hash("checkpoint", file_hash(path))
        info = {"source": "checkpoint", "path": str(path), "meta": _meta_summary(meta)}
    else:
        tt = net.train
        tc = tt.train_config(_device(cfg), cfg.runtime.num_threads)
        key = content_hash("network", code_hash(*CODE["network"]), ctx.train.identity(), tt,
                           tc.model_dump(mode="json", exclude={"device", "num_threads"}))

        def compute(folder: Path):
            from pslc.experiment.network import training_crops
            from pslc.vision.train import train_segmenter

            frames = ctx.train.frames(ctx.progress)
            images = [f.rgb for f in frames]
            labels = [f.labels13 for f in frames]
            if tt.crops:
                images, labels = training_crops(images, labels, tt.input_size,
                                                tt.crops_per_frame, tt.seed)
            else:                       # frames of several sizes: all to the input size
                from pslc.experiment.data import resize_frame

                if len({f.shape for f in frames}) > 1:
                    small = [resize_frame(f, tt.input_size) for f in frames]
                    images = [f.rgb for f in small]
                    labels = [f.labels13 for f in small]
                images, labels = np.stack(images), np.stack(labels)
            bar = None if ctx.quiet else _train_bar(tc, len(images))
            try:
                model, report = train_segmenter(images, labels, list(NAMES), tc,
                                                bar.update if bar is not None else None)
            finally:
                if bar is not None:
                    bar.close()
            save_checkpoint(folder / "erfnet.pt", model, list(NAMES), tuple(tc.input_size),
                            tc, report)
            frame = frames[0].shape
            s = 1.0 if tt.crops else tc.input_size[0] / frame[0]
            (folder / "network.json").write_text(json.dumps({"predict_scale": s}) + "\n")

        ctx.cache.run("network", key, compute, lambda f: None)
        folder = ctx.cache.folder("network", key)
        model, meta = load_checkpoint(folder / "erfnet.pt", device="cpu")
        scale = json.loads((folder / "network.json").read_text())["predict_scale"]
        info = {"source": "train", "checkpoint": str(folder / "erfnet.pt"),
                "meta": _meta_summary(meta), "crops": tt.crops}
    from pslc.experiment.network import predict_input
    from pslc.vision.train import predict_proba, resolve_device

    dev = resolve_device(cfg.runtime.device)
    model.to(dev)
    if list(getattr(model, "class_names", NAMES)) != list(NAMES):
        from pslc.diagnostics import Diagnostic
        from pslc.errors import DataError

        raise DataError(Diagnostic(
            "PSL751", f"the network's classes {model.class_names} are not the 13 group13 "
                      "classes the experiment needs", path=info.get("path")))
    trained = tuple(meta.get("input_size") or ()) or None
    info["predict_scale"] = scale

    def predict(cond: str, frames, rgbs):
        groups: dict = {}
        for i, f in enumerate(frames):
            groups.setdefault(f.shape, []).append(i)
        res: dict = {}
        for shape, idx in groups.items():
            size = predict_input(shape, net.predict_size, scale, trained)
            probs = predict_proba(model, np.stack([rgbs[i] for i in idx]),
                                  batch_size=net.batch_size, device=dev, input_size=size)
            for i, p in zip(idx, probs):
                res[i] = p
        return [res[i] for i in range(len(frames))]

    info["predict_size"] = list(net.predict_size) if net.predict_size else None
    return predict, key, info


class _TrainBar:
    """Training progress in optimiser steps (the budget's unit)."""

    def __init__(self, bar):
        self.bar = bar

    def update(self, p) -> None:
        self.bar.update(1)
        self.bar.set_postfix(epoch=p.epoch + 1, loss=f"{p.loss:.3f}", refresh=False)

    def close(self) -> None:
        self.bar.close()


def _train_bar(tc, n_samples: int) -> _TrainBar:
    import math

    from pslc.progress import progress

    planned = (tc.epochs + tc.encoder_epochs) * math.ceil(n_samples / tc.batch_size)
    total = min(planned, tc.max_steps) if tc.max_steps else planned
    return _TrainBar(progress(total=total, desc="train network", unit="step"))


def _meta_summary(meta: dict) -> dict:
    rep = meta.get("report") or {}
    return {"n_classes": meta.get("n_classes"), "width": meta.get("width"),
            "input_size": meta.get("input_size"), "steps": rep.get("steps"),
            "epochs_completed": rep.get("epochs_completed"), "seconds": rep.get("seconds"),
            "stopped_early": rep.get("stopped_early"), "n_params": rep.get("n_params"),
            "device": rep.get("device"),
            "final_loss": (rep.get("epoch_losses") or [None])[-1],
            "epoch_losses": rep.get("epoch_losses")}


def stage_train_data(ctx: Context):
    """Ground-truth observations of the training split (a PSL data directory)."""
    from pslc.experiment.measure import features, oracle
    from pslc.experiment.psl import Rows
    from pslc.scenes.segmentation import ground_truth

    cfg = ctx.config
    key = content_hash("train-data", code_hash(*CODE["train-data"]), ctx.train.identity(),
                       cfg.scenes)

    def compute(folder: Path):
        rows = Rows.empty()
        frames = ctx.train.frames(ctx.progress)
        for f in ctx.progress(frames, "train observations"):
            of = oracle(f, cfg.scenes)
            feats = features(of, f.rgb, ground_truth(f.labels13), cfg.scenes)
            rows.add_frame(f.id, of.objects, feats)
        rows.write(folder)
        counts = {c: sum(1 for r in rows.truth if r[1] == c and r[3] > 0.5) for c in PSL_CLASSES}
        (folder / "counts.json").write_text(json.dumps({"frames": len(frames),
                                                        "objects": counts}) + "\n")
        return rows

    def load(folder: Path):
        from pslc.experiment.psl import Rows as R

        return R.read(folder)

    rows = ctx.cache.run("train-data", key, compute, load)
    counts = json.loads((ctx.cache.folder("train-data", key) / "counts.json").read_text())
    return rows, key, counts


def _rules_hash(name: str) -> str:
    from pslc.experiment.psl import rule_path

    return file_hash(rule_path(name))


def stage_weights(ctx: Context, rows, train_key: str):
    """Learned weights of the rules-alone model (JSON)."""
    from pslc.experiment.learning import learn_weights
    from pslc.experiment.psl import load_model

    cfg = ctx.config
    model = load_model(cfg.rules.rules)
    key = content_hash("weights", code_hash(*CODE["weights"]), train_key,
                       _rules_hash(cfg.rules.rules), cfg.learn, cfg.rules.learn)

    def compute(folder: Path):
        initial = [np.nan if r.weight is None else float(r.weight) for r in model.rules]
        if cfg.rules.learn:
            data = learn_weights(model, rows.database(truth=True), cfg.learn, ctx.quiet)
        else:
            data = {"weights": _nan_list(initial), "initial": _nan_list(initial),
                    "backend": "none (rules.learn: false)", "method": None, "steps": 0,
                    "seconds": 0.0, "history": [], "discarded": [False] * len(initial),
                    "learned_text": model.source.text}
        data["rules"] = [model.rule_text(r) for r in model.rules]
        (folder / "weights.json").write_text(json.dumps(data, indent=1) + "\n")
        return data

    def load(folder: Path):
        return json.loads((folder / "weights.json").read_text())

    data = ctx.cache.run("weights", key, compute, load)
    return model, np.array([np.nan if w is None else w for w in data["weights"]]), key, data


def _nan_list(a) -> list:
    return [None if (w is None or (isinstance(w, float) and np.isnan(w))) else float(w)
            for w in np.asarray(a, dtype=np.float64).tolist()]


def _corrupted(ctx: Context, cond: str, frames) -> list[np.ndarray]:
    corr, sev = parse_condition(cond)
    if corr == "clean":
        return [f.rgb for f in frames]
    from pslc.scenes.corruptions import corrupt
    from pslc.scenes.pipeline import Corruption

    c = Corruption(corr, sev, ctx.config.conditions.seed, ctx.config.conditions.frost_dir)
    return [corrupt(f.rgb, corr, sev, seed=c.frame_seed(f.id), frost_dir=c.frost_dir,
                    path=f.source) for f in frames]


OBJECT_FIELDS = ("image", "object", "true_class", "pixels")


def predict_key(ctx: Context, cond: str, net_key: str) -> str:
    cfg = ctx.config
    return content_hash("predict", code_hash(*CODE["predict"]), net_key, ctx.test.identity(),
                        cfg.scenes, cond, cfg.conditions.seed, cfg.conditions.frost_dir)


def stage_predict(ctx: Context, cond: str, predict, net_key: str):
    """Per-object network scores and observations on the network's prediction."""
    from pslc.experiment.distributed import predict_condition
    from pslc.experiment.psl import Rows

    key = predict_key(ctx, cond, net_key)

    def compute(folder: Path):
        rows, records, conf = predict_condition(ctx, cond, predict, _corrupted)
        rows.write(folder / "data")
        np.save(folder / "confusion.npy", conf)
        (folder / "objects.json").write_text(json.dumps(records) + "\n")
        return rows, records, conf

    def load(folder: Path):
        return (Rows.read(folder / "data"),
                json.loads((folder / "objects.json").read_text()),
                np.load(folder / "confusion.npy"))

    rows, records, conf = ctx.cache.run(f"predict-{cond}", key, compute, load)
    return rows, records, conf, key


def prior_rows(records: list[dict], method: str) -> list[tuple[str, str, str, float]]:
    """PRIOR(object, class, image) atoms from the network's scores of each object:
    ``fraction``: the fraction of its pixels predicted as the class (the network score);
    ``mean``: its mean predicted probability of the class."""
    from pslc.experiment.psl import clip_unit

    col = "network" if method == "fraction" else "prob"
    return [(r["object"], c, r["image"], clip_unit(r[f"{col}_{c}"])) for r in records
            for c in PSL_CLASSES]


def infer_key(ctx: Context, pred_key: str, weights_key: str) -> str:
    cfg = ctx.config
    return content_hash("infer", code_hash(*CODE["infer"]), pred_key, weights_key,
                        _rules_hash(cfg.rules.rules), _rules_hash(cfg.rules.prior_rules),
                        cfg.rules.prior_weight, cfg.rules.prior_method)


def stage_infer(ctx: Context, cond: str, rows, records, pred_key: str, models,
                weights_key: str):
    """MAP values of ISTYPE: rules alone and rules + prior."""
    from pslc.experiment.distributed import map_values

    cfg = ctx.config
    key = infer_key(ctx, pred_key, weights_key)

    def compute(folder: Path):
        out = {}
        rows.prior = prior_rows(records, cfg.rules.prior_method)
        r, p = map_values(ctx, cond, rows, models)
        for (o, c, i), v in r.items():
            out.setdefault(f"{i}\t{o}", {})[f"rules_{c}"] = round(v, 6)
        for (o, c, i), v in p.items():
            out.setdefault(f"{i}\t{o}", {})[f"combined_{c}"] = round(v, 6)
        (folder / "map.json").write_text(json.dumps(out) + "\n")
        return out

    def load(folder: Path):
        return json.loads((folder / "map.json").read_text())

    return ctx.cache.run(f"infer-{cond}", key, compute, load)


# ------------------------------------------------------------------------ main ----
@dataclass
class ExperimentResult:
    out: Path
    records: list[dict]
    summary: dict
    cache: Cache
    seconds: float


def run_experiment(config: ExperimentConfig, out: str | Path, *, resume: bool = False,
                   force: bool = False, quiet: bool = False,
                   log: Callable[[str], None] | None = None) -> ExperimentResult:
    """Run the whole experiment into ``out`` (see the module doc for the stages)."""
    torch = None
    if config.network.source != "predictions":
        import torch  # needed anyway; its thread count is restored below
    threads = torch.get_num_threads() if torch is not None else None
    try:
        return _run(config, out, resume, force, quiet, log)
    except BaseException as e:
        mark_failed(Path(out) / MARKER, e)
        raise
    finally:
        if torch is not None:
            torch.set_num_threads(threads)


def _run(config: ExperimentConfig, out: str | Path, resume: bool, force: bool, quiet: bool,
         log: Callable[[str], None] | None) -> ExperimentResult:
    from pslc.experiment import outputs

    t_start = time.perf_counter()
    out = Path(out)
    check_output(out, force)
    out.mkdir(parents=True, exist_ok=True)
    cache_dir = Path(config.runtime.cache_dir) if config.runtime.cache_dir else out / "cache"
    log = log or (lambda s: None)
    cache = Cache(cache_dir, reuse=resume, log=log)
    ctx = Context(config, out, cache, _progress_factory(quiet), log, quiet)
    ctx.train = Split("train", config.data.train)
    ctx.test = Split("test", config.data.test)
    # a marker first, so that an interrupted run's folder is recognised (and resumable)
    _write_marker(out, config, status="running")

    t = time.perf_counter()
    predict, net_key, net_info = stage_network(ctx)
    ctx.timings["network"] = time.perf_counter() - t
    log(f"network: {net_info['source']} ({ctx.timings['network']:.1f} s)")

    t = time.perf_counter()
    rows, train_key, train_counts = stage_train_data(ctx)
    ctx.timings["train-data"] = time.perf_counter() - t

    t = time.perf_counter()
    m_rules, w_rules, weights_key, weights = stage_weights(ctx, rows, train_key)
    ctx.timings["weights"] = time.perf_counter() - t
    log(f"weights: {weights['backend']} ({ctx.timings['weights']:.1f} s)")

    from pslc.experiment.psl import load_model, transfer_weights

    m_prior = load_model(config.rules.prior_rules, prior=True)
    w_prior = transfer_weights(m_rules, w_rules, m_prior, config.rules.prior_weight)
    models = ((m_rules, w_rules), (m_prior, w_prior))

    records: list[dict] = []
    confusions: dict[str, np.ndarray] = {}
    conds = config.conditions.names()
    from pslc.experiment.distributed import run_conditions  # in this process, or on the executor

    stages = {"predict": lambda c, cond: stage_predict(c, cond, predict, net_key),
              "infer": lambda c, cond, rows, recs, pk: stage_infer(c, cond, rows, recs, pk, models, weights_key),
              "predict_key": lambda c, cond: predict_key(c, cond, net_key),
              "infer_key": lambda c, pk: infer_key(c, pk, weights_key),
              "corrupted": _corrupted, "prior_rows": prior_rows, "models": models}
    for cond, (crows, recs, conf, pred_key, mapv) in zip(conds, run_conditions(ctx, conds, predict, stages)):
        corr, sev = parse_condition(cond)
        for rec in recs:
            r = dict(rec)
            r.update(mapv.get(f"{rec['image']}\t{rec['object']}", {}))
            records.append({"condition": cond, "corruption": corr, "severity": sev, **r})
        confusions[cond] = conf
    t_pred, t_inf = ctx.timings["predict"], ctx.timings["infer"]
    log(f"conditions: {len(conds)} (predict {t_pred:.1f} s, inference {t_inf:.1f} s)")

    t = time.perf_counter()
    ctx.timings["total"] = t - t_start          # provisional: before the outputs
    info = {"network": net_info, "train_objects": train_counts, "weights": weights,
            "prior_weights": _nan_list(w_prior),
            "prior_rules": [m_prior.rule_text(r) for r in m_prior.rules],
            "test_frames": len(ctx.test.ids()), "train_frames": len(ctx.train.ids())}
    from pslc.experiment import examples

    info["examples"] = examples.for_run(ctx, predict, _corrupted, records,
                                          out / "figures" / "examples")
    summary = outputs.write_all(out, config, records, confusions, info, cache, ctx.timings)
    ctx.timings["outputs"] = time.perf_counter() - t
    seconds = time.perf_counter() - t_start
    ctx.timings["total"] = seconds
    _write_marker(out, config, status="complete", timings=ctx.timings, cache=cache,
                  summary=summary)
    log(f"done in {seconds:.1f} s: {out / 'report.html'}")
    return ExperimentResult(out, records, summary, cache, seconds)


def _write_marker(out: Path, config: ExperimentConfig, status: str, timings: dict | None = None,
                  cache: Cache | None = None, summary: dict | None = None) -> None:
    import pslc

    data = {"format": FORMAT, "version": 1, "status": status, "name": config.name,
            "config_hash": content_hash(config), "pslc": pslc.__version__,
            "python": platform.python_version(), "machine": platform.machine(),
            "cpus": os.cpu_count()}
    if timings:
        data["timings_s"] = {k: round(v, 2) for k, v in timings.items()}
    if cache is not None:
        data["stages"] = cache.summary()
        data["stages_cached"] = cache.hits()
        data["stages_computed"] = cache.misses()
    if summary is not None:
        data["claims"] = summary.get("claims")
    from pslc.outputs import write_atomic

    write_atomic(out / MARKER, json.dumps(data, indent=1) + "\n", what="experiment marker")
    write_atomic(out / "config.yaml", dump_yaml(config), what="experiment config")
