"""``pslc learn``: fit the rule weights to the truth and write the rule file back with
only its weight tokens changed."""

from __future__ import annotations

import os
import time
from pathlib import Path

import click

from pslc.cli._inputs import stage, write_atomic, write_json
from pslc.cli._params import Finite, Int, not_empty
from pslc.cli._scale import executor_options
from pslc.cli.infer import compile_from_options, solver_options
from pslc.diagnostics import Diagnostic, Severity, render
from pslc.errors import ConfigError
from pslc.outputs import check_creatable, make_parents

METHOD_CHOICES = ["bilevel-mse", "bilevel-bce", "mle", "mple", "perceptron"]


def _real(p: Path) -> str:
    """The path with its symlinks followed (``Path.resolve`` raises on a loop in Python 3.11)."""
    return os.path.realpath(p)


def _same_file(a: Path, b: Path) -> bool:
    try:
        return a.exists() and b.exists() and os.path.samefile(a, b)
    except OSError:
        return _real(a) == _real(b)


def check_output(model: str, output: str | None, in_place: bool, force: bool) -> Path:
    """Where the learned rule file goes; refuse to overwrite by accident."""
    src = Path(model)
    if in_place:
        if output is not None and not _same_file(Path(output), src) and _real(Path(output)) != _real(src):
            raise ConfigError(Diagnostic("PSL713", "--in-place writes the input rule file; do not also give -o",
                                         path=output, help="drop -o, or drop --in-place"))
        if src.suffix.lower() in (".json", ".yaml", ".yml"):
            raise ConfigError(Diagnostic("PSL713", "--in-place needs a rule file, not a config", path=model,
                                         help="pass the rule file and --data, or use -o LEARNED.psl"))
        return src
    if output is None:
        raise ConfigError(Diagnostic("PSL712", "no output rule file given", path=model,
                                     help="pass -o LEARNED.psl (or --in-place to rewrite the input)"))
    out = Path(output)
    if _same_file(out, src) or _real(out) == _real(src):
        raise ConfigError(Diagnostic("PSL713", f"-o `{output}` is the input rule file", path=output,
                                     help="choose another file, or pass --in-place to rewrite the input"))
    if out.is_dir():
        raise ConfigError(Diagnostic("PSL712", f"-o `{output}` is a folder", path=output,
                                     help="give a file name such as learned.psl"))
    if out.exists() and not force:
        raise ConfigError(Diagnostic("PSL712", f"`{output}` exists", path=output,
                                     help="choose another name, or pass --force to overwrite it"))
    return out


def learned_text(model, weights) -> str:
    """The rule file's own text (BOM and line ends kept) with the learned weights,
    checked by parsing it again."""
    from pslc.front import model_from_text
    from pslc.learn.rewrite import format_weight, rewrite_file_text, rewrite_text

    src = model.source
    path = Path(src.name)
    raw = None
    if path.is_file():
        try:
            raw = path.read_bytes().decode("utf-8")
        except (OSError, UnicodeDecodeError):
            raw = None
        if raw is not None and raw.lstrip("\ufeff").replace("\r\n", "\n") != src.text:
            raw = None  # the file changed since it was read: use the text that was parsed
    text = rewrite_file_text(raw, model, weights) if raw is not None else rewrite_text(model, weights)
    # read it back: the same rules, with the learned weights
    try:
        again = model_from_text(text.lstrip("\ufeff").replace("\r\n", "\n"), path=str(path))
        ok = len(again.rules) == len(model.rules)
        if ok:
            import numpy as np

            for r, r2, w in zip(model.rules, again.rules, weights):
                want = None if np.isnan(w) else float(format_weight(w))
                ok &= (r2.weight is None) == (r.weight is None) and (
                    want is None or abs(r2.weight - want) <= 1e-12 * max(1.0, want))
    except Exception:
        ok = False
    if not ok:
        raise ConfigError(Diagnostic("PSL714", "the rule file with the learned weights does not read back "
                                               "as the same rules; nothing was written", path=str(path),
                                     help="please report this with the rule file"))
    return text


def _progress(quiet: bool):
    if quiet:
        return None
    state = {"last": -1.0}

    def cb(it):
        now = it.seconds
        if it.step == 0 or now - state["last"] >= 0.5 or it.step == it.steps - 1:
            click.echo(f"  step {it.step + 1}/{it.steps}: loss {it.loss:.6g}, "
                       f"weights moved {it.movement:.2e}", err=True)
            state["last"] = now
    return cb


def _weights_changed(result) -> str:
    """What happened to the weights, in words (a learner may rescale them without a step)."""
    import numpy as np

    w, w0 = np.asarray(result.weights, float), np.asarray(result.initial_weights, float)
    soft = np.isfinite(w) & np.isfinite(w0)
    changed = soft & ~np.isclose(w, w0, rtol=1e-9, atol=0.0)
    n, total = int(changed.sum()), int(soft.sum())
    if n == 0:
        return "weights unchanged"
    pos = soft & (w0 > 0)
    ratio = w[pos] / w0[pos]
    zero_kept = bool(np.all(w[soft & ~pos] == w0[soft & ~pos]))
    if zero_kept and ratio.size and np.allclose(ratio, ratio[0], rtol=1e-9, atol=0.0):
        return (f"weights rescaled by {ratio[0]:.4g} (normalised; the MAP state does not depend "
                f"on their scale), none changed relative to the others")
    return f"{n} of {total} weights changed"


@click.command("learn")
@click.argument("model", metavar="MODEL.psl|CONFIG")
@solver_options
@click.option("-o", "--output", "output", default=None, callback=not_empty, help="the learned rule file to write")
@click.option("--in-place", is_flag=True, help="rewrite MODEL.psl itself")
@click.option("--force", is_flag=True, help="overwrite an existing -o file")
@click.option("--method", type=click.Choice(METHOD_CHOICES), default="bilevel-mse", show_default=True,
              help="bilevel-mse/-bce: fit the MAP state to the truth (implicit gradients); mle: the "
                   "reference 2.x MaxLikelihoodMPE; mple: pseudo-likelihood; perceptron: the 3.x default")
@click.option("--steps", type=Int(1, 100_000), default=None,
              help="most learning steps (default: the method's)")
@click.option("--step-size", type=Finite(min=0, min_open=True), default=None,
              help="base step size (default: the method's)")
@click.option("--l2", type=Finite(min=0), default=0.0, show_default=True, help="L2 regularisation")
@click.option("--seed", type=Int(), default=0, show_default=True, help="random seed (learning is deterministic)")
@click.option("--solver", "map_solver", type=click.Choice(["auto", "fast", "clarabel"]), default="auto",
              show_default=True, help="MAP solver during learning")
@click.option("--report", "report_path", default=None, callback=not_empty,
              help="write the weights and the losses as JSON")
@click.option("--category", default=None, help="also report the training categorical accuracy over PRED:ARG")
@click.option("-q", "--quiet", is_flag=True, help="no progress messages")
@executor_options
def command(model, data, schema, duplicates, missing_targets, blocks, accept_inaccurate, canonical,
            max_ground_rules, max_memory, time_limit, tolerance,
            output, in_place, force, method, steps, step_size, l2, seed, map_solver, report_path, category, quiet,
            executor, address):
    """Learn the weights of MODEL's rules from the truth in DATA.

    Writes LEARNED.psl: MODEL's text with only the weight tokens changed
    (comments, order and layout kept). Prints each rule's written and learned
    weight, and marks rules whose learned weight is below 1e-3 of the largest
    as "discarded by the data".
    """
    from pslc.learn.config import LearnConfig
    from pslc.learn.weights import format_table, learn, report

    t_start = time.perf_counter()
    out = check_output(model, output, in_place, force)
    for p in (out, Path(report_path) if report_path else None):
        if p is not None:
            check_creatable(p)  # before learning: a folder that is a file, or read-only, is PSL460
    cfg = LearnConfig(method=method, steps=steps, step_size=step_size, l2=l2, seed=seed, solver=map_solver)
    stage(quiet, f"loading {model}" + (f" and {data}" if data else ""))
    from pslc.pipeline import load_inputs

    inputs = load_inputs(model, data, schema, split="learn", duplicates=duplicates)
    for d in inputs.dataset.diagnostics:
        if d.severity is Severity.WARNING and not quiet:
            click.echo(render([d], "concise"), err=True)
    stage(quiet, f"grounding {len(inputs.model.rules)} rules")
    compiled = compile_from_options(inputs, max_ground_rules, blocks, missing_targets,
                                    database=inputs.dataset.infer, tolerance=tolerance, time_limit=time_limit,
                                    accept_inaccurate=accept_inaccurate, canonical=canonical,
                                    max_memory=max_memory, executor=executor, address=address)
    prog = compiled.program
    stage(quiet, f"learning ({method}): {prog.n_atoms:,} atoms, {prog.n_potentials:,} potentials, "
                 f"{prog.n_constraints:,} constraints")
    result = learn(compiled, config=cfg, callback=_progress(quiet))
    for d in result.notes:
        if not quiet:
            click.echo(render([d], "concise"), err=True)
    from pslc.learn.sanity import diverged_weights

    bad = diverged_weights(inputs.model, result.weights, step_size)
    if bad is not None:
        raise ConfigError(bad)
    text = learned_text(inputs.model, result.weights)
    make_parents(out, lambda t: click.echo(t, err=True))  # says which folders it made
    write_atomic(out, text)
    timings = {"load_s": inputs.timings["load_s"], "ground_s": compiled.timings["ground_s"],
               "compile_s": compiled.timings["compile_s"], "learn_s": result.seconds}
    extra = {"model": inputs.model_path, "data": inputs.data_path, "output": str(out), "timings": timings}
    if category:
        from pslc.learn.evaluate import evaluate_solution

        sol = compiled.with_weights(result.weights).solve()
        extra["training_metrics"] = {k: v for k, v in evaluate_solution(sol, category=category).items()
                                     if k != "per_predicate"}
    timings["total_s"] = time.perf_counter() - t_start
    doc = report(inputs.model, result, **extra)
    if report_path:
        rp = Path(report_path)
        make_parents(rp, lambda t: click.echo(t, err=True))  # says which folders it made
        write_json(rp, doc)
    click.echo(format_table(inputs.model, result))
    n_disc = int(result.discarded().sum())
    if not quiet:
        for dup in inputs.model.duplicates:
            line = inputs.model.source.line_col(dup.node.span.start)[0]
            click.echo(f"note: the rule at line {line} repeats the rule at line "
                       f"{inputs.model.rule_line(inputs.model.rules[dup.kept])} and is dropped (as the "
                       "reference does); its weight is left as written", err=True)
        if not result.converged and result.stop_reason == "steps":
            click.echo(f"note: stopped at the step limit ({len(result.history)} steps) [PSL716]", err=True)
        msg = f"{result.method}: {len(result.history)} steps ({result.stop_reason}), loss {result.loss:.6g}, " \
              f"{_weights_changed(result)}, " \
              f"{result.seconds:.2f} s learning, {timings['total_s']:.2f} s in all -> {out}"
        if n_disc:
            msg += f"; {n_disc} rule{'s' if n_disc > 1 else ''} discarded by the data [PSL715]"
        click.echo(msg, err=True)
        if "training_metrics" in extra and "categorical_accuracy" in extra["training_metrics"]:
            click.echo(f"training categorical accuracy ({category}): "
                       f"{extra['training_metrics']['categorical_accuracy']:.4f}", err=True)
