"""The front end, once: read -> parse -> declarations -> resolve -> duplicate policy.

Every command and every library entry point that turns rule text into a model
calls :func:`front_end` (directly, or through :func:`load` / :func:`model_from_text`),
so the checks that depend on declarations run the same whatever the declarations
come from: a schema file beside the rules, ``--schema FILE``, or the data itself
(a PSL 2.4 runtime config in JSON/YAML, a PSL 2.3 ``.data`` file).

The declarations used, in order:

1. the explicit schema (a :class:`Schema` or a path: a ``.schema.toml``, a
   runtime config or a ``.data`` file), else the schema found beside the rules;
2. merged with the declarations of the data when the data is a runtime config or
   a ``.data`` file: a predicate declared by both keeps the schema's declaration
   (it is the richer one: argument names, domains); one declared only by the data
   is added.

Nothing here prints or exits; this module imports neither numpy nor the solver.

Example:
    >>> fe = front_end(SourceFile("<string>", "1: Q(X) >> B(X)"),
    ...                schema=Schema(predicates={"B": PredicateDecl(name="B", arity=1)}))
    >>> [d.code for d in fe.diagnostics]
    ['PSL101']
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from pslc._gc import gc_paused
from pslc.diagnostics import Diagnostic, Severity
from pslc.errors import ConfigError, ParseError
from pslc.model import ir
from pslc.model.policy import Policy, apply_duplicate_policy
from pslc.model.schema import PredicateDecl, Schema, find_schema, load_schema_file
from pslc.source import SourceFile
from pslc.textio import not_a_regular_file

SchemaArg = Schema | str | os.PathLike | None
#: data sources that carry declarations of their own
DECLARING_SUFFIXES = (".json", ".yaml", ".yml", ".data")


# --------------------------------------------------------------- reading ----
def _unreadable(path: str, message: str, help: str) -> Diagnostic:
    return Diagnostic("PSL280", message, path=path, help=help)


def normalize_newlines(text: str) -> str:
    """``\\r\\n`` and a lone ``\\r`` become ``\\n`` (as the reference's lexer reads them)."""
    if "\r" not in text:
        return text
    return text.replace("\r\n", "\n").replace("\r", "\n")


def read_rule_file(path: str | os.PathLike) -> tuple[SourceFile | None, list[Diagnostic]]:
    """Read a rule file as UTF-8 text, or explain why it cannot be read.

    Returns ``(source, [])`` or ``(None, [diagnostic])``: a missing file, a
    directory, an unreadable, binary or non-UTF-8 file. A UTF-8 byte-order
    mark is dropped and ``\\r\\n`` and lone ``\\r`` line ends become ``\\n``.
    """
    name = os.fspath(path)
    p = Path(name)
    if p.is_dir():
        return None, [_unreadable(name, f"`{name}` is a directory",
                                  f"pass the rule files in it, such as `{name.rstrip('/')}/*.psl`")]
    kind = not_a_regular_file(name)
    if kind not in (None, "missing"):  # a FIFO would block, /dev/zero never end
        return None, [_unreadable(name, f"`{name}` is {kind}, not a rule file",
                                  "name a regular file (`-` reads the rules from standard input)")]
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
        good = normalize_newlines(data[:e.start].decode("utf-8", errors="replace"))
        line = good.count("\n") + 1
        col = len(good) - (good.rfind("\n") + 1) + 1
        return None, [Diagnostic("PSL281", f"`{name}` is not UTF-8: byte `0x{data[e.start]:02x}` "
                                           "cannot be decoded", path=name, line=line, column=col,
                                 help="save the file as UTF-8 (for example `iconv -f latin1 -t utf-8`)")]
    return SourceFile(name, normalize_newlines(text)), []


# ---------------------------------------------------------- declarations ----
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


def data_declarations(data) -> tuple[Schema | None, list[Diagnostic]]:
    """The declarations a data source carries: those of a PSL 2.4 runtime config
    (JSON/YAML) or a PSL 2.3 ``.data`` file; ``None`` for a folder of TSV files, a
    dict or a database (they declare nothing beyond the rows).

    A config the schema reader cannot take (a predicate key without an arity, say)
    declares nothing here; the data loader reports its problems with positions.
    """
    if not isinstance(data, (str, os.PathLike)):
        return None, []
    path = Path(data)
    if path.suffix.lower() not in DECLARING_SUFFIXES or not path.is_file():
        return None, []
    try:
        return load_schema_file(path), []
    except ConfigError:
        return None, []


def merge_declarations(schema: Schema | None, data: Schema | None) -> Schema | None:
    """``schema``'s declarations plus those only ``data`` declares (see the module)."""
    if data is None or not data.predicates:
        return schema
    if schema is None:
        return data
    preds: dict[str, PredicateDecl] = dict(schema.predicates)
    for key, decl in data.predicates.items():
        preds.setdefault(key, decl)
    origin = schema.origin if schema.origin == data.origin else f"{schema.origin} and {data.origin}"
    return Schema(predicates=preds, origin=origin, partition_by=schema.partition_by)


def _inferred_note(name: str) -> Diagnostic:
    stem = Path(name).stem if name and not name.startswith("<") else "rules"
    return Diagnostic("PSL120", "no schema found: predicates are inferred from their use", path=name,
                      help=f"declare them in `{stem}.schema.toml` beside the rules, or pass "
                           "`--schema FILE`; checks that need declarations were skipped")


# ------------------------------------------------------------- front end ----
@dataclass(frozen=True)
class FrontEnd:
    """What the front end made of one rule text."""

    model: ir.Model
    #: the declarations the model was resolved with (``None``: inferred from use)
    declarations: Schema | None
    #: parse, declaration and resolution diagnostics, in that order
    diagnostics: list[Diagnostic]

    @property
    def errors(self) -> list[Diagnostic]:
        return [d for d in self.diagnostics if d.severity is Severity.ERROR]

    def model_or_raise(self) -> ir.Model:
        """The model, or :class:`ParseError` with every diagnostic when there is an error."""
        if self.errors:
            raise ParseError(self.diagnostics)
        return self.model


def front_end(source: SourceFile, *, schema: SchemaArg = None, rules_path: str | None = None,
              data=None, duplicates: Policy = "first", find: bool = True, parse=None,
              resolve_cache=None) -> FrontEnd:
    """Parse and resolve ``source`` with the declarations of ``schema`` and ``data``.

    Args:
        source: the rule text.
        schema: a :class:`Schema` or a schema path; by default the one beside ``rules_path``.
        rules_path: where the rules live (locates the schema beside them).
        data: the data source, when the rules are to be solved: its declarations
            (runtime config, ``.data`` file) take part.
        duplicates: the duplicate-rule policy applied to the model.
        find: look for a schema beside ``rules_path`` when none is given.
        parse: ``source -> (ast.Program, diagnostics)``, :func:`pslc.syntax.parse.parse_source`
            by default; the rules inside a runtime config are parsed string by string in
            place (:mod:`pslc.lint.config_rules`); the language server passes its
            incremental parser (:mod:`pslc.lsp.incremental`).
        resolve_cache: a :class:`pslc.model.resolve.ResolveCache` kept between calls
            on the same document (the language server's), or ``None``.
    """
    from pslc.model.resolve import resolve

    if parse is None:
        from pslc.syntax.parse import parse_source as parse

    with gc_paused():  # parse and resolve build large acyclic structures
        program, diags = parse(source)
        decls, schema_diags = resolve_schema(schema, rules_path if find else None)
        from_data, data_diags = data_declarations(data)
        decls = merge_declarations(decls, from_data)
        model, resolve_diags = resolve(program, decls, resolve_cache)
    if decls is None and not schema_diags:
        schema_diags = [_inferred_note(source.name)]
    if duplicates != "first":
        model = apply_duplicate_policy(model, duplicates)
    return FrontEnd(model, decls, diags + schema_diags + data_diags + resolve_diags)


def load(path: str | os.PathLike, schema: SchemaArg = None, *, data=None,
         duplicates: Policy = "first") -> ir.Model:
    """Parse and resolve a rule file, with the schema beside it unless one is given
    (and the declarations of ``data``, see :func:`front_end`).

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
    fe = front_end(source, schema=schema, rules_path=os.fspath(path), data=data, duplicates=duplicates)
    return fe.model_or_raise()


def model_from_text(text: str, path: str | None = None, schema: SchemaArg = None, *, data=None,
                    duplicates: Policy = "first") -> ir.Model:
    """Parse and resolve rule text (no schema is looked for beside ``path``).

    Raises:
        ParseError: with every syntax and resolution error of the text.
    """
    source = SourceFile(path or "<string>", normalize_newlines(text))
    fe = front_end(source, schema=schema, data=data, duplicates=duplicates, find=False)
    if fe.errors:
        raise ParseError(fe.errors)
    return fe.model
