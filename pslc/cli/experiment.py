"""``pslc experiment``: the paper's experiment end to end, into one output folder."""

from __future__ import annotations

from pathlib import Path

import click

from pslc.cli._common import EXIT_WEAK_NETWORK


@click.command("experiment")
@click.argument("config", required=False, type=click.Path(dir_okay=False, path_type=Path))
@click.option("--quick", is_flag=True,
              help="start from the quick preset (few small scenes, a small network: about 3 min on a quiet 2-core machine)")
@click.option("-o", "--output", "output", type=click.Path(path_type=Path), default=None,
              help="output folder (default: runs/experiment, or runs/experiment-quick)")
@click.option("--resume", is_flag=True,
              help="reuse the cached stages of an earlier run whose inputs are unchanged")
@click.option("--force", is_flag=True,
              help="write into a non-empty folder that is not an earlier experiment output")
@click.option("--print-config", is_flag=True, help="print the resolved configuration and exit")
@click.option("--allow-weak-network", is_flag=True,
              help="exit 0 even when the network is below the configured quality gate")
@click.option("-q", "--quiet", is_flag=True, help="no progress bars or messages")
def command(config, quick, output, resume, force, print_config, allow_weak_network, quiet):
    """Run the paper's experiment: network vs rules vs rules + network prior.

    Data (generated street scenes by default) -> train or load ERFNet -> oracle
    objects -> rule weights learned on the training split -> on the test split, clean
    and under brightness, fog, frost and snow at severities 1-5: network predictions,
    features, MAP inference with the rules alone and with the network's prior ->
    CSV/JSON of every number, figures and report.html in the output folder.
    CONFIG is a YAML file with any subset of the keys (`pslc docs experiment` lists them).

    Exits with code 3 when the network is below the quality gate (`network.quality`),
    unless --allow-weak-network is given; the outputs are written either way.
    """
    from pslc.experiment.config import dump_yaml, load_config

    if print_config:  # it only prints: options that would run something are usage errors
        given = [name for name, v in (("--output", output), ("--resume", resume), ("--force", force),
                                      ("--allow-weak-network", allow_weak_network)) if v]
        if given:
            raise click.UsageError(f"--print-config only prints the configuration; {', '.join(given)} "
                                   f"would be ignored")
    cfg = load_config(config, quick=quick)
    if print_config:
        click.echo(dump_yaml(cfg), nl=False)
        return
    from pslc.experiment.run import run_experiment

    out = output or Path("runs") / ("experiment-quick" if quick else "experiment")

    def log(msg: str) -> None:
        if not quiet:
            click.echo(msg, err=True)

    log(f"pslc experiment {cfg.name!r} -> {out}")
    result = run_experiment(cfg, out, resume=resume, force=force, quiet=quiet, log=log)
    if not quiet:
        click.echo(f"{len(result.records)} object scores, "
                   f"{result.cache.misses()} stage(s) computed, {result.cache.hits()} cached, "
                   f"{result.seconds:.0f} s", err=True)
        click.echo(str(result.out / "report.html"))
    gate = result.summary.get("quality") or {}
    if gate and not gate.get("passed", True):
        # loud even with --quiet: a weak network makes the comparison meaningless
        click.secho("warning: the network is below the quality gate (network.quality):",
                    fg="red", bold=True, err=True)
        for text in gate["failures"]:
            click.secho(f"  - {text}", fg="red", err=True)
        if not allow_weak_network:
            click.echo("help: train longer (network.train.max_steps), or pass "
                       "--allow-weak-network to accept this run", err=True)
            raise click.exceptions.Exit(EXIT_WEAK_NETWORK)
