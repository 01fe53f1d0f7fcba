"""A data set -> a PSL data directory: load, corrupt, objects, depth, features, write.

:func:`process_frame` does one frame; :func:`extract` runs a whole source with
progress, ``keep_going`` error collection, overlays and the writer.
"""

from __future__ import annotations

import zlib
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pslc.diagnostics import Diagnostic
from pslc.errors import DataError, PslcError
from pslc.scenes.config import SceneConfig
from pslc.scenes.depth import make_depth_provider
from pslc.scenes.features import FrameResult, extract_features
from pslc.scenes.frame import Frame, SceneSource
from pslc.scenes.imageio import data_error
from pslc.scenes.objects import find_objects
from pslc.scenes.segmentation import Segmentation, ground_truth, load_prediction


@dataclass
class Corruption:
    """A corruption to apply to every frame's image before features are measured."""

    name: str
    severity: int
    seed: int = 0
    frost_dir: str | None = None

    def frame_seed(self, frame_id: str) -> int:
        """A per-frame seed: the same frame gets the same corruption in every run."""
        key = f"{frame_id}:{self.name}:{self.severity}".encode()
        return (zlib.crc32(key) ^ (self.seed * 0x9E3779B1)) & 0x7FFFFFFF


def process_frame(frame: Frame, config: SceneConfig | None = None,
                  segmentation: Segmentation | None = None,
                  corruption: Corruption | None = None) -> tuple[FrameResult, np.ndarray]:
    """Objects and features of one frame.

    Args:
        frame: A labelled frame (its ``labels13`` give the oracle objects).
        config: Object, feature and depth parameters.
        segmentation: What region features are read from (default: ground truth).
        corruption: Applied to ``frame.rgb`` before colours are measured.

    Returns:
        The result, and the (possibly corrupted) RGB image that was measured.
    """
    cfg = config or SceneConfig()
    if frame.labels13 is None:
        raise data_error("PSL605", "frame has no ground-truth label (oracle objects need one)",
                         frame.source)
    rgb = frame.rgb
    if corruption is not None:
        from pslc.scenes.corruptions import corrupt

        rgb = corrupt(rgb, corruption.name, corruption.severity,
                      seed=corruption.frame_seed(frame.id), frost_dir=corruption.frost_dir)
    seg = segmentation if segmentation is not None else ground_truth(frame.labels13)
    objects = find_objects(frame.labels13, cfg.objects)
    make_depth_provider(frame, cfg.depth).locate(frame, objects, seg)
    feats = extract_features(rgb, objects, seg, cfg.features)
    meta = {k: v for k, v in frame.meta.items() if k in ("dataset", "geometry", "registration")}
    meta["segmentation"] = seg.source
    return FrameResult(frame.id, objects, feats, frame.shape, meta), rgb


@dataclass
class ExtractReport:
    """What :func:`extract` did."""

    frames: int = 0
    objects: int = 0
    failures: list[Diagnostic] = field(default_factory=list)
    warnings: list[Diagnostic] = field(default_factory=list)
    files: dict[str, int] = field(default_factory=dict)


def extract(source: SceneSource, outdir: str | Path, config: SceneConfig | None = None,
            prediction_dir: str | Path | None = None, corruption: Corruption | None = None,
            overlay_dir: str | Path | None = None, keep_going: bool = False,
            force: bool = False, limit: int | None = None,
            progress: Callable | None = None) -> ExtractReport:
    """Extract a PSL data directory from a data set.

    Args:
        source: The data-set adapter.
        outdir: Output directory (must be empty or absent unless ``force``).
        config: Scene parameters.
        prediction_dir: Read region features from predictions there (see
            :mod:`pslc.scenes.segmentation`); None: ground truth.
        corruption: Corrupt every image first.
        overlay_dir: Write one PNG per frame with the objects outlined and labelled.
        keep_going: Skip frames that fail (reported in the result) instead of stopping.
        force: Overwrite a non-empty ``outdir``.
        limit: Process only the first ``limit`` frames.
        progress: Wraps the id list for a progress bar (e.g. ``tqdm``).

    Raises:
        PslcError: the first failing frame's error, unless ``keep_going``.
    """
    from pslc.scenes.writer import check_outdir, write_psl_data

    cfg = config or SceneConfig()
    check_outdir(outdir, force)
    ids = source.ids()[:limit] if limit else source.ids()
    results: list[FrameResult] = []
    report = ExtractReport()
    for fid in (progress(ids) if progress else ids):
        try:
            frame = source.load(fid)
            seg = None
            if prediction_dir is not None:
                seg = load_prediction(prediction_dir, fid, frame.shape, Path(frame.source).stem)
            res, rgb = process_frame(frame, cfg, seg, corruption)
            if overlay_dir is not None:
                from pslc.scenes.overlay import write_overlay

                write_overlay(Path(overlay_dir) / f"{fid}.png", rgb, res, frame.labels13)
            reg = frame.meta.get("registration") or {}
            if reg.get("misregistered"):
                report.warnings.append(Diagnostic(
                    "PSL622", "label aligns better shifted than where it is; colours read "
                              "under its masks may be wrong", path=frame.source,
                    notes=(f"registration: {reg}",)))
        except PslcError as e:
            if not keep_going:
                raise
            report.failures.extend(e.diagnostics)
            continue
        except (ValueError, OSError) as e:
            err = DataError(Diagnostic("PSL601", f"{type(e).__name__}: {e}",
                                       path=source.path_of(fid)))
            if not keep_going:
                raise err from e
            report.failures.extend(err.diagnostics)
            continue
        results.append(res)
    report.frames = len(results)
    report.objects = sum(len(r.objects) for r in results)
    if report.objects == 0:
        report.warnings.append(Diagnostic("PSL621", "no pedestrian, traffic sign or traffic "
                                                    "signal above the minimum area was found",
                                          path=str(getattr(source, "root", "") or None)))
    meta = {"source": source.name, "root": str(getattr(source, "root", "")),
            "segmentation": str(prediction_dir) if prediction_dir else "gt",
            "corruption": None if corruption is None else
            {"name": corruption.name, "severity": corruption.severity, "seed": corruption.seed},
            "config": cfg.model_dump(mode="json"),
            "failures": [d.one_line() for d in report.failures]}
    report.files = write_psl_data(results, outdir, cfg.features, meta=meta, force=force)
    return report
