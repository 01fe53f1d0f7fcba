"""``pslc compile``: ground and lower a model to solver data (npz, json) or a cvxpy script."""

from __future__ import annotations

from pathlib import Path

import click

from pslc.cli._inputs import stage
from pslc.cli.infer import compile_from_options, solver_options
from pslc.diagnostics import Diagnostic
from pslc.errors import ConfigError
from pslc.outputs import check_creatable, make_parents, resolve_target


@click.command("compile")
@click.argument("model", metavar="MODEL.psl|CONFIG")
@solver_options
@click.option("--to", "fmt", type=click.Choice(["npz", "json", "cvxpy"]), default="npz", show_default=True,
              help="npz/json: Clarabel's conic data with an atom index; cvxpy: a script that rebuilds "
                   "the problem in cvxpy (plus its .npz)")
@click.option("-o", "--output", "output", required=True, help="output file")
@click.option("--force", is_flag=True, help="overwrite an existing output file")
@click.option("-q", "--quiet", is_flag=True)
def command(model, data, schema, duplicates, missing_targets, blocks, accept_inaccurate, canonical,
            max_ground_rules, max_memory, time_limit, tolerance,
            fmt, output, force, quiet):
    """Compile MODEL over DATA into the convex program Clarabel solves.

    The program is min ½zᵀPz + qᵀz s.t. Az + s = b, s ∈ {0}ᵉ × R₊ᵏ; the first
    `n_atoms` columns of z are the target atoms (see the atom index).
    """
    from pslc.backend import export

    out = Path(output)
    targets = [out] + ([out.with_suffix(".npz")] if fmt == "cvxpy" else [])
    for t in targets:
        if t.exists() and not force:
            raise ConfigError(Diagnostic("PSL402", f"`{t}` exists", path=str(t),
                                         help="choose another name, or pass --force to overwrite it"))
        check_creatable(t)  # before any work: a folder that is a file, or read-only, is PSL460
        if t.exists() or t.is_symlink():  # a missing folder is made below, and said so
            resolve_target(t, "compiled program")  # a folder, FIFO or device at the path: PSL460
    from pslc.pipeline import load_inputs

    inputs = load_inputs(model, data, schema, duplicates=duplicates)
    compiled = compile_from_options(inputs, max_ground_rules, blocks, missing_targets,
                                    tolerance=tolerance, time_limit=time_limit,
                                    accept_inaccurate=accept_inaccurate, canonical=canonical,
                                    max_memory=max_memory)
    args = (compiled.program, compiled.conic, compiled.inverse)
    make_parents(out, lambda t: click.echo(t, err=True))  # says which folders it made
    if fmt == "npz":
        export.write_npz(out, *args)  # to `out` exactly, in one step
    elif fmt == "json":
        export.write_json(out, *args)
    else:
        export.write_cvxpy(out, *args)
    cp = compiled.conic
    stage(quiet, f"wrote {out}: {cp.n_vars:,} variables ({compiled.program.n_atoms:,} atoms), "
                 f"{cp.A.shape[0]:,} rows ({cp.n_zero:,} equalities)")
