"""``pslc generate``: seeded procedural street scenes (RGB, labels, depth, intrinsics)."""

from __future__ import annotations

from pathlib import Path

import click

from pslc.cli._params import Int


@click.command("generate")
@click.option("-n", "count", type=Int(1, 1_000_000), default=50, show_default=True,
              help="number of scenes")
@click.option("--seed", type=Int(), default=0, show_default=True)
@click.option("-o", "--output", type=click.Path(file_okay=False, path_type=Path), required=True)
@click.option("--size", type=(Int(), Int()), default=None, metavar="H W",
              help="image height and width (default 256 512)")
@click.option("--config", "config", type=click.Path(exists=True, dir_okay=False), default=None,
              help="generator configuration (YAML or JSON; see `pslc docs scenes`)")
@click.option("--force", is_flag=True, help="write into a non-empty folder")
@click.option("-q", "--quiet", is_flag=True, help="no progress bar")
def command(count, seed, output, size, config, force, quiet):
    """Render N street scenes into OUTPUT (readable with --dataset generated)."""
    from pslc.progress import progress
    from pslc.scenes.config import load_config
    from pslc.scenes.generator.config import GeneratorConfig
    from pslc.scenes.generator.render import generate_scene
    from pslc.scenes.generator.store import write_scenes
    from pslc.scenes.writer import check_outdir

    cfg = load_config(config, GeneratorConfig)
    if size is not None:
        from pydantic import ValidationError

        try:
            cfg = GeneratorConfig.model_validate({**cfg.model_dump(), "height": size[0], "width": size[1]})
        except ValidationError as e:
            first = e.errors()[0]
            raise click.BadParameter(f"{first['loc'][-1]}: {first['msg']}", param_hint="--size") from None
    check_outdir(output, force)
    from pslc.outputs import check_creatable

    check_creatable(output, "output folder")  # under a file or in a read-only folder: PSL460
    frames = (generate_scene(seed, i, cfg) for i in
              progress(range(count), desc="generate", unit="scene", disable=quiet))
    write_scenes(frames, output, seed=seed, config=cfg, force=force)
    if not quiet:
        click.echo(f"{count} scene(s) -> {output}", err=True)
