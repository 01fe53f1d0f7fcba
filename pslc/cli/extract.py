"""``pslc extract``: a labelled data set -> a PSL data directory (objects and features)."""

from __future__ import annotations

from pathlib import Path

import click

from pslc.cli._common import echo_diagnostics
from pslc.cli._params import Int, not_empty

DATASETS = ("a2d2", "cityscapes", "camvid", "generic", "generated")
CORRUPTIONS = ("brightness", "fog", "frost", "snow")


@click.command("extract")
@click.option("--dataset", "dataset", type=click.Choice(DATASETS), required=True,
              help="the data set's format")
@click.argument("path", type=click.Path(exists=True, file_okay=False, path_type=Path))
@click.option("-o", "--output", "output", type=click.Path(path_type=Path), required=True,
              help="PSL data directory to write")
@click.option("--segmentation", default="gt", show_default=True,
              help="'gt' (ground truth, for learning) or a folder of predictions "
                   "(<id>.png labels, <id>.npy/.npz probabilities)")
@click.option("--corruption", type=click.Choice(CORRUPTIONS), default=None,
              help="corrupt every image before measuring colours")
@click.option("--severity", type=Int(1, 5), default=None, help="corruption severity")
@click.option("--seed", type=Int(), default=0, show_default=True, help="corruption seed")
@click.option("--frost-dir", type=click.Path(exists=True, file_okay=False), default=None,
              help="ice photos for frost (default: procedural textures)")
@click.option("--overlay", "overlay", default=None, callback=lambda c, p, v: None if v is None else Path(not_empty(c, p, v)),
              help="write one PNG per frame with the objects outlined and labelled")
@click.option("--config", "config", type=click.Path(exists=True, dir_okay=False), default=None,
              help="scene configuration (YAML or JSON; see `pslc docs scenes`)")
@click.option("--classmap", type=click.Path(exists=True, dir_okay=False), default=None,
              help="class map JSON of the generic data set (default: PATH/classmap.json)")
@click.option("--limit", type=Int(1), default=None, help="only the first N frames")
@click.option("--keep-going", is_flag=True, help="skip frames that fail and report them at the end")
@click.option("--force", is_flag=True, help="overwrite the PSL files of a non-empty output folder")
@click.option("-q", "--quiet", is_flag=True, help="no progress bar")
def command(dataset, path, output, segmentation, corruption, severity, seed, frost_dir, overlay,
            config, classmap, limit, keep_going, force, quiet):
    """Extract oracle objects and observed atoms from a labelled data set.

    Writes intersectionunder_obs.tsv, intersectionbehind_obs.tsv, distance_obs.tsv,
    hascolor_obs.tsv, istype_targets.tsv, istype_truth.tsv, objects.json and
    meta.json, ready for `pslc infer rules/street/paper.psl --data OUTDIR`.
    """
    from pslc.diagnostics import Diagnostic
    from pslc.errors import ConfigError
    from pslc.scenes.adapters import open_source
    from pslc.scenes.config import load_config
    from pslc.scenes.pipeline import Corruption, extract

    if (corruption is None) != (severity is None):
        raise ConfigError(Diagnostic("PSL610", "--corruption and --severity go together",
                                     help="e.g. --corruption fog --severity 3"))
    # an option that would be ignored is a usage error, as everywhere in the CLI
    if classmap is not None and dataset != "generic":
        raise click.UsageError(f"--classmap is for --dataset generic (the {dataset} format has its own classes)")
    if frost_dir is not None and corruption != "frost":
        raise click.UsageError("--frost-dir is for --corruption frost")
    from pslc.outputs import check_creatable

    for folder in (output, overlay):
        if folder is not None:
            check_creatable(folder, "output folder")  # before any frame: PSL460 under a file or read-only
    cfg = load_config(config)
    options = {"classmap": classmap} if dataset == "generic" and classmap else {}
    source = open_source(dataset, path, **options)
    pred = None if segmentation == "gt" else Path(segmentation)
    if pred is not None and not pred.is_dir():
        raise ConfigError(Diagnostic("PSL611", "prediction folder does not exist",
                                     path=str(pred), help="--segmentation gt|PRED_DIR"))
    corr = Corruption(corruption, severity, seed, frost_dir) if corruption else None

    def bar(ids):
        from pslc.progress import progress

        return progress(ids, desc="extract", unit="frame", disable=quiet)

    report = extract(source, output, cfg, prediction_dir=pred, corruption=corr,
                     overlay_dir=overlay, keep_going=keep_going, force=force, limit=limit,
                     progress=bar)
    echo_diagnostics(report.warnings)
    if report.failures:
        notes = tuple(d.one_line() for d in report.failures)
        echo_diagnostics([Diagnostic("PSL620", f"{len(notes)} frame(s) failed and were skipped",
                                     path=str(path), notes=notes)])
    if not quiet:
        click.echo(f"{report.frames} frame(s), {report.objects} object(s) -> {output}", err=True)
    if report.failures:
        raise click.exceptions.Exit(1)
