"""``pslc infer``: exact MAP inference, written as one TSV per target predicate."""

from __future__ import annotations

import time
from pathlib import Path

import click

from pslc.cli._inputs import load_inputs, prepare_output_dir, stage, write_atomic, write_json


def solver_options(f):
    f = click.option("--tolerance", type=click.FloatRange(min=1e-14, max=1e-2), default=1e-8, show_default=True,
                     help="the solver's gap and feasibility tolerance")(f)
    f = click.option("--time-limit", type=click.FloatRange(min=0, min_open=True), default=None,
                     help="seconds the solver may take (per block when solving blocks)")(f)
    f = click.option("--max-ground-rules", type=int, default=50_000_000, show_default=True,
                     help="refuse a rule estimated to ground to more than this")(f)
    f = click.option("--blocks", type=click.Choice(["auto", "whole", "split"]), default="auto",
                     show_default=True, help="solve independent blocks separately or all at once")(f)
    f = click.option("--missing-targets", type=click.Choice(["error", "drop"]), default="error",
                     show_default=True, help="a ground rule needs an open atom that is not a target")(f)
    f = click.option("--duplicates", type=click.Choice(["first", "sum"]), default="first", show_default=True,
                     help="duplicate rules: keep the first (the reference) or sum their weights")(f)
    f = click.option("--schema", type=str, default=None, help="predicate declarations (.toml/.json/.yaml)")(f)
    f = click.option("--data", "data", type=str, default=None,
                     help="a PSL 2.4 config, a PSL 2.3 .data file or a folder of TSV files")(f)
    return f


def compile_from_options(inputs, max_ground_rules, blocks, missing_targets, database=None,
                         tolerance: float = 1e-8, time_limit: float | None = None):
    from pslc.backend.clarabel_backend import SolverConfig
    from pslc.ground.grounder import GroundConfig
    from pslc.pipeline import compile as compile_program

    db = database if database is not None else inputs.dataset.infer
    return compile_program(inputs.model, db,
                           ground_config=GroundConfig(max_ground_rules=max_ground_rules,
                                                      missing_targets=missing_targets),
                           solver=SolverConfig(blocks=blocks, tol_gap_abs=tolerance, tol_gap_rel=tolerance,
                                               tol_feas=tolerance, time_limit=time_limit or float("inf")))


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
        "model": inputs.model_path,
        "data": inputs.data_path,
        "duplicates_dropped": [{"line": model.source.line_col(d.node.span.start)[0], "weight": d.weight,
                                "same_as_line": model.rule_line(model.rules[d.kept])}
                               for d in model.duplicates],
        "timings": timings,
    }


def write_predictions(out: Path, sol) -> list[str]:
    """One ``<PRED>.tsv`` per target predicate: arguments, then the value."""
    prog = sol.program
    consts = prog.database.constants
    written = []
    for k, name in enumerate(prog.atoms.names):
        args = prog.atoms.args[k]
        if not len(args):
            continue
        off = int(prog.atoms.offsets[k])
        vals = sol.values[off:off + len(args)]
        lines = ["\t".join([*(consts[j] for j in row), f"{v:.6f}"]) for row, v in zip(args.tolist(), vals)]
        path = out / f"{name}.tsv"
        write_atomic(path, "\n".join(lines) + "\n")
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
def command(model, data, schema, duplicates, missing_targets, blocks, max_ground_rules, time_limit, tolerance,
            output, force, evaluate, category, quiet):
    """Infer the MAP state of MODEL over DATA and write it to OUTPUT.

    MODEL is a rule file with --data, or a PSL 2.4 runtime config (JSON/YAML)
    that names its rules. Writes OUTPUT/<PRED>.tsv and OUTPUT/summary.json.
    """
    t_start = time.perf_counter()
    out = prepare_output_dir(output, force, create=False)  # created once there is a result
    stage(quiet, f"loading {model}" + (f" and {data}" if data else ""))
    inputs = load_inputs(model, data, schema, duplicates=duplicates)
    stage(quiet, f"grounding {len(inputs.model.rules)} rules")
    compiled = compile_from_options(inputs, max_ground_rules, blocks, missing_targets,
                                    tolerance=tolerance, time_limit=time_limit)
    prog = compiled.program
    stage(quiet, f"solving: {prog.n_atoms:,} atoms, {prog.n_potentials:,} potentials, "
                 f"{prog.n_constraints:,} constraints")
    sol = compiled.solve()
    t_write = time.perf_counter()
    out.mkdir(parents=True, exist_ok=True)
    write_predictions(out, sol)
    timings = {"load_s": inputs.timings["load_s"], "ground_s": compiled.timings["ground_s"],
               "compile_s": compiled.timings["compile_s"], "solve_s": compiled.timings["solve_s"]}
    doc = summary(inputs, compiled, sol, timings)
    if evaluate or category:
        from pslc.learn.evaluate import evaluate_solution

        doc["metrics"] = evaluate_solution(sol, category=category)
    timings["write_s"] = time.perf_counter() - t_write
    timings["total_s"] = time.perf_counter() - t_start
    write_json(out / "summary.json", doc)
    if not quiet:
        click.echo(f"{doc['status']}: objective {doc['objective']:.9g}, {doc['ground_rules']:,} ground rules, "
                   f"max constraint violation {doc['max_constraint_violation']:.1e}, "
                   f"{timings['total_s']:.2f} s -> {out}", err=True)
        if "metrics" in doc:
            click.echo("metrics: " + ", ".join(f"{k} {v:.4f}" for k, v in doc["metrics"].items()
                                               if isinstance(v, float)), err=True)
