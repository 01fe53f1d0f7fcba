"""Rows that are not in a file: a config's inline rows and Python objects (lists of
rows, numpy arrays, pandas data frames), checked like file rows and turned into a
:class:`~pslc.data.tsv.Table`.

Column rules are the files' rules: ``arity`` or ``arity + 1`` columns, decided by
the first row; the last one, when present, is the value. pandas is never imported:
a data frame is recognised by its ``to_numpy``/``columns`` attributes.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from pslc.data.spec import scalar_str
from pslc.data.tsv import MAX_ERRORS, ErrorList, Table, _is_unit_number, _parse_values
from pslc.diagnostics import Diagnostic


def _is_frame(obj: Any) -> bool:
    return hasattr(obj, "to_numpy") and hasattr(obj, "columns") and hasattr(obj, "iloc")


def _to_str_column(col: np.ndarray) -> np.ndarray:
    """A column of constants as a unicode (``U``) or object array of str."""
    if col.dtype.kind == "U":
        return col
    if col.dtype.kind == "S":
        return np.char.decode(col, "utf-8")
    if col.dtype.kind in "iub":
        if col.dtype.kind == "b":
            return np.where(col, "true", "false")
        return col.astype(str)
    return np.asarray([scalar_str(x) for x in col.tolist()], dtype=object)


def table_from_rows(rows: Any, arity: int | None, partition: str, *, label: str,
                    line: int | None = None, predicate: str = "", inline: bool = False,
                    max_errors: int = MAX_ERRORS) -> Table:
    """A table from inline config rows or a Python object.

    ``label`` names the source in messages (the config path for inline rows);
    ``line`` is the config line of inline rows (rows of Python objects are
    numbered from 1 instead).
    """
    errs = ErrorList(label, max_errors)
    word = "inline row" if inline else "row"

    def where(i: int) -> dict:
        return {"line": line, "column": None} if inline else {"line": i + 1, "column": None}

    def row_name(i: int) -> str:
        return f"{word} {i + 1}"

    got = _as_columns(rows, errs)
    if got is None:
        return Table.empty(label, arity or 0, errs.finish(), row_word=word)
    rows, cols, ncols = got
    n = len(ncols)
    if n == 0:
        return Table.empty(label, arity or 0, errs.finish(), row_word=word)
    if arity is None:
        arity = _arity_of_first_row(rows[0] if cols is None else [c[0] for c in cols], int(ncols[0]), partition)
        errs.add(Diagnostic("PSL418", f"arity of {predicate or 'the predicate'} taken from its first row: "
                            f"{arity}", path=label, help="declare the arity (`Name/N`) or pass the model",
                            **where(0)))
    expected, good = _check_lengths(ncols, arity, inline, errs, predicate, word, where, row_name)
    has_value = expected == arity + 1

    gi = np.flatnonzero(good)
    if cols is None:
        sel = [rows[i] for i in gi.tolist()] if len(gi) < n else rows
        cols = [np.asarray([r[j] for r in sel], dtype=object) for j in range(arity)]
        if has_value:
            cols.append(np.asarray([r[arity] if len(r) > arity else None for r in sel], dtype=object))
    elif len(gi) < n:
        cols = [c[gi] for c in cols]
    row_ok = np.ones(len(gi), dtype=bool)

    arg_cols = []
    for j in range(arity):
        c = _to_str_column(np.asarray(cols[j]))
        empty = np.flatnonzero(c == "") if len(c) else np.zeros(0, dtype=np.int64)
        for k, r in enumerate(empty.tolist()):
            row_ok[r] = False
            if errs.full():
                errs.skip(len(empty) - k)
                break
            i = int(gi[r])
            errs.error("PSL417", f"argument {j + 1} of {row_name(i)} is empty",
                       help="give every argument a constant", **where(i))
        arg_cols.append(c)

    values = None
    if has_value:
        values = _value_column(np.asarray(cols[arity]), partition, gi, row_ok, errs, where, row_name)
    if inline:
        lines = np.full(len(gi), line or 0, dtype=np.int32)
    else:
        lines = (gi + 1).astype(np.int32)
    if not row_ok.all():
        arg_cols = [c[row_ok] for c in arg_cols]
        values = values[row_ok] if values is not None else None
        lines = lines[row_ok]
    return Table(label, arity, arg_cols, values, lines, errs.finish(), row_word=word)


def _as_columns(rows: Any, errs: ErrorList) -> tuple[Any, list | None, np.ndarray] | None:
    """(rows, columns, elements per row): a DataFrame or array gives its columns (rows then
    unused), anything else a list of rows (columns None). None, with an error, when ``rows``
    holds no rows."""
    if _is_frame(rows):
        cols = [rows.iloc[:, j].to_numpy() for j in range(rows.shape[1])]
        return rows, cols, np.full(int(rows.shape[0]), len(cols), dtype=np.int64)
    if isinstance(rows, np.ndarray):
        arr = rows if rows.ndim == 2 else rows.reshape(-1, 1)
        return rows, [arr[:, j] for j in range(arr.shape[1])], np.full(arr.shape[0], arr.shape[1], dtype=np.int64)
    try:
        rows = list(rows)
    except TypeError:
        errs.error("PSL401", f"cannot read rows from a {type(rows).__name__}",
                   help="give a list of rows, a numpy array or a pandas DataFrame")
        return None
    fixed = []
    for r in rows:
        if isinstance(r, (str, bytes)) or not hasattr(r, "__len__"):
            r = (r,)  # a single-argument row written bare
        fixed.append(list(r))
    return fixed, None, np.fromiter((len(r) for r in fixed), dtype=np.int64, count=len(fixed))


def _arity_of_first_row(first: Sequence, c0: int, partition: str) -> int:
    """The arity the first row suggests: its length, less one when it ends in a value."""
    last = first[-1]
    if partition == "targets" or c0 <= 1:
        return c0
    if partition == "truth" or isinstance(last, (float, np.floating)) or _is_unit_number(scalar_str(last).encode()):
        return c0 - 1
    return c0


def _check_lengths(ncols: np.ndarray, arity: int, inline: bool, errs: ErrorList, predicate: str, word: str,
                   where, row_name) -> tuple[int, np.ndarray]:
    """The expected row length (the arity, or one more with a value) and which rows have it;
    PSL406 for the others."""
    c0 = int(ncols[0])
    allowed = (arity, arity + 1)
    if inline:
        # the reference checks each inline row alone: arity or arity + 1 elements
        good = (ncols == arity) | (ncols == arity + 1)
        has_value = bool((ncols == arity + 1).any())
        expected = arity + 1 if has_value else arity
    else:
        if c0 in allowed:
            expected = c0
        else:
            in_set = ncols[(ncols == arity) | (ncols == arity + 1)]
            expected = int(np.bincount(in_set).argmax()) if len(in_set) else arity
        has_value = expected == arity + 1
        good = ncols == expected
    if not good.all():
        bad = np.flatnonzero(~good)
        for k, i in enumerate(bad.tolist()):
            if errs.full():
                errs.skip(len(bad) - k)
                break
            got = int(ncols[i])
            exp = (f"{arity} (the arguments of {predicate}/{arity}) or {arity + 1} (and a value)"
                   if inline or i == 0 or c0 not in allowed else
                   f"{expected}, as in {word} 1 ({'arguments and a value' if has_value else 'arguments only'})")
            errs.error("PSL406", f"{row_name(i)} has {got} element{'s' if got != 1 else ''}, expected {exp}",
                       help=f"a row of {predicate or 'the predicate'} is its {arity} arguments, then "
                            "optionally a value in [0, 1]", **where(i))
    return expected, good


def _value_column(raw: np.ndarray, partition: str, gi: np.ndarray, row_ok: np.ndarray, errs: ErrorList,
                  where, row_name) -> np.ndarray:
    """The values of the good rows (``gi``): PSL408 for a value that is not a number, PSL409
    outside [0, 1] (those rows cleared in ``row_ok``); inline rows without one get the default."""
    defaulted = None
    if raw.dtype.kind in "fiu":
        values = raw.astype(np.float64)
        bad_rows: list[int] = []
    else:
        given = np.asarray([x is not None for x in raw.tolist()], dtype=bool)
        strs = np.asarray([scalar_str(x) if x is not None else "0" for x in raw.tolist()], dtype=object)
        values, bad_rows = _parse_values(strs.astype(str) if len(strs) else np.zeros(0, dtype="U1"))
        if not given.all():
            defaulted = ~given
            values[defaulted] = np.nan if partition == "targets" else 1.0
        for k, r in enumerate(bad_rows):
            row_ok[r] = False
            if errs.full():
                errs.skip(len(bad_rows) - k)
                break
            i = int(gi[r])
            errs.error("PSL408", f"value `{strs[r]}` of {row_name(i)} is not a number",
                       help="the last element is the truth value, a number in [0, 1]", **where(i))
    out = ~((values >= 0.0) & (values <= 1.0))
    out[bad_rows] = False
    if defaulted is not None:
        out &= ~defaulted
    bad_out = np.flatnonzero(out)
    for k, r in enumerate(bad_out.tolist()):
        row_ok[r] = False
        if errs.full():
            errs.skip(len(bad_out) - k)
            break
        i = int(gi[r])
        errs.error("PSL409", f"value {values[r]:g} of {row_name(i)} is outside [0, 1]",
                   help="truth values are in [0, 1]", **where(i))
    return values


__all__: Sequence[str] = ("table_from_rows",)
