"""Output folders and files for the commands that write (the model and its data load through
:func:`pslc.pipeline.load_inputs`)."""

from __future__ import annotations

import json
from pathlib import Path

import click

from pslc.diagnostics import Diagnostic
from pslc.errors import ConfigError


def prepare_output_dir(path: str, force: bool, marker: str = "summary.json", create: bool = True) -> Path:
    """Check (and with ``create``, make) ``path``; refuse a non-empty folder that is not an
    earlier pslc output. Commands that may still fail check first and create it before writing."""
    out = Path(path)
    if out.exists() and not out.is_dir():
        raise ConfigError(Diagnostic("PSL402", f"output `{path}` exists and is not a folder", path=path,
                                     help="give a folder path with -o"))
    if out.is_dir() and any(out.iterdir()) and not (out / marker).exists() and not force:
        raise ConfigError(Diagnostic("PSL402", f"output folder `{path}` is not empty", path=path,
                                     help="choose a new folder, or pass --force to write into it"))
    from pslc.outputs import check_creatable, make_parents

    check_creatable(out, "output folder")
    if create:
        make_parents(out, lambda t: click.echo(t, err=True))
        out.mkdir(exist_ok=True)
    return out


def write_atomic(path: Path, text: str) -> None:
    """Replace ``path`` in one step (mode kept, symlinks written through, non-regular
    targets refused): :func:`pslc.outputs.write_atomic`."""
    from pslc.outputs import write_atomic as write

    write(path, text)


def write_json(path: Path, doc) -> None:
    write_atomic(path, json.dumps(doc, indent=2, allow_nan=False, default=_json_default) + "\n")


def _json_default(o):
    import numpy as np

    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(type(o).__name__)


def stage(quiet: bool, text: str) -> None:
    if not quiet:
        click.echo(text, err=True)


def refuse_overwriting_inputs(output: str | Path, inputs, what: str = "output") -> None:
    """PSL460 (before any work) when ``output`` names one of the command's own inputs: the
    model, its schema, a data file, a file of a data or predictions folder (``audit -o
    MODEL`` used to replace the rule file with the report)."""
    import os

    out = Path(output)
    if not (out.exists() and out.is_file()):
        return
    for given in inputs:
        if not given:
            continue
        p = Path(given)
        try:
            if p.is_dir():
                hit = out.parent.exists() and os.path.samefile(out.parent, p) and out.suffix.lower() in (
                    ".tsv", ".txt", ".csv", ".json", ".yaml", ".yml", ".psl", ".toml")
            else:
                hit = p.exists() and os.path.samefile(out, p)
        except OSError:
            continue
        if hit:
            from pslc.diagnostics import Diagnostic

            raise ConfigError(Diagnostic("PSL460", f"cannot write {what} `{output}`: it is one of this command's "
                                                   f"inputs ({given})", path=str(output),
                                         help="choose another file for -o"))

