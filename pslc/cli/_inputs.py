"""Loading a model and its data for the commands that solve (infer, compile, learn, audit, explain)."""

from __future__ import annotations

import json
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import click

from pslc.diagnostics import Diagnostic
from pslc.errors import ConfigError

CONFIG_SUFFIXES = (".json", ".yaml", ".yml")


@dataclass
class Inputs:
    model: object  # ir.Model
    dataset: object  # pslc.data.load.DataSet
    model_path: str
    data_path: str
    timings: dict


def load_inputs(model_arg: str, data_arg: str | None, schema: str | None = None,
                split: str = "infer", duplicates: str = "first") -> Inputs:
    """``MODEL.psl --data DATA`` or ``CONFIG.json|yaml`` (rules taken from the config)."""
    import time

    from pslc.data.load import load_database

    t0 = time.perf_counter()
    if data_arg is None:
        if not model_arg.lower().endswith(CONFIG_SUFFIXES):
            raise ConfigError(Diagnostic(
                "PSL401", "no data given", path=model_arg,
                help="use `pslc infer MODEL.psl --data DATA` (a config, a .data file or a folder of "
                     "TSV files), or `pslc infer CONFIG.json` with `rules` in the config"))
        dataset = load_database(model_arg, partition=split)
        rules = dataset.rules if split == "infer" else (dataset.learn_rules or dataset.rules)
        if rules is None:
            raise ConfigError(Diagnostic("PSL401", "config has no `rules`", path=model_arg,
                                         help="add `\"rules\": \"model.psl\"` (or a list of rule strings)"))
        model = _model_from_rules(rules, model_arg, schema, duplicates)
        dataset = load_database(model_arg, model=model, partition=split)
        data_path = model_arg
    else:
        model = _load_model(model_arg, schema, duplicates)
        dataset = load_database(data_arg, model=model, partition=split)
        data_path = data_arg
    return Inputs(model, dataset, model_arg, data_path, {"load_s": time.perf_counter() - t0})


def _load_model(path: str, schema: str | None, duplicates: str):
    from pslc.api import load

    model = load(path, schema=schema)
    return _apply_duplicates(model, duplicates)


def _model_from_rules(rules, config_path: str, schema: str | None, duplicates: str):
    from pslc.model.load import model_from_text

    if isinstance(rules, (list, tuple)):  # positions in the config, its declarations (lint's reading)
        from pslc.lint.config_rules import config_model

        model, diags = config_model(config_path, schema)
        if any(d.severity.value == "error" for d in diags):
            from pslc.errors import ParseError

            raise ParseError(diags)
        if model is None:  # the rules of a split (`learn.rules`): read as one text
            model = model_from_text("\n".join(rules), path=f"{config_path}#rules")
        return _apply_duplicates(model, duplicates)
    return _load_model(str(rules), schema, duplicates)


def _apply_duplicates(model, policy: str):
    if policy == "first":
        return model
    from pslc.lint.policy import apply_duplicate_policy

    return apply_duplicate_policy(model, policy)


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
    if create:
        out.mkdir(parents=True, exist_ok=True)
    return out


def write_atomic(path: Path, text: str) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="\n") as f:
            f.write(text)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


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
