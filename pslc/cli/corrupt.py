"""``pslc corrupt``: one image corrupted with brightness, fog, frost or snow."""

from __future__ import annotations

from pathlib import Path

import click

from pslc.cli._params import Int


@click.command("corrupt")
@click.argument("image", type=click.Path(exists=True, dir_okay=False, path_type=Path))
@click.option("--corruption", type=click.Choice(["brightness", "fog", "frost", "snow"]),
              required=True)
@click.option("--severity", type=Int(1, 5), required=True, help="1 (weakest) to 5")
@click.option("--seed", type=Int(), default=0, show_default=True, help="seed of the random draws")
@click.option("--frost-dir", type=click.Path(exists=True, file_okay=False), default=None,
              help="ice photos for frost (default: procedural textures)")
@click.option("-o", "--output", type=click.Path(dir_okay=False, path_type=Path), required=True,
              help="output PNG")
@click.option("-q", "--quiet", is_flag=True, help="print nothing on success")
def command(image, corruption, severity, seed, frost_dir, output, quiet):
    """Corrupt IMAGE as Michaelis et al. (imagecorruptions), deterministically for a seed."""
    from pslc.outputs import check_creatable, make_parents, resolve_target, write_atomic
    from pslc.scenes.corruptions import corrupt
    from pslc.scenes.imageio import encode_png, read_image

    check_creatable(output, "corrupted image")  # before any work: under a file, or read-only: PSL460
    if output.exists() or output.is_symlink() or output.is_dir():
        resolve_target(output, "corrupted image")  # a folder, FIFO, device or symlink loop: PSL460
    rgb = read_image(image)
    data = encode_png(corrupt(rgb, corruption, severity, seed=seed, frost_dir=frost_dir, path=str(image)))
    make_parents(output, lambda t: click.echo(t, err=True))
    write_atomic(output, data, what="corrupted image")  # in one step, the mode kept
    if not quiet:
        h, w = rgb.shape[:2]
        click.echo(f"wrote {output} ({w}x{h}, {corruption} severity {severity}, seed {seed})", err=True)
