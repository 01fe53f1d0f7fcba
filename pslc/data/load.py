"""``load_database``: any supported data source to checked object databases.

Sources (see :mod:`pslc.data.config`, which picks the reader): a PSL 2.4 runtime config (JSON or YAML), a
PSL 2.3 ``.data`` file, a folder of ``<pred>_obs|_targets|_truth.tsv`` files, or
Python objects. The result is a :class:`DataSet`: the database for inference (and
for learning when the source splits its data), the rules a config names, and the
predicate declarations the data implies.

Every problem is a diagnostic with its file and line; all of them (at most 20 per
file, then a count) are raised together in one :class:`~pslc.errors.DataError`.
Warnings and notes of a successful load are in :attr:`DataSet.diagnostics`.

Checks beyond the reference's: the same atom twice with different values (PSL410),
an atom both observed and a target (PSL412, the reference's issue #226), targets for
a closed predicate (PSL413), data for an undeclared predicate (PSL414), tab/space
confusion (PSL407). A missing target that a rule needs is found while grounding:
the grounder reports it with :func:`missing_target_diagnostic` (PSL416).
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from pslc.data.config import load_spec
from pslc.data.database import AtomRows, ObjectDatabase
from pslc.data.rows import table_from_rows
from pslc.data.spec import PARTS, SPLITS, DataSpec, Item, PredicateSpec, SpecError
from pslc.data.tsv import MAX_ERRORS, Table, intern_table, read_table
from pslc.diagnostics import Diagnostic, Severity
from pslc.errors import DataError
from pslc.model.schema import PredicateDecl, Schema

if TYPE_CHECKING:
    from pslc.model import ir
    from pslc.source import SourceFile, Span

# the database partition of each data section
DB_PARTITION = {"observations": "observed", "targets": "targets", "truth": "truth"}


@dataclass
class DataSet:
    """What :func:`load_database` loaded.

    Attributes:
        infer: the database for inference: the data of split ``all`` plus the split
            named by ``partition`` (``infer`` by default).
        learn: the database for weight learning (``all`` plus ``learn``), or ``None``
            when the source has no learn-specific data (then learn on ``infer``).
        validation: likewise for a ``validation`` split, or ``None``.
        rules: the rules a config names: a path to a ``.psl`` file (resolved against the
            config's folder) or a list of rule strings; the split's own ``rules`` win.
            ``None`` for other sources.
        learn_rules: the rules for learning (the ``learn`` block's, else ``rules``).
        declarations: a :class:`~pslc.model.schema.Schema` from what the data says, for
            the ``infer`` database: each predicate's arity, and open iff it has targets,
            ``force-open``, or is declared ``open`` (``.data`` files, the model).
        origin: the config, ``.data`` file or folder (``None`` for Python objects).
        kind: ``"config"``, ``"data"``, ``"directory"`` or ``"python"``.
        options: the config's ``options`` merged with those of the chosen split.
        diagnostics: warnings and notes (errors are raised instead).
    """

    infer: ObjectDatabase
    learn: ObjectDatabase | None = None
    validation: ObjectDatabase | None = None
    rules: str | Path | list[str] | None = None
    learn_rules: str | Path | list[str] | None = None
    declarations: Schema = field(default_factory=Schema)
    origin: Path | None = None
    kind: str = "python"
    options: dict[str, str] = field(default_factory=dict)
    diagnostics: list[Diagnostic] = field(default_factory=list)
    _sources: dict = field(default_factory=dict, repr=False)

    def database(self, split: str = "infer") -> ObjectDatabase | None:
        return {"infer": self.infer, "learn": self.learn, "validation": self.validation}[split]

    def where(self, predicate: str, partition: str, row: int, split: str = "infer") -> tuple[str | None, int | None]:
        """(path, line) that row ``row`` of ``predicate``'s ``partition`` (``observed``,
        ``targets``, ``truth``) came from, for messages."""
        src = self._sources.get((split, predicate.upper(), partition))
        db = self.database(split)
        if src is None or db is None:
            return None, None
        paths, file_idx = src
        rows = getattr(db.predicate(predicate), partition)
        line = int(rows.lines[row]) if rows.lines is not None else None
        return paths[int(file_idx[row])], line


# -- diagnostics for the grounder --------------------------------------------------------------
def format_atom(pred_name: str, args: Sequence[str]) -> str:
    return f"{pred_name.upper()}(" + ", ".join(f"'{a}'" for a in args) + ")"


def missing_target_diagnostic(pred_name: str, args: Sequence[str], rule_line: int | None,
                              path: str | None, *, rule_text: str | None = None,
                              targets_path: str | None = None, count: int = 1,
                              source: SourceFile | None = None, span: Span | None = None) -> Diagnostic:
    """The PSL416 diagnostic for an open atom that a ground rule needs but that is
    neither a target nor observed.

    Args:
        pred_name, args: the atom (constants as text).
        rule_line, path: where the rule is (the rule file and its 1-based line).
        rule_text: the rule, for a note.
        targets_path: the predicate's targets file, if one, for the help line.
        count: how many such atoms the grounder found (the others are summarised).
        source, span: the rule file and the atom's span in it, when the grounder has them
            (then the diagnostic shows the rule with carets under the atom).
    """
    atom = format_atom(pred_name, args)
    where = f"the rule on line {rule_line}" if rule_line is not None else "a rule"
    notes = []
    if rule_text:
        notes.append(f"rule: {rule_text.strip()}")
    if count > 1:
        notes.append(f"{count - 1} more open atom{'s' if count > 2 else ''} of this rule "
                     f"{'are' if count > 2 else 'is'} missing too")
    notes.append("the reference throws PersistedAtomManagementException here")
    tgt = f"`{targets_path}`" if targets_path else f"the targets of {pred_name.upper()}"
    return Diagnostic(
        "PSL416", f"open atom {atom} is needed by {where} but is not a target", path=path,
        line=rule_line, notes=tuple(notes), source=source, span=span,
        label="not a target" if span is not None else "",
        help=f"add `{chr(9).join(args)}` to {tgt} (every open atom a rule reaches must be a target "
             f"or observed), or make {pred_name.upper()} closed (no targets) so that missing atoms are 0")


def _rule_predicates(rule) -> set[int]:
    out: set[int] = set()
    for a in getattr(rule, "positive", ()) + getattr(rule, "negative", ()):
        if a.predicate >= 0:
            out.add(a.predicate)
    for t in getattr(rule, "terms", ()):
        if t.atom.predicate >= 0:
            out.add(t.atom.predicate)
    return out


def check_targets_cover(model: ir.Model, db: ObjectDatabase) -> list[Diagnostic]:
    """Warnings (PSL416) for open predicates that a rule uses but that have no targets
    at all, so that any ground rule reaching one of their atoms must fail.

    The exact check, per ground atom, needs the groundings: the grounder does it and
    builds its errors with :func:`missing_target_diagnostic`.
    """
    out = []
    used: dict[int, int] = {}
    for rule in model.rules:
        for pid in _rule_predicates(rule):
            used.setdefault(pid, model.rule_line(rule))
    for pid, line in sorted(used.items()):
        pred = model.predicates[pid]
        pd = db.predicates.get(pred.name)
        if pd is None or pd.closed or len(pd.targets):
            continue
        out.append(Diagnostic(
            "PSL416", f"open predicate {pred.name} has no targets, but the rule on line {line} uses it",
            severity=Severity.WARNING, path=model.source.name, line=line,
            help=f"give {pred.name} targets (every atom a rule can reach), or drop `force-open` "
                 "so that it is closed"))
    return out


# -- loading --------------------------------------------------------------------------------
class _Reader:
    """Reads every item of a spec once (files are cached by path and arity)."""

    def __init__(self, max_errors: int):
        self.max_errors = max_errors
        self.cache: dict[tuple, Table] = {}

    def table(self, item: Item, arity: int | None, part: str, pred: str) -> Table:
        if item.path is not None:
            key = (str(item.path), arity, part)
            t = self.cache.get(key)
            if t is None:
                t = read_table(item.path, arity, part, predicate=pred, max_errors=self.max_errors)
                self.cache[key] = t
                if arity is None and t.arity:  # the guess is the arity: reuse the table
                    self.cache.setdefault((str(item.path), t.arity, part), t)
            return t
        key = (id(item), arity, part)
        t = self.cache.get(key)
        if t is None:
            if item.rows is not None:
                t = table_from_rows(item.rows, arity, part, label=item.origin or "<config>", line=item.line,
                                    predicate=pred, inline=True, max_errors=self.max_errors)
            else:
                t = table_from_rows(item.obj, arity, part, label=item.origin or "<python>",
                                    predicate=pred, max_errors=self.max_errors)
            self.cache[key] = t
            if arity is None and t.arity:
                self.cache.setdefault((id(item), t.arity, part), t)
        return t


def _row_keys(args: np.ndarray, base: int) -> np.ndarray:
    """One int64 key per row of constant ids (equal rows, equal keys)."""
    n, a = args.shape
    if a == 0:
        return np.zeros(n, dtype=np.int64)
    base = max(int(base), 1)
    if base ** a < 2 ** 62:
        key = args[:, 0].astype(np.int64)
        for j in range(1, a):
            key = key * base + args[:, j]
        return key
    _, inv = np.unique(args, axis=0, return_inverse=True)
    return inv.reshape(n).astype(np.int64)


@dataclass
class _Part:
    """One partition of one predicate in one database, before deduplication."""

    args: np.ndarray
    values: np.ndarray
    lines: np.ndarray
    file_idx: np.ndarray
    paths: list[str]
    words: list[str]

    def where(self, i: int) -> tuple[str, int]:
        return self.paths[int(self.file_idx[i])], int(self.lines[i])

    def loc(self, i: int) -> str:
        p, line = self.where(i)
        return f"{p}:{line}" if line else p


def _report(diags: list[Diagnostic], found: list, make, limit: int, path_of) -> None:
    """Add diagnostics for ``found`` (capped at ``limit``; the rest become one PSL422)."""
    for i, x in enumerate(found):
        if i >= limit:
            rest = len(found) - limit
            d = make(found[0])
            diags.append(Diagnostic("PSL422", f"and {rest} more like this ({d.code})", path=path_of(found[0]),
                                    help="fix the ones above; they often share one cause"))
            return
        diags.append(make(x))


def _dedupe(pd_name: str, part_name: str, part: _Part, base: int, db: ObjectDatabase,
            diags: list[Diagnostic], limit: int) -> np.ndarray:
    """Keep-mask after removing repeated atoms; PSL410 for conflicting values, one PSL411
    note for harmless repeats."""
    n = len(part.values)
    keep = np.ones(n, dtype=bool)
    if n < 2:
        return keep
    key = _row_keys(part.args, base)
    ks = np.sort(key)
    if not (ks[1:] == ks[:-1]).any():  # the common case: no atom twice
        return keep
    order = np.argsort(key, kind="stable")
    ks = key[order]
    same = ks[1:] == ks[:-1]
    if not same.any():
        return keep
    # the first occurrence of each group, for every later member
    start = np.ones(n, dtype=bool)
    start[1:] = ~same
    group_first = order[np.maximum.accumulate(np.where(start, np.arange(n), 0))]
    rep = order[1:][same]
    first = group_first[1:][same]
    v, vf = part.values[rep], part.values[first]
    equal = (v == vf) | (np.isnan(v) & np.isnan(vf))
    if part_name == "targets":
        equal |= np.isnan(v) | np.isnan(vf)
    keep[rep] = False
    conflicts = np.flatnonzero(~equal)
    word = {"observations": "observed", "targets": "a target", "truth": "in the truth"}[part_name]

    def conflict(k: int) -> Diagnostic:
        r, f = int(rep[k]), int(first[k])
        atom = format_atom(pd_name, db.decode(part.args[r]))
        p, line = part.where(r)
        what = "initial values" if part_name == "targets" else "values"
        return Diagnostic("PSL410", f"{atom} is {word} twice with different {what}: "
                          f"{part.values[r]:g} here, {part.values[f]:g} at {part.loc(f)}",
                          path=p, line=line,
                          help="keep one row per atom; which value the reference uses depends on load order")

    if len(conflicts):
        _report(diags, [int(k) for k in conflicts], conflict, limit, lambda k: part.where(int(rep[k]))[0])
    n_same = int(equal.sum())
    if n_same:
        r = int(rep[np.flatnonzero(equal)[0]])
        p, line = part.where(r)
        diags.append(Diagnostic(
            "PSL411", f"{n_same} {part_name} row{'s' if n_same > 1 else ''} of {pd_name} repeat an atom "
            f"with the same value (first: {format_atom(pd_name, db.decode(part.args[r]))}); the repeats "
            "are ignored", path=p, line=line, help="remove the duplicate rows"))
    return keep


def _build_part(db: ObjectDatabase, tables: list[Table], arity: int, part: str) -> _Part:
    args, values, lines, fidx, paths, words = [], [], [], [], [], []
    for t in tables:
        if len(t) == 0 or t.arity != arity:
            continue
        ids = intern_table(db, t)
        args.append(ids)
        if t.values is not None:
            values.append(t.values)
        else:
            values.append(np.full(len(t), np.nan if part == "targets" else 1.0))
        lines.append(t.lines)
        fidx.append(np.full(len(t), len(paths), dtype=np.int32))
        paths.append(t.path)
        words.append(t.row_word)
    if not args:
        return _Part(np.zeros((0, arity), np.int32), np.zeros(0), np.zeros(0, np.int32),
                     np.zeros(0, np.int32), [], [])
    cat = (lambda xs: xs[0]) if len(args) == 1 else np.concatenate
    return _Part(cat(args), cat(values).astype(np.float64, copy=False), cat(lines).astype(np.int32, copy=False),
                 cat(fidx), paths, words)


def load_database(source: Any, *, model: ir.Model | None = None, partition: str = "infer",
                  max_errors: int = MAX_ERRORS) -> DataSet:
    """Load and check data for PSL.

    Args:
        source: a PSL 2.4 runtime config (``.json``/``.yaml``), a PSL 2.3 ``.data`` file, a
            folder of ``<pred>_obs.tsv``/``_targets.tsv``/``_truth.tsv`` files, a dict
            ``{pred: {"observations": rows | ndarray | DataFrame | path, "targets": ...,
            "truth": ..., "force-open": bool}}`` (keys ``Name`` or ``Name/arity``), or an
            :class:`ObjectDatabase` (wrapped as it is).
        model: the resolved rules, when known: arities come from it when the source has
            none, a folder's or dict's predicates must be in it (PSL414), and its
            predicates without data are added empty (closed unless it declares them open).
        partition: the split loaded into :attr:`DataSet.infer`: ``"infer"`` (default),
            ``"learn"`` or ``"validation"``; a config's ``all`` data is in every split.
        max_errors: errors shown per file before the rest are counted.

    Returns:
        a :class:`DataSet`.

    Raises:
        DataError: with every error found (and the warnings), each with file and line.

    Example:
        >>> ds = load_database({"Knows/2": {"observations": [("alice", "bob", 0.9)],
        ...                                 "targets": [("bob", "alice")]}})
        >>> ds.infer.predicate("KNOWS").closed, len(ds.infer.predicate("KNOWS").observed)
        (False, 1)
    """
    if partition not in ("infer", "learn", "validation"):
        raise ValueError(f"partition must be 'infer', 'learn' or 'validation', not {partition!r}")
    if isinstance(source, ObjectDatabase):
        return _wrap_database(source, model)
    try:
        spec = load_spec(source)
    except SpecError as e:
        raise DataError(_ordered(e.diagnostics)) from None
    return _load(spec, model, partition, max_errors)


def _wrap_database(db: ObjectDatabase, model) -> DataSet:
    preds = {name: PredicateDecl(name=name, arity=pd.arity, open=not pd.closed)
             for name, pd in db.predicates.items()}
    if model is not None:
        for p in model.predicates:
            if p.name not in db.predicates:
                db.declare(p.name, p.arity, force_open=p.closed is False)
                preds[p.name] = PredicateDecl(name=p.name, arity=p.arity, open=p.closed is False)
    return DataSet(infer=db, declarations=Schema(predicates=preds), kind="database")


def _ordered(diags: Iterable[Diagnostic]) -> list[Diagnostic]:
    """Errors first, then the rest; within each, by file (in order of first mention)
    and line."""
    diags = list(diags)
    files: dict[str | None, int] = {}
    for d in diags:
        files.setdefault(d.path, len(files))

    def key(d: Diagnostic) -> tuple:
        last = d.code == "PSL422"  # "and N more" closes its file's list
        return (d.severity is not Severity.ERROR and not last, files[d.path], last, d.line or 0, d.column or 0)

    return sorted(diags, key=key)


def _arity_from_data(ps: PredicateSpec, reader: _Reader) -> int | None:
    for part in ("targets", "truth", "observations"):
        for it in ps.items(part):
            t = reader.table(it, None, part, ps.name)
            if t.arity:
                return t.arity
    return None


def load_from_spec(spec: DataSpec, *, model: ir.Model | None = None, partition: str = "infer",
                   max_errors: int = MAX_ERRORS, reader=None) -> DataSet:
    """:func:`load_database` for a spec already read; ``reader`` (an object with
    ``table(item, arity, part, predicate) -> Table``) serves the rows instead of the
    files (streaming inference serves one batch of partitions at a time)."""
    return _load(spec, model, partition, max_errors, reader)


def _check_declarations(spec: DataSpec, model, origin: str | None, diags: list[Diagnostic]) -> None:
    """The data's predicates against the model's: arities (taken from the model where the
    data has none), open/closed for a folder or dict, predicates the rules do not use."""
    strict = spec.kind in ("directory", "python")
    for ps in spec.predicates.values():
        mp = model.predicate(ps.name) if model is not None else None
        if mp is not None:
            if ps.arity is None:
                ps.arity = mp.arity
            elif ps.arity != mp.arity:
                diags.append(Diagnostic(
                    "PSL415", f"{ps.name} has arity {ps.arity} in the data but {mp.arity} in the rules",
                    path=origin if spec.kind != "directory" else _first_path(ps), line=ps.line,
                    help=f"the rules use {mp.signature()}; make the data agree"))
            if strict and ps.declared_open is None and mp.closed is not None:
                ps.declared_open = not mp.closed
        elif model is not None:
            files = [it.label for part in PARTS for it in ps.items(part)]
            names = [p.name for p in model.predicates]
            close = difflib.get_close_matches(ps.name, names, n=1)
            hint = f"did you mean {close[0]}? " if close else ""
            if strict:
                diags.append(Diagnostic(
                    "PSL414", f"data file {', '.join(f'`{f}`' for f in files[:3])}"
                    f"{' …' if len(files) > 3 else ''} is for predicate {ps.name}, which the rules do not use",
                    path=files[0] if files else origin,
                    help=hint + f"rename the file after a predicate of the rules ({', '.join(names[:8])}), "
                                "or remove it from the data"))
            else:
                diags.append(Diagnostic(
                    "PSL419", f"{ps.key} has data, but the rules do not use {ps.name}", path=origin,
                    line=ps.line, help=hint + "remove it from the config if it is not needed"))


def _load(spec: DataSpec, model, partition: str, max_errors: int, reader=None) -> DataSet:
    diags: list[Diagnostic] = list(spec.diagnostics)
    reader = reader if reader is not None else _Reader(max_errors)
    origin = str(spec.origin) if spec.origin else None

    _check_declarations(spec, model, origin, diags)

    # -- arities from the first row where nothing else gives one --------------------------------
    for ps in spec.predicates.values():
        if ps.arity is None:
            ps.arity = _arity_from_data(ps, reader)
            if ps.arity is None:
                diags.append(Diagnostic("PSL415", f"the arity of {ps.name} is unknown (it has no rows)",
                                        path=_first_path(ps) or origin, line=ps.line,
                                        help=f"write it as `{ps.name}/N` in the config, or pass the model"))

    # -- targets for a closed predicate ------------------------------------------------------------
    for ps in spec.predicates.values():
        if ps.declared_open is False and ps.items("targets"):
            src = "the .data file" if spec.kind == "data" else "the rules' schema"
            for it in ps.items("targets"):
                diags.append(Diagnostic(
                    "PSL413", f"targets file `{it.label}` given for {ps.name}, which {src} declares closed",
                    path=origin if it.line is not None else it.label, line=it.line,
                    help=f"declare {ps.key} `open` (it has targets), or give the rows as observations"))

    # -- read and build each database ----------------------------------------------------------------
    splits_present = {s for ps in spec.predicates.values() for s in SPLITS if ps.has_split(s)}
    wanted = [partition]
    for s in ("learn", "validation"):
        if s != partition and s in splits_present:
            wanted.append(s)
    dbs: dict[str, ObjectDatabase] = {}
    sources: dict = {}
    table_diags: dict[int, Table] = {}
    infer_open: dict[str, bool] = {}
    for split in wanted:
        db = ObjectDatabase()
        dbs[split] = db
        for ps in spec.predicates.values():
            if not ps.arity:
                continue
            parts: dict[str, _Part] = {}
            for part in PARTS:
                tables = []
                for it in ps.items(part, ("all", split)):
                    t = reader.table(it, ps.arity, part, ps.name)
                    table_diags[id(t)] = t
                    tables.append(t)
                parts[part] = _build_part(db, tables, ps.arity, part)
            has_targets = bool(ps.items("targets", ("all", split)))
            is_open = bool(ps.force_open or ps.declared_open or has_targets)
            if split == partition:
                infer_open[ps.name] = is_open
            pd = db.declare(ps.name, ps.arity, force_open=is_open and not len(parts["targets"].values))
            if ps.force_open or ps.declared_open:
                pd.force_open = True
            base = len(db.constants)
            for part in PARTS:
                p = parts[part]
                keep = _dedupe(ps.name, part, p, base, db, diags, max_errors)
                if not keep.all():
                    p = _Part(p.args[keep], p.values[keep], p.lines[keep], p.file_idx[keep], p.paths, p.words)
                    parts[part] = p
                single = p.paths[0] if len(p.paths) == 1 else None
                setattr(pd, DB_PARTITION[part], AtomRows(p.args, p.values, single, p.lines))
                sources[(split, ps.name, DB_PARTITION[part])] = (p.paths, p.file_idx)
            _check_observed_targets(ps.name, parts["observations"], parts["targets"], base, db, diags,
                                    max_errors, split if split != partition else None)
        if model is not None:
            for mp in model.predicates:
                if mp.name not in db.predicates:
                    db.declare(mp.name, mp.arity, force_open=mp.closed is False)
                    if split == partition:
                        infer_open[mp.name] = mp.closed is False
    # each file's own diagnostics, once
    for t in table_diags.values():
        diags.extend(t.diagnostics)

    errors = [d for d in diags if d.severity is Severity.ERROR]
    if errors:
        raise DataError(_ordered(_unique(diags)))

    decls = {}
    for name, pd in dbs[partition].predicates.items():
        ps = spec.predicates.get(name)
        decls[name] = PredicateDecl(name=(ps.key.split("/")[0].strip() if ps else name), arity=pd.arity,
                                    open=infer_open.get(name, not pd.closed))
    rules = spec.split_rules.get(partition, spec.rules)
    options = dict(spec.options)
    options.update(spec.split_options.get(partition, {}))
    return DataSet(
        infer=dbs[partition], learn=dbs.get("learn") if partition != "learn" else None,
        validation=dbs.get("validation") if partition != "validation" else None,
        rules=rules, learn_rules=spec.split_rules.get("learn", spec.rules),
        declarations=Schema(predicates=decls, origin=origin), origin=spec.origin, kind=spec.kind,
        options=options, diagnostics=_unique(diags), _sources=sources)


def _unique(diags: list[Diagnostic]) -> list[Diagnostic]:
    seen, out = set(), []
    for d in diags:
        k = (d.code, d.message, d.path, d.line, d.column)
        if k not in seen:
            seen.add(k)
            out.append(d)
    return out


def _first_path(ps: PredicateSpec) -> str | None:
    for part in PARTS:
        for it in ps.items(part):
            return it.label
    return None


def _check_observed_targets(name: str, obs: _Part, tgt: _Part, base: int, db: ObjectDatabase,
                            diags: list[Diagnostic], limit: int, split: str | None) -> None:
    if not len(obs.values) or not len(tgt.values):
        return
    ko = _row_keys(obs.args, base)
    kt = _row_keys(tgt.args, base)
    both = np.flatnonzero(np.isin(kt, ko))
    if not len(both):
        return
    order = np.argsort(ko, kind="stable")
    pos = order[np.searchsorted(ko[order], kt[both])]

    def make(k: int) -> Diagnostic:
        t, o = int(both[k]), int(pos[k])
        atom = format_atom(name, db.decode(tgt.args[t]))
        p, line = tgt.where(t)
        in_split = f" (in the {split} split)" if split else ""
        return Diagnostic("PSL412", f"{atom} is both observed ({obs.loc(o)}) and a target{in_split}",
                          path=p, line=line,
                          help="an atom is either evidence or something to infer: remove it from the "
                               "observations or from the targets")

    _report(diags, list(range(len(both))), make, limit, lambda k: tgt.where(int(both[k]))[0])


__all__ = (
    "DataSet",
    "check_targets_cover",
    "format_atom",
    "load_database",
    "load_from_spec",
    "missing_target_diagnostic",
)
