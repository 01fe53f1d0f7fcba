"""Linting rule files and text: the front end (:func:`pslc.front.front_end`), then the checks.

Example:
    >>> diags = lint_text("1: Lived(P, L) & Lived(Q, L2) >> Knows(P, Q)")
    >>> [(d.code, d.severity.value) for d in diags][:2]
    [('PSL120', 'info'), ('PSL201', 'warning')]
"""

from __future__ import annotations

import os
from collections.abc import Iterable

from pslc._gc import gc_paused
from pslc.config import LintConfig, PslcConfig, load_config
from pslc.diagnostics import Diagnostic
from pslc.lint.engine import lint_model
from pslc.front import SchemaArg, front_end, normalize_newlines, read_rule_file
from pslc.source import SourceFile


# --------------------------------------------------------------- linting ----
def _config_for(config: PslcConfig | LintConfig | None, path: str | None) -> PslcConfig:
    if isinstance(config, LintConfig):
        return PslcConfig(lint=config)
    if config is not None:
        return config
    return load_config(start=path) if path else PslcConfig()


def lint_source(source: SourceFile, schema: SchemaArg = None,
                config: PslcConfig | LintConfig | None = None,
                rules_path: str | None = None, *, data=None) -> list[Diagnostic]:
    """Lint an already read source file (see :func:`lint_text`); ``data``: a data
    source whose declarations take part (see :func:`pslc.front.front_end`)."""
    cfg = _config_for(config, rules_path)
    with gc_paused():  # over the whole run; the model is freed (by reference counting) before it resumes
        return _lint_front(source, schema, cfg, rules_path, data)


def _lint_front(source: SourceFile, schema: SchemaArg, cfg: PslcConfig, rules_path: str | None,
                data) -> list[Diagnostic]:
    fe = front_end(source, schema=schema, rules_path=rules_path, data=data)
    return lint_model(fe.model, fe.diagnostics, cfg, schema=fe.declarations)


def lint_text(text: str, path: str | None = None, schema: SchemaArg = None,
              config: PslcConfig | LintConfig | None = None, *, data=None) -> list[Diagnostic]:
    """Lint rule text; ``path`` names it and locates its schema and config.

    Raises:
        ConfigError: the configuration found for ``path`` is invalid.
    """
    source = SourceFile(path or "<string>", normalize_newlines(text))
    return lint_source(source, schema, config, path, data=data)


def lint_file(path: str | os.PathLike, schema: SchemaArg = None,
              config: PslcConfig | LintConfig | None = None, *, data=None) -> list[Diagnostic]:
    """Lint one rule file; an unreadable file gives its diagnostic."""
    source, diags = read_rule_file(path)
    if source is None:
        return diags
    return lint_source(source, schema, config, os.fspath(path), data=data)


def lint(paths: str | os.PathLike | Iterable[str | os.PathLike],
         config: PslcConfig | LintConfig | None = None, schema: SchemaArg = None, *,
         data=None) -> list[Diagnostic]:
    """Lint rule files; returns every diagnostic, file by file.

    Args:
        paths: one path or several.
        config: the settings; by default each file's nearest ``pslc.toml`` or
            ``pyproject.toml`` (``[tool.pslc]``).
        schema: declarations for every file; by default each file's own.
        data: a data source whose declarations (runtime config, ``.data`` file) take part.

    Raises:
        ConfigError: a configuration file is invalid.
    """
    if isinstance(paths, (str, os.PathLike)):
        paths = [paths]
    out: list[Diagnostic] = []
    for p in paths:
        out.extend(lint_file(p, schema, config, data=data))
    return out
