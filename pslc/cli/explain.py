"""``pslc explain MODEL.psl --data DATA --atom "ISTYPE('o3', 'ped', 'img7')"``: why an atom got
its value. ``pslc explain PSL308`` prints the documentation of a diagnostic code.

Exit status: 0 explained, 1 the input is wrong (unknown atom, infeasible model), 2 the
tool itself failed.
"""

from __future__ import annotations

import click

from pslc.cli._options import (
    blocks_option,
    data_option,
    duplicates_option,
    missing_targets_option,
    schema_option,
)
from pslc.cli._params import Int


@click.command("explain")
@click.argument("model", metavar="MODEL.psl|CONFIG|CODE")
@data_option()
@click.option("--atom", "atom", default=None, help="the target atom, e.g. \"ISTYPE('o03', 'ped', 'img0007')\"")
@click.option("--all-classes", "all_classes", is_flag=True,
              help="explain every atom that differs from --atom only in its class (the arguments with a "
                   "declared domain), side by side")
@click.option("--object", "obj", default=None, help="explain every target atom of this object, side by side")
@click.option("--image", "image", default=None, help="with --object: only the atoms of this image")
@click.option("--top", type=Int(min=1), default=None, help="show only the N largest pulls")
@click.option("--format", "fmt", type=click.Choice(["text", "json"]), default="text", show_default=True)
@schema_option()
@duplicates_option()
@missing_targets_option()
@blocks_option()
def command(model, data, atom, all_classes, obj, image, top, fmt, schema, duplicates, missing_targets, blocks):
    """Explain why ATOM has its MAP value: every ground rule and hard constraint that touches
    it, with its binding, the values of its other atoms, its distance to satisfaction and its
    pull on the atom at the optimum (these satisfy stationarity), largest first.

    With a diagnostic code (`pslc explain PSL308`), print that code's documentation.
    """
    if data is None and atom is None and obj is None:
        from pslc.codes import lookup

        code = lookup(model)
        if code is not None:
            click.echo(code.doc(), nl=False)
            return
        raise click.UsageError("give --data and --atom (or --object), or a diagnostic code such as PSL308")
    if atom is None and obj is None:
        raise click.UsageError("give --atom ATOM or --object OBJECT")
    if atom is not None and obj is not None:
        raise click.UsageError("give --atom ATOM or --object OBJECT, not both")
    if image is not None and obj is None:
        raise click.UsageError("--image needs --object")
    from pslc.backend.clarabel_backend import SolverConfig
    from pslc.explain import atom_var, explain_many, object_atoms, parse_atom, related_atoms
    from pslc.explain.render import render_json, render_side_by_side, render_text
    from pslc.ground.grounder import GroundConfig
    from pslc.pipeline import compile as compile_program
    from pslc.pipeline import load_inputs

    inputs = load_inputs(model, data, schema, duplicates=duplicates)
    compiled = compile_program(inputs.model, inputs.dataset.infer,
                               ground_config=GroundConfig(missing_targets=missing_targets),
                               solver=SolverConfig(blocks=blocks))
    prog = compiled.program
    if atom is not None:
        var = atom_var(prog, *parse_atom(atom))
        variables = related_atoms(prog, var) if all_classes else [var]
    else:
        variables = object_atoms(prog, [obj] + ([image] if image else []))
    sol = compiled.solve()
    es = explain_many(compiled, sol, variables)
    if fmt == "json":
        click.echo(render_json(es[0] if len(es) == 1 and atom is not None and not all_classes else es, top), nl=False)
        return
    if len(es) > 1:
        click.echo(render_side_by_side(es))
    for e in es:
        click.echo(render_text(e, top))
