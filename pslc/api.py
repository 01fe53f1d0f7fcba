"""The front end as library calls: load a rule file, lint files or text.

Nothing here prints or exits: problems come back as diagnostics (``lint*``) or
as a :class:`~pslc.errors.PslcError` carrying them (``load``).

Example:
    >>> diags = lint_text("1: Lived(P, L) & Lived(Q, L2) >> Knows(P, Q)")
    >>> [(d.code, d.severity.value) for d in diags][:2]
    [('PSL120', 'info'), ('PSL201', 'warning')]
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from pathlib import Path

from pslc._gc import gc_paused
from pslc.config import LintConfig, PslcConfig, load_config
from pslc.diagnostics import Diagnostic, Severity
from pslc.errors import ConfigError, ParseError
from pslc.model import ir
from pslc.model.schema import Schema, find_schema, load_schema_file
from pslc.source import SourceFile

SchemaArg = Schema | str | os.PathLike | None


# --------------------------------------------------------------- reading ----
def _unreadable(path: str, message: str, help: str) -> Diagnostic:
    return Diagnostic("PSL280", message, path=path, help=help)


def read_rule_file(path: str | os.PathLike) -> tuple[SourceFile | None, list[Diagnostic]]:
    """Read a rule file as UTF-8 text, or explain why it cannot be read.

    Returns ``(source, [])`` or ``(None, [diagnostic])``: a missing file, a
    directory, an unreadable, binary or non-UTF-8 file. A UTF-8 byte-order
    mark is dropped and ``\\r\\n`` line ends become ``\\n``.
    """
    name = os.fspath(path)
    p = Path(name)
    if p.is_dir():
        return None, [_unreadable(name, f"`{name}` is a directory",
                                  f"pass the rule files in it, such as `{name.rstrip('/')}/*.psl`")]
    try:
        data = p.read_bytes()
    except FileNotFoundError:
        return None, [_unreadable(name, f"`{name}` does not exist",
                                  "check the path; rule files usually end in `.psl`")]
    except PermissionError:
        return None, [_unreadable(name, f"cannot read `{name}`: permission denied",
                                  "check the file's permissions")]
    except OSError as e:
        return None, [_unreadable(name, f"cannot read `{name}`: {e.strerror or e}",
                                  "check that the path names a regular file")]
    if b"\x00" in data:
        return None, [Diagnostic("PSL281", f"`{name}` is a binary file, not rule text", path=name,
                                 help="rule files are UTF-8 text; check that the right file was given")]
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        good = data[:e.start].decode("utf-8", errors="replace")
        line = good.count("\n") + 1
        col = len(good) - (good.rfind("\n") + 1) + 1
        return None, [Diagnostic("PSL281", f"`{name}` is not UTF-8: byte `0x{data[e.start]:02x}` "
                                           "cannot be decoded", path=name, line=line, column=col,
                                 help="save the file as UTF-8 (for example `iconv -f latin1 -t utf-8`)")]
    return SourceFile(name, text.replace("\r\n", "\n")), []


def resolve_schema(schema: SchemaArg, rules_path: str | None) -> tuple[Schema | None, list[Diagnostic]]:
    """The declarations to use: given, loaded from a path, or found beside the rules."""
    if isinstance(schema, Schema):
        return schema, []
    path = Path(schema) if schema is not None else (
        find_schema(Path(rules_path)) if rules_path else None)
    if path is None:
        return None, []
    try:
        return load_schema_file(path), []
    except ConfigError as e:
        return None, list(e.diagnostics)


def _inferred_note(name: str) -> Diagnostic:
    stem = Path(name).stem if name and not name.startswith("<") else "rules"
    return Diagnostic("PSL120", "no schema found: predicates are inferred from their use", path=name,
                      help=f"declare them in `{stem}.schema.toml` beside the rules, or pass "
                           "`--schema FILE`; checks that need declarations were skipped")


# ---------------------------------------------------------------- models ----
_gc_paused = gc_paused  # over a whole front-end run: parse, resolve and lint


def _front(source: SourceFile, schema: SchemaArg, rules_path: str | None):
    from pslc.model.resolve import resolve
    from pslc.syntax.parse import parse_source

    program, diags = parse_source(source)
    decls, schema_diags = resolve_schema(schema, rules_path)
    model, resolve_diags = resolve(program, decls)
    if decls is None and not schema_diags:
        schema_diags = [_inferred_note(source.name)]
    return model, decls, diags + schema_diags + resolve_diags


def load(path: str | os.PathLike, schema: SchemaArg = None) -> ir.Model:
    """Parse and resolve a rule file, with the schema beside it unless one is given.

    Raises:
        ParseError: with every diagnostic of the file when it cannot be read or
            has any error.

    Example:
        >>> model = load("rules/street/paper.psl")
        >>> len(model.rules), len(model.duplicates), model.predicate("istype").open
        (20, 1, True)
    """
    source, diags = read_rule_file(path)
    if source is None:
        raise ParseError(diags)
    with _gc_paused():
        model, _, diags = _front(source, schema, os.fspath(path))
        if any(d.severity is Severity.ERROR for d in diags):
            raise ParseError(diags)
        return model


# --------------------------------------------------------------- linting ----
def _config_for(config: PslcConfig | LintConfig | None, path: str | None) -> PslcConfig:
    if isinstance(config, LintConfig):
        return PslcConfig(lint=config)
    if config is not None:
        return config
    return load_config(start=path) if path else PslcConfig()


def lint_source(source: SourceFile, schema: SchemaArg = None,
                config: PslcConfig | LintConfig | None = None,
                rules_path: str | None = None) -> list[Diagnostic]:
    """Lint an already read source file (see :func:`lint_text`)."""
    cfg = _config_for(config, rules_path)
    with _gc_paused():  # the model is freed (by reference counting) before it resumes
        return _lint_front(source, schema, cfg, rules_path)


def _lint_front(source: SourceFile, schema: SchemaArg, cfg: PslcConfig,
                rules_path: str | None) -> list[Diagnostic]:
    from pslc.lint import lint_model

    model, decls, diags = _front(source, schema, rules_path)
    return lint_model(model, diags, cfg, schema=decls)


def lint_text(text: str, path: str | None = None, schema: SchemaArg = None,
              config: PslcConfig | LintConfig | None = None) -> list[Diagnostic]:
    """Lint rule text; ``path`` names it and locates its schema and config.

    Raises:
        ConfigError: the configuration found for ``path`` is invalid.
    """
    source = SourceFile(path or "<string>", text.replace("\r\n", "\n"))
    return lint_source(source, schema, config, path)


def lint_file(path: str | os.PathLike, schema: SchemaArg = None,
              config: PslcConfig | LintConfig | None = None) -> list[Diagnostic]:
    """Lint one rule file; an unreadable file gives its diagnostic."""
    source, diags = read_rule_file(path)
    if source is None:
        return diags
    return lint_source(source, schema, config, os.fspath(path))


def lint(paths: str | os.PathLike | Iterable[str | os.PathLike],
         config: PslcConfig | LintConfig | None = None, schema: SchemaArg = None) -> list[Diagnostic]:
    """Lint rule files; returns every diagnostic, file by file.

    Args:
        paths: one path or several.
        config: the settings; by default each file's nearest ``pslc.toml`` or
            ``pyproject.toml`` (``[tool.pslc]``).
        schema: declarations for every file; by default each file's own.

    Raises:
        ConfigError: a configuration file is invalid.
    """
    if isinstance(paths, (str, os.PathLike)):
        paths = [paths]
    out: list[Diagnostic] = []
    for p in paths:
        out.extend(lint_file(p, schema, config))
    return out
