"""Command-line options for streaming inference and the executor (``pslc infer``, ``pslc learn``)."""

from __future__ import annotations

import click

from pslc.diagnostics import Diagnostic
from pslc.errors import ConfigError


def executor_options(f):
    f = click.option("--address", default=None, envvar="RAY_ADDRESS", show_envvar=True,
                     help="Ray cluster to connect to (HOST:PORT or ray://HOST:PORT); default: start a local one")(f)
    f = click.option("--executor", type=click.Choice(["local", "ray"]), default="local", show_default=True,
                     help="where independent blocks (and, with --stream, batches) are solved: "
                          "forked local processes or a Ray cluster")(f)
    return f


def stream_options(f):
    from pslc.cli._params import Finite

    f = click.option("--batch-mb", type=Finite(min=0.01, max=1e6), default=1.0, show_default=True,
                     help="with --stream: input MiB per batch (memory grows with it)")(f)
    f = click.option("--partition-by", "partition_by", default=None, metavar="VAR",
                     help="with --stream: the variable that partitions the rules (default: found)")(f)
    f = click.option("--stream", is_flag=True,
                     help="ground, solve and write one batch of partitions at a time (bounded memory, "
                          "resumable); needs rules partitioned by one argument")(f)
    return f


def executor_from(kind: str, address: str | None, workers: int, tasks_per_worker: int | None = None):
    from pslc.executor import Executor

    return Executor(kind, workers=workers, address=address if kind == "ray" else None,
                    tasks_per_worker=tasks_per_worker)


def partitioning_for(model, variable: str | None):
    """The model's partitioning (by ``--partition-by VAR``, else by the schema's
    ``partition_by`` argument, else found), or a PSL462 error saying why there is none."""
    from pslc.stream.partition import by_argument, detect

    if variable is None and model.partition_by:
        part, diag = by_argument(model, model.partition_by)
        if diag is not None:
            raise ConfigError(diag)
        return part
    part, why = detect(model, variable)
    if part is None:
        asked = f" by {variable}" if variable else ""
        raise ConfigError(Diagnostic(
            "PSL462", f"the rules are not partitioned{asked}: {why}", path=model.source.name,
            help="drop --stream (the whole program is solved at once, in independent blocks)"
                 + ("" if variable else ", or name the variable with --partition-by")))
    return part


def run_stream(model_arg, data, schema, duplicates, out, *, partition_by, batch_mb, ground_config, solver,
               executor, quiet, evaluate) -> dict:
    """``pslc infer --stream``: the model is read here; the data only by the stream."""
    from pslc.front import load
    from pslc.pipeline import CONFIG_SUFFIXES, model_of_config
    from pslc.stream.run import StreamConfig, stream_infer

    if evaluate:
        raise ConfigError(Diagnostic("PSL461", "--eval and --category are not available with --stream",
                                     help="evaluate the written predictions afterwards: "
                                          "`pslc evaluate OUT --truth DATA`"))
    if data is None:
        if not model_arg.lower().endswith(CONFIG_SUFFIXES):
            raise ConfigError(Diagnostic("PSL401", "no data given", path=model_arg,
                                         help="use `pslc infer MODEL.psl --data DATA --stream`"))
        from pslc.data.config import SpecError, load_spec
        from pslc.errors import DataError

        try:
            rules = load_spec(model_arg).rules
        except SpecError as e:
            raise DataError(e.diagnostics) from None
        model = model_of_config(model_arg, rules, schema, duplicates)
        data = model_arg
    else:
        # the one front end, with the data's declarations (as `pslc infer` without --stream)
        model = load(model_arg, schema=schema, data=data, duplicates=duplicates)
    part = partitioning_for(model, partition_by)
    cfg = StreamConfig(batch_bytes=int(batch_mb * 2**20), executor=executor)
    out.mkdir(parents=True, exist_ok=True)
    say = (lambda s: None) if quiet else (lambda s: click.echo(s, err=True))
    doc = stream_infer(model, data, out, part, ground_config=ground_config, solver=solver, config=cfg,
                       progress=say)
    doc["model"], doc["data"] = model_arg, str(data)
    doc["duplicates_dropped"] = [{"line": model.source.line_col(d.node.span.start)[0], "weight": d.weight,
                                  "same_as_line": model.rule_line(model.rules[d.kept])} for d in model.duplicates]
    return doc
