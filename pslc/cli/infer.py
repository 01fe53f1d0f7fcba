"""``pslc infer``: exact MAP inference, written as one TSV per target predicate."""

from __future__ import annotations

import time
from pathlib import Path

import click

from pslc.cli._inputs import prepare_output_dir, stage, write_atomic, write_json
from pslc.cli._options import (
    blocks_option,
    data_option,
    duplicates_option,
    max_ground_rules_option,
    missing_targets_option,
    schema_option,
)
from pslc.cli._params import Finite, Size
from pslc.cli._scale import executor_from, executor_options, run_stream, stream_options
from pslc.outputs import output_folder


def solver_options(f):
    f = click.option("--tolerance", type=Finite(min=1e-14, max=1e-2), default=1e-8, show_default=True,
                     help="the solver's gap and feasibility tolerance")(f)
    f = click.option("--time-limit", type=Finite(min=0, min_open=True), default=None,
                     help="seconds the solver may take (per block when solving blocks)")(f)
    f = click.option("--max-memory", type=Size(), default=None,
                     help="memory grounding may use, e.g. 4G (default: what is available)")(f)
    f = max_ground_rules_option()(f)
    f = click.option("--canonical", type=click.Choice(["on", "off"]), default="on", show_default=True,
                     help="on: the optimal point nearest ½, of the program in a canonical order (bit-identical "
                          "whatever the row order and --blocks; a second solve); off: the first optimum the "
                          "solver finds")(f)
    f = click.option("--accept-inaccurate", is_flag=True,
                     help="write an optimal_inaccurate answer (never one that breaks a hard constraint)")(f)
    f = blocks_option()(f)
    f = missing_targets_option()(f)
    f = duplicates_option()(f)
    f = schema_option()(f)
    f = data_option()(f)
    return f


def configs_from_options(max_ground_rules, blocks, missing_targets, tolerance: float = 1e-8,
                         time_limit: float | None = None, executor: str = "local", address: str | None = None,
                         *, accept_inaccurate: bool = False, canonical: str = "on",
                         max_memory: int | None = None):
    """(GroundConfig, SolverConfig) of the command-line options."""
    from pslc.backend.clarabel_backend import SolverConfig
    from pslc.ground.grounder import GroundConfig

    return (GroundConfig(max_ground_rules=max_ground_rules, missing_targets=missing_targets,
                         max_memory=max_memory),
            SolverConfig(blocks=blocks, tol_gap_abs=tolerance, tol_gap_rel=tolerance, tol_feas=tolerance,
                         time_limit=time_limit or float("inf"), accept_inaccurate=accept_inaccurate,
                         canonical=canonical == "on", executor=executor, address=address))


def compile_from_options(inputs, max_ground_rules, blocks, missing_targets, database=None,
                         tolerance: float = 1e-8, time_limit: float | None = None,
                         accept_inaccurate: bool = False, canonical: str = "on",
                         max_memory: int | None = None, executor: str = "local",
                         address: str | None = None):
    from pslc.pipeline import compile as compile_program

    db = database if database is not None else inputs.dataset.infer
    ground, solver = configs_from_options(max_ground_rules, blocks, missing_targets, tolerance, time_limit,
                                          executor, address, accept_inaccurate=accept_inaccurate,
                                          canonical=canonical, max_memory=max_memory)
    return compile_program(inputs.model, db, ground_config=ground, solver=solver)


def summary(inputs, compiled, sol, timings: dict) -> dict:
    prog = compiled.program
    model = inputs.model
    counts = prog.count_report()  # ground_rules as the reference counts; pslc's own figures beside
    solved, cand = sol.stats.get("hinges_solved"), sol.stats.get("hinge_candidates")
    return {
        "status": sol.status.value,
        "objective": sol.objective,
        "ground_rules": counts["ground_rules"],
        "ground_rules_per_rule": [
            {"rule": i, "line": model.rule_line(r), "kind": r.kind,
             "weight": r.weight, "squared": r.squared, **counts["per_rule"][i]}
            for i, r in enumerate(model.rules)],
        "max_constraint_violation": sol.max_constraint_violation,
        "atoms": prog.n_atoms,
        "potentials": prog.n_potentials,
        "constraints": prog.n_constraints,
        "pslc_counts": {**counts["pslc"], "hinges_screened_out":
                        None if solved is None or cand is None else int(cand) - int(solved)},
        "blocks": sol.blocks,
        "iterations": sol.iterations,
        "screening": {"rounds": sol.stats.get("rounds"), "hinges_solved": sol.stats.get("hinges_solved"),
                      "hinge_candidates": sol.stats.get("hinge_candidates")},
        "canonical": {"on": compiled.solver.canonical,
                      "blocks_failed": int(sol.stats.get("canonical_failed", 0))},
        "model": inputs.model_path,
        "data": inputs.data_path,
        "duplicates_dropped": [{"line": model.source.line_col(d.node.span.start)[0], "weight": d.weight,
                                "same_as_line": model.rule_line(model.rules[d.kept])}
                               for d in model.duplicates],
        "timings": timings,
    }


def write_predictions(out: Path, sol) -> list[str]:
    """One ``<PRED>.tsv`` per target predicate: arguments, then the value."""
    from pslc.backend.solution import prediction_texts

    written = []
    for name, text in prediction_texts(sol).items():
        path = out / f"{name}.tsv"
        write_atomic(path, text)
        written.append(path.name)
    return written


@click.command("infer")
@click.argument("model", metavar="MODEL.psl|CONFIG")
@solver_options
@click.option("-o", "--output", "output", required=True, help="output folder")
@click.option("--force", is_flag=True, help="write into a non-empty folder")
@click.option("--eval", "evaluate", is_flag=True, help="compare with the truth in the data and report metrics")
@click.option("--category", default=None, help="categorical accuracy over PRED:ARG (e.g. ISTYPE:1)")
@click.option("-q", "--quiet", is_flag=True, help="no progress messages")
@stream_options
@executor_options
def command(model, data, schema, duplicates, missing_targets, blocks, accept_inaccurate, canonical,
            max_ground_rules, max_memory, time_limit, tolerance,
            output, force, evaluate, category, quiet, stream, partition_by, batch_mb, executor, address):
    """Infer the MAP state of MODEL over DATA and write it to OUTPUT.

    MODEL is a rule file with --data, or a PSL 2.4 runtime config (JSON/YAML)
    that names its rules. Writes OUTPUT/<PRED>.tsv and OUTPUT/summary.json.
    """
    t_start = time.perf_counter()
    if not stream:  # the streaming options alone would be ignored without a word
        src = click.get_current_context().get_parameter_source
        given = [o for o, name in (("--partition-by", "partition_by"), ("--batch-mb", "batch_mb"))
                 if src(name) is click.core.ParameterSource.COMMANDLINE]
        if given:
            raise click.UsageError(f"{' and '.join(given)} go{'es' if len(given) == 1 else ''} with --stream")
    if stream:
        from pslc.stream.run import STATE

        resuming = (Path(output) / STATE / "manifest.json").exists()
        out = Path(output) if resuming else prepare_output_dir(output, force, create=False)
        ground, solver = configs_from_options(max_ground_rules, blocks, missing_targets, tolerance, time_limit,
                                              accept_inaccurate=accept_inaccurate, canonical=canonical,
                                              max_memory=max_memory)
        doc = run_stream(model, data, schema, duplicates, out, partition_by=partition_by, batch_mb=batch_mb,
                         ground_config=ground, solver=solver, quiet=quiet, evaluate=evaluate or category,
                         executor=executor_from(executor, address, solver.threads, tasks_per_worker=4))
        doc["timings"]["total_s"] = time.perf_counter() - t_start
        write_json(out / "summary.json", doc)
        if not quiet:
            click.echo(f"{doc['status']}: objective {doc['objective']:.9g}, {doc['ground_rules']:,} ground rules "
                       f"in {doc['stream']['batches']} batches, max constraint violation "
                       f"{doc['max_constraint_violation']:.1e}, {doc['timings']['total_s']:.2f} s -> {out}", err=True)
        return
    out = prepare_output_dir(output, force, create=False)  # created once there is a result
    stage(quiet, f"loading {model}" + (f" and {data}" if data else ""))
    from pslc.pipeline import load_inputs

    inputs = load_inputs(model, data, schema, duplicates=duplicates)
    stage(quiet, f"grounding {len(inputs.model.rules)} rules")
    compiled = compile_from_options(inputs, max_ground_rules, blocks, missing_targets,
                                    tolerance=tolerance, time_limit=time_limit,
                                    accept_inaccurate=accept_inaccurate, canonical=canonical,
                                    max_memory=max_memory, executor=executor, address=address)
    prog = compiled.program
    stage(quiet, f"solving: {prog.n_atoms:,} atoms, {prog.n_potentials:,} potentials, "
                 f"{prog.n_constraints:,} constraints")
    sol = compiled.solve()
    t_write = time.perf_counter()
    timings = {"load_s": inputs.timings["load_s"], "ground_s": compiled.timings["ground_s"],
               "compile_s": compiled.timings["compile_s"], "solve_s": compiled.timings["solve_s"]}
    doc = summary(inputs, compiled, sol, timings)
    if evaluate or category:
        from pslc.learn.evaluate import evaluate_solution

        doc["metrics"] = evaluate_solution(sol, category=category)
    with output_folder(out, note=lambda t: stage(quiet, t)) as dest:  # this run's whole output, swapped in
        doc["files"] = write_predictions(dest, sol) + ["summary.json"]
        timings["write_s"] = time.perf_counter() - t_write
        timings["total_s"] = time.perf_counter() - t_start
        write_json(dest / "summary.json", doc)
    if doc["canonical"]["blocks_failed"]:
        click.echo(f"warning: the canonical optimum's solve failed in {doc['canonical']['blocks_failed']} "
                   "block(s); they keep the first optimum found", err=True)
    if not quiet:
        click.echo(f"{doc['status']}: objective {doc['objective']:.9g}, {doc['ground_rules']:,} ground rules, "
                   f"max constraint violation {doc['max_constraint_violation']:.1e}, "
                   f"{timings['total_s']:.2f} s -> {out}", err=True)
        if "metrics" in doc:
            click.echo("metrics: " + ", ".join(f"{k} {v:.4f}" for k, v in doc["metrics"].items()
                                               if isinstance(v, float)), err=True)
