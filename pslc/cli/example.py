"""``pslc example``: write a synthetic paper-schema data set (no images needed)."""

from __future__ import annotations

import click

from pslc.cli._inputs import prepare_output_dir, stage
from pslc.cli._params import Int


@click.command("example")
@click.option("-o", "--output", required=True, help="output folder for the data files")
@click.option("--images", type=Int(1, 100_000), default=50, show_default=True)
@click.option("--objects", type=Int(1, 1000), default=10, show_default=True, help="objects per image")
@click.option("--seed", type=Int(0, 2**63 - 1), default=0, show_default=True)
@click.option("--force", is_flag=True, help="write into a non-empty folder")
@click.option("-q", "--quiet", is_flag=True)
def command(output, images, objects, seed, force, quiet):
    """Generate observations, targets and truth for rules/street/paper.psl.

    Objects' features (ground under and behind them, colours, closeness) are
    drawn from class-dependent distributions; see pslc/data/synthetic.py.
    """
    from pslc.data.synthetic import generate_paper_data

    out = prepare_output_dir(output, force, marker="istype_targets.tsv")
    generate_paper_data(out, images, objects, seed=seed)
    stage(quiet, f"wrote {images} images x {objects} objects to {out}")
