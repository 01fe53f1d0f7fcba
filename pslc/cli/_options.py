"""Options shared by the commands that load a model and its data (each written once)."""

from __future__ import annotations

import click

from pslc.cli._params import Int
from pslc.ground import DEFAULT_MAX_GROUND_RULES

DATA_HELP = "a PSL 2.4 config, a PSL 2.3 .data file or a folder of TSV files"


def data_option(help: str = DATA_HELP):
    return click.option("--data", "data", type=str, default=None, help=help)


def schema_option():
    return click.option("--schema", type=str, default=None, help="predicate declarations (.toml/.json/.yaml)")


def duplicates_option():
    return click.option("--duplicates", type=click.Choice(["first", "sum"]), default="first", show_default=True,
                        help="duplicate rules: keep the first (the reference) or sum their weights")


def missing_targets_option():
    return click.option("--missing-targets", type=click.Choice(["error", "drop"]), default="error",
                        show_default=True, help="a ground rule needs an open atom that is not a target")


def max_ground_rules_option():
    return click.option("--max-ground-rules", type=Int(min=1), default=DEFAULT_MAX_GROUND_RULES,
                        show_default=True,
                        help="refuse a rule estimated to ground to more than this")


def blocks_option():
    return click.option("--blocks", type=click.Choice(["auto", "whole", "split"]), default="auto",
                        show_default=True,
                        help="solve independent blocks separately or all at once "
                             "(with --canonical off; on: the canonical layout)")
