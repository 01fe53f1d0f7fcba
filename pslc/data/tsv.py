"""Reading PSL data files: tab-separated, one atom per line, arguments then an
optional truth value.

The reference's rules (``psl-reference.md`` §5.1): blank lines are ignored and
every line is trimmed; whether a file has a value column is decided by its
*first* non-empty line (more columns than the arity: the last one is the value).
Observations and truth default to 1.0; a target's value is only its initial value.

The reader works on the file's bytes with numpy (field boundaries, widths,
fixed-width byte columns, ``np.unique`` for interning), so a file of a million
rows is never a million Python lists. Problems are collected as diagnostics with
``path``/``line``/``column`` (at most ``max_errors`` per file, then one PSL422).
"""

from __future__ import annotations

import os
import re
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from pslc.diagnostics import Diagnostic, Severity
from pslc.textio import not_a_regular_file

MAX_ERRORS = 20
_TRIM = bytes(range(33))  # Java's String.trim(): every char <= U+0020

PARTITION_WORD = {"observations": "observation", "targets": "target", "truth": "truth"}


@dataclass
class Table:
    """The rows of one data source (a file, a config's inline rows or a Python object),
    checked but not yet interned.

    Attributes:
        path: the file (or config) the rows come from; a ``<python ...>`` label for objects.
        arity: the number of argument columns.
        columns: one array per argument: fixed-width bytes (``S``), unicode (``U``) or object.
        values: float64 ``[n]`` values, or ``None`` when the source has no value column.
        lines: int32 ``[n]`` 1-based line of each row in ``path`` (for inline config rows:
            the config line that holds them; for Python objects: the row number).
        diagnostics: what was found, errors included (rows with errors are left out).
    """

    path: str
    arity: int
    columns: list[np.ndarray]
    values: np.ndarray | None
    lines: np.ndarray
    diagnostics: list[Diagnostic] = field(default_factory=list)
    row_word: str = "line"

    def __len__(self) -> int:
        return int(self.lines.shape[0])

    @classmethod
    def empty(cls, path: str, arity: int, diagnostics: list[Diagnostic] | None = None,
              row_word: str = "line") -> Table:
        return cls(path, arity, [np.zeros(0, dtype="S1") for _ in range(arity)], None,
                   np.zeros(0, dtype=np.int32), list(diagnostics or []), row_word)

    @property
    def has_errors(self) -> bool:
        return any(d.severity is Severity.ERROR for d in self.diagnostics)


class ErrorList:
    """Diagnostics of one source, capped at ``limit`` errors (then one PSL422)."""

    def __init__(self, path: str, limit: int = MAX_ERRORS):
        self.path = path
        self.limit = limit
        self.items: list[Diagnostic] = []
        self.n_errors = 0
        self.hidden = 0

    def add(self, d: Diagnostic) -> None:
        if d.severity is Severity.ERROR:
            self.n_errors += 1
            if self.n_errors > self.limit:
                self.hidden += 1
                return
        self.items.append(d)

    def error(self, code: str, message: str, line: int | None = None, column: int | None = None,
              help: str | None = None, notes: Sequence[str] = (), path: str | None = None) -> None:
        self.add(Diagnostic(code, message, path=path or self.path, line=line, column=column,
                            help=help, notes=tuple(notes)))

    def skip(self, k: int) -> None:
        """Count ``k`` more errors without building them (the list is full)."""
        self.n_errors += k
        self.hidden += k

    def full(self) -> bool:
        return self.n_errors >= self.limit

    def finish(self) -> list[Diagnostic]:
        out = list(self.items)
        if self.hidden:
            out.append(Diagnostic("PSL422", f"and {self.hidden} more error{'s' if self.hidden > 1 else ''} "
                                  f"in this file (the first {self.limit} are shown)",
                                  path=self.path, help="fix the errors above; they often share one cause"))
        return out


# -- reading bytes --------------------------------------------------------------------
# not_a_regular_file lives in pslc.textio (the rule and schema readers, below this layer, use it)
def read_text_bytes(path: str | os.PathLike, what: str = "data file") -> tuple[bytes | None, Diagnostic | None]:
    """The bytes of a UTF-8 text file, or a PSL403/PSL404 diagnostic.

    Checks: it exists and is a file, it can be read, it holds no NUL byte (binary)
    and it is valid UTF-8 (the first bad byte's line and column are reported).
    A UTF-8 byte-order mark is removed.
    """
    p = str(path)
    kind = not_a_regular_file(p)
    if kind not in (None, "missing", "a folder"):  # opening a FIFO or /dev/zero would hang or never end
        return None, Diagnostic("PSL404", f"{what} `{p}` is {kind}, not a readable file", path=p,
                                help="name a regular file")
    try:
        with open(p, "rb") as f:
            data = f.read()
    except FileNotFoundError:
        return None, Diagnostic("PSL403", f"{what} `{p}` does not exist", path=p,
                                help="check the path; paths in a config or .data file are relative "
                                     "to that file's folder")
    except IsADirectoryError:
        return None, Diagnostic("PSL404", f"{what} `{p}` is a folder, not a file", path=p,
                                help="name the data file itself")
    except PermissionError:
        return None, Diagnostic("PSL404", f"cannot read {what} `{p}`: permission denied", path=p,
                                help="make the file readable (chmod u+r)")
    except OSError as e:
        return None, Diagnostic("PSL404", f"cannot read {what} `{p}`: {e.strerror or e}", path=p,
                                help="check that the file is readable")
    nul = data.find(b"\x00")
    if nul != -1:
        line = data.count(b"\n", 0, nul) + 1
        return None, Diagnostic("PSL404", f"{what} `{p}` is binary (it holds NUL bytes), not text",
                                path=p, line=line,
                                help="data files are UTF-8 text, tab-separated; export the data "
                                     "as TSV (images, archives and spreadsheets cannot be read)")
    if data.startswith(b"\xef\xbb\xbf"):
        data = data[3:]
    if not data.isascii():
        try:
            data.decode("utf-8")
        except UnicodeDecodeError as e:
            line = data.count(b"\n", 0, e.start) + 1
            col = e.start - (data.rfind(b"\n", 0, e.start) + 1) + 1
            return None, Diagnostic("PSL404", f"{what} `{p}` is not valid UTF-8 (byte "
                                    f"0x{data[e.start]:02x})", path=p, line=line, column=col,
                                    help="re-save the file as UTF-8, e.g. "
                                         "`iconv -f latin1 -t utf-8 in.tsv > out.tsv`")
    return data, None


# -- the table reader -----------------------------------------------------------------
def read_table(path: str | os.PathLike, arity: int | None, partition: str, *, predicate: str = "",
               max_errors: int = MAX_ERRORS) -> Table:
    """Read one data file. ``arity=None``: take it from the first non-empty line
    (see :func:`guess_arity`), with a PSL418 note."""
    p = str(path)
    data, err = read_text_bytes(p)
    if err is not None:
        return Table.empty(p, arity or 0, [err])
    return parse_table(data, p, arity, partition, predicate=predicate, max_errors=max_errors)


def _line_bounds(arr: np.ndarray, data: bytes) -> tuple[np.ndarray, np.ndarray, np.ndarray, bool]:
    """(starts, ends, line numbers) of the trimmed non-blank lines, and whether the
    file needed no trimming at all (then every tab is inside a line)."""
    n = len(arr)
    nl = np.flatnonzero(arr == 10)
    starts = np.empty(len(nl) + 1, dtype=np.int64)
    starts[0] = 0
    starts[1:] = nl + 1
    ends = np.empty(len(nl) + 1, dtype=np.int64)
    ends[:-1] = nl
    ends[-1] = n
    numbers = np.arange(1, len(starts) + 1, dtype=np.int32)
    if starts[-1] == ends[-1]:  # the file ends with a newline
        starts, ends, numbers = starts[:-1], ends[:-1], numbers[:-1]
    if len(starts) == 0:
        return starts, ends, numbers, True
    lens = ends - starts
    nonempty = lens > 0
    bad = ~nonempty
    s_ne = starts[nonempty]
    e_ne = ends[nonempty]
    bad_ne = (arr[s_ne] <= 32) | (arr[e_ne - 1] <= 32)
    if not bad.any() and not bad_ne.any():
        return starts, ends, numbers, True
    bad[np.flatnonzero(nonempty)[bad_ne]] = True
    keep = np.ones(len(starts), dtype=bool)
    for i in np.flatnonzero(bad):
        s, e = int(starts[i]), int(ends[i])
        seg = data[s:e]
        left = len(seg) - len(seg.lstrip(_TRIM))
        right = len(seg) - len(seg.rstrip(_TRIM))
        if left + right >= len(seg):
            keep[i] = False
        else:
            starts[i] = s + left
            ends[i] = e - right
    return starts[keep], ends[keep], numbers[keep], False


def _decode(data: bytes, s: int, e: int) -> str:
    return data[s:e].decode("utf-8", "replace")


def _col_of(text: str, field: int) -> int:
    """1-based column (in characters) where tab-separated field ``field`` starts."""
    col = 1
    for _ in range(field):
        i = text.find("\t", col - 1)
        if i == -1:
            return len(text) + 1
        col = i + 2
    return col


def _is_unit_number(b: bytes) -> bool:
    try:
        v = float(b)
    except ValueError:
        return False
    return 0.0 <= v <= 1.0


def guess_arity(first_fields: Sequence[bytes], partition: str) -> int:
    """The arity the first row suggests when nothing else gives it: a targets file's
    column count; a truth file's count minus one; an observations file's count minus
    one when its last column is a number in [0, 1]."""
    c = len(first_fields)
    if c <= 1 or partition == "targets":
        return c
    if partition == "truth":
        return c - 1
    return c - 1 if _is_unit_number(first_fields[-1]) else c


def _describe_expected(arity: int, expected: int, predicate: str, first_line: int | None) -> str:
    pred = f"{predicate}/{arity}" if predicate else f"arity {arity}"
    what = "arguments and a value" if expected == arity + 1 else "arguments and no value"
    if first_line is not None:
        return f"{expected} ({pred}: {what}, as on line {first_line})"
    return f"{expected} ({pred}: {what})"


def _classify_bad_line(text: str, ncols: int, allowed: Sequence[int]) -> tuple[str, str, str] | None:
    """For a row whose tab-separated column count is wrong: (code, message, help) when
    it looks like space/comma separation, else None."""
    spaced = text.split()
    if "\t" not in text and " " in text and len(spaced) in allowed:
        return ("PSL407", "columns must be separated by tabs: this line uses spaces",
                ("replace the spaces between columns with tabs (constants may contain spaces, "
                 "so pslc does not split on them)"))
    if "\t" in text and " " in text and len(re.split(r"[ \t]+", text)) in allowed:
        return ("PSL407", "columns must be separated by tabs: this line mixes tabs and spaces",
                "separate every column with one tab")
    if "," in text and "\t" not in text and len(text.split(",")) in allowed:
        return ("PSL407", "columns must be separated by tabs: this line uses commas (CSV)",
                "convert the file to tab-separated values")
    return None


def parse_table(data: bytes, path: str, arity: int | None, partition: str, *, predicate: str = "",
                max_errors: int = MAX_ERRORS) -> Table:
    """Parse the bytes of a data file (already checked by :func:`read_text_bytes`)."""
    errs = ErrorList(path, max_errors)
    if b"\r" in data:
        data = data.replace(b"\r\n", b"\n").replace(b"\r", b"\n")
    arr = np.frombuffer(data, dtype=np.uint8)
    starts, ends, numbers, _ = _line_bounds(arr, data)
    words = _WordReader(data)
    n = len(starts)
    if n == 0:
        errs.add(Diagnostic("PSL405", f"data file `{path}` holds no rows" + (" (it is empty)" if not data else
                            " (only blank lines)"), path=path,
                            help="add one atom per line (arguments, then an optional value, "
                                 "separated by tabs), or remove the file from the data"))
        return Table.empty(path, arity or 0, errs.finish())

    # tabs per line (tabs trimmed off a line's ends fall outside [start, end))
    tabs = np.flatnonzero(arr == 9)
    first_tab = np.searchsorted(tabs, starts)
    ncols = np.searchsorted(tabs, ends) - first_tab + 1
    if arity is None:
        arity = _arity_of_first_line(data, int(starts[0]), int(ends[0]), int(numbers[0]), int(ncols[0]),
                                     partition, predicate, path, errs)
    expected, first_ref = _expected_columns(ncols, arity, int(numbers[0]))
    has_value = expected == arity + 1
    good = ncols == expected
    if not good.all():
        _report_bad_lines(data, starts, ends, numbers, ncols, good, arity, expected, first_ref, predicate, errs)

    # field boundaries of the good lines: each has exactly expected - 1 tabs
    gi = np.flatnonzero(good)
    m = len(gi)
    nt = expected - 1
    if nt > 0:
        tabm = tabs[first_tab[gi][:, None] + np.arange(nt)]
    else:
        tabm = np.zeros((m, 0), dtype=np.int64)
    ls, le = starts[gi], ends[gi]
    lines = numbers[gi]
    row_ok = np.ones(m, dtype=bool)

    def bounds(j: int) -> tuple[np.ndarray, np.ndarray]:
        s = ls if j == 0 else tabm[:, j - 1] + 1
        e = le if j == nt else tabm[:, j]
        return s, e

    def report(rows: np.ndarray, make) -> None:
        rows = np.asarray(rows, dtype=np.int64)
        row_ok[rows] = False
        for k, r in enumerate(rows.tolist()):
            if errs.full():
                errs.skip(len(rows) - k)
                return
            make(r, _decode(data, int(ls[r]), int(le[r])))

    columns = []
    for j in range(arity):
        s, e = bounds(j)
        columns.append(words.column(s, e))
        empty = np.flatnonzero(e == s)
        if len(empty):
            report(empty, lambda r, text, j=j: errs.error(
                "PSL417", f"argument {j + 1} is empty", line=int(lines[r]), column=_col_of(text, j),
                help="two tabs in a row leave an empty constant; fill it in or delete the row"))
    values = None
    if has_value:
        values = _value_column(words.column(*bounds(arity)), lines, int(numbers[0]), arity, expected, errs, report)
    if not row_ok.all():
        columns = [c[row_ok] for c in columns]
        values = values[row_ok] if values is not None else None
        lines = lines[row_ok]
    return Table(path, arity, columns, values, lines.astype(np.int32, copy=False), errs.finish())


def _arity_of_first_line(data: bytes, s: int, e: int, number: int, c0: int, partition: str, predicate: str,
                         path: str, errs: ErrorList) -> int:
    """The arity the first line gives (:func:`guess_arity`), with a PSL418 note, or PSL407
    when it is separated by spaces."""
    first_text = _decode(data, s, e)
    arity = guess_arity(data[s:e].split(b"\t"), partition)
    if "\t" not in first_text and " " in first_text:
        errs.error("PSL407", "columns must be separated by tabs: the first line has spaces and "
                   "no tab, so the arity cannot be taken from it", line=number, column=1,
                   help="separate the columns with tabs, or declare the arity (`Name/2` in a "
                        "config, or pass the model)")
    else:
        errs.add(Diagnostic("PSL418", f"arity of {predicate or 'the predicate'} taken from the first row: "
                            f"{arity} argument{'s' if arity != 1 else ''}"
                            f"{' and a value' if c0 > arity else ''}",
                            path=path, line=number,
                            help="declare it (`Name/N` in a config) or pass the model to be sure"))
    return arity


def _expected_columns(ncols: np.ndarray, arity: int, first_line: int) -> tuple[int, int | None]:
    """The column count every line must have: the first line's when it is the arity or one
    more (then also its line number, for messages), else the commoner of those two."""
    c0 = int(ncols[0])
    if c0 in (arity, arity + 1):
        return c0, first_line
    in_set = ncols[(ncols == arity) | (ncols == arity + 1)]
    if len(in_set):
        return int(np.bincount(in_set).argmax()), None
    return (arity + 1 if c0 > arity else arity), None


def _report_bad_lines(data: bytes, starts: np.ndarray, ends: np.ndarray, numbers: np.ndarray,
                      ncols: np.ndarray, good: np.ndarray, arity: int, expected: int, first_ref: int | None,
                      predicate: str, errs: ErrorList) -> None:
    """PSL407 (not tab-separated) or PSL406 (wrong column count) for each line that is not ``good``."""
    has_value = expected == arity + 1
    allowed = (expected,) if first_ref is not None else (arity, arity + 1)
    for i in np.flatnonzero(~good):
        if errs.full():
            errs.skip(int((ncols[i:] != expected).sum()))
            break
        k = int(ncols[i])
        text = _decode(data, int(starts[i]), int(ends[i]))
        line = int(numbers[i])
        cls = _classify_bad_line(text, k, allowed)
        if cls is not None:
            errs.error(cls[0], cls[1], line=line, column=1, help=cls[2])
            continue
        if k > expected:
            col = _col_of(text, expected)
            msg = f"{k} columns, expected {_describe_expected(arity, expected, predicate, first_ref if i else None)}"
        else:
            col = len(text) + 1
            msg = f"{k} column{'s' if k != 1 else ''}, expected {_describe_expected(arity, expected, predicate, first_ref if i else None)}"
        if i == 0 and first_ref is None:
            help = (f"a row of {predicate or 'this predicate'} has {arity} arguments, then "
                    f"optionally a value in [0, 1], separated by tabs")
        elif has_value:
            help = "every row of this file needs the same columns as its first line: the arguments, then the value"
        else:
            help = ("the first line has no value column, so no line may have one; to give values, "
                    "add one to every line (the first line decides)")
        errs.error("PSL406", msg, line=line, column=col, help=help)


def _value_column(raw: np.ndarray, lines: np.ndarray, first_line: int, arity: int, expected: int,
                  errs: ErrorList, report) -> np.ndarray:
    """The values of the last column, with PSL408 (not a number) and PSL409 (outside
    [0, 1]) through ``report`` (which also drops those rows)."""
    values, bad_rows = _parse_values(raw)

    def non_numeric(r: int, text: str) -> None:
        header = int(lines[r]) == first_line
        errs.error("PSL408", f"value `{raw[r].decode('utf-8', 'replace')}` is not a number",
                   line=int(lines[r]), column=_col_of(text, arity),
                   help=("data files have no header line; remove it" if header else
                         f"the last column is the truth value (the first line has {expected} "
                         f"columns): a number in [0, 1]"))

    if len(bad_rows):
        report(bad_rows, non_numeric)
    out = ~((values >= 0.0) & (values <= 1.0))
    out[bad_rows] = False
    if out.any():
        report(np.flatnonzero(out), lambda r, text: errs.error(
            "PSL409", f"value {raw[r].decode('utf-8', 'replace')} is outside [0, 1]",
            line=int(lines[r]), column=_col_of(text, arity),
            help="truth values are in [0, 1]; scale the data (e.g. divide by the maximum)"))
    return values


_MASKS = np.array([(1 << (8 * i)) - 1 for i in range(8)] + [0xFFFFFFFFFFFFFFFF], dtype=np.uint64)


class _WordReader:
    """Reads fields of a byte buffer as little-endian uint64 words: one gather per
    8 bytes of field width (not one per byte), through an unaligned, byte-strided
    uint64 view of the (padded) buffer."""

    def __init__(self, data: bytes):
        self.padded = data + bytes(16)
        self.view = np.ndarray(shape=(len(self.padded) - 7,), dtype="<u8", buffer=self.padded,
                               offset=0, strides=(1,))

    def words(self, s: np.ndarray, e: np.ndarray) -> np.ndarray:
        """uint64 ``[n, k]``: the bytes ``[s, e)`` of each row, zero-padded to ``8 k``."""
        n = len(s)
        lens = (e - s).astype(np.int64)
        w = int(lens.max()) if n else 1
        k = max(1, (w + 7) // 8)
        out = np.empty((n, k), dtype="<u8")
        full = n and int(lens.min()) == w
        last = len(self.view) - 1
        for j in range(k):
            # a row shorter than 8 j bytes reads nothing here (mask 0), but its start
            # + 8 j may lie past the buffer's end: clip the index (a row that still has
            # bytes to read always starts inside the data, so clipping never moves it)
            col = self.view[np.minimum(s + 8 * j, last)] if j else self.view[s]
            if full and 8 * (j + 1) <= w:
                out[:, j] = col
            else:
                nb = np.clip(lens - 8 * j, 0, 8)
                out[:, j] = col & _MASKS[nb]
        return out

    def column(self, s: np.ndarray, e: np.ndarray) -> np.ndarray:
        """The fields ``[s, e)`` as a fixed-width ``S`` array (width a multiple of 8)."""
        w = self.words(s, e)
        return w.view(f"S{8 * w.shape[1]}").reshape(len(s))


def _parse_values(raw: np.ndarray) -> tuple[np.ndarray, list[int]]:
    """float64 values of a column of numbers, and the rows that are not numbers."""
    try:
        if raw.dtype.kind == "S" and len(raw) > 4096:  # few distinct numbers: convert each once
            uniq, inv = _unique_bytes(raw)
            vals = uniq.astype(np.float64)[inv.reshape(len(raw))]
        else:
            vals = raw.astype(np.float64)
        if raw.dtype.kind == "S" and b"_" in raw.tobytes():
            raise ValueError
        return vals, []
    except ValueError:
        pass
    uniq, inv = np.unique(raw, return_inverse=True)
    parsed = np.empty(len(uniq), dtype=np.float64)
    bad = np.zeros(len(uniq), dtype=bool)
    for i, u in enumerate(uniq):
        s = u.decode("utf-8", "replace") if isinstance(u, bytes) else str(u)
        try:
            if "_" in s:
                raise ValueError
            parsed[i] = float(s)
        except ValueError:
            bad[i] = True
            parsed[i] = np.nan
    vals = parsed[inv]
    return vals, [int(r) for r in np.flatnonzero(bad[inv])]


# -- interning --------------------------------------------------------------------------
def intern_column(db, col: np.ndarray | Sequence[str]) -> np.ndarray:
    """int32 ids of one column of constants in ``db`` (an ObjectDatabase), adding new ones.

    Byte and unicode arrays are uniqued with numpy; only the distinct constants are
    passed to :meth:`ObjectDatabase.intern`.
    """
    if isinstance(col, np.ndarray) and col.dtype.kind in "SU":
        n = len(col)
        if n == 0:
            return np.zeros(0, dtype=np.int32)
        if col.dtype.kind == "S":
            uniq, inv = _unique_bytes(col)
        else:
            uniq, inv = np.unique(col, return_inverse=True)
        if col.dtype.kind == "S":
            names = [u.decode("utf-8") for u in uniq.tolist()]
        else:
            names = uniq.tolist()
        ids = db.intern(names)
        return ids[inv.reshape(n)].astype(np.int32, copy=False)
    values = col.tolist() if isinstance(col, np.ndarray) else list(col)
    uniq = list(dict.fromkeys(values))
    ids = db.intern(uniq)
    lookup = dict(zip(uniq, ids.tolist()))
    return np.fromiter(map(lookup.__getitem__, values), dtype=np.int32, count=len(values))


_MIX = np.uint64(0x9E3779B97F4A7C15)


def _unique_bytes(col: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``np.unique(col, return_inverse=True)`` for a fixed-width bytes array, up to
    several times faster: the bytes are read as uint64 words, hashed into one word,
    uniqued as integers and checked (a collision falls back to ``np.unique``). The
    distinct values are in no particular order."""
    n = len(col)
    w = col.dtype.itemsize
    k = (w + 7) // 8
    if k * 8 == w:
        words = np.ascontiguousarray(col).view(np.uint64).reshape(n, k)
    else:
        pad = np.zeros((n, k * 8), dtype=np.uint8)
        pad[:, :w] = np.ascontiguousarray(col).view(np.uint8).reshape(n, w)
        words = pad.view(np.uint64).reshape(n, k)
    if k == 1:
        first, inv = _unique_u64(words[:, 0])
        return col[first], inv
    h = words[:, 0].copy()
    for j in range(1, k):
        h *= _MIX
        h ^= words[:, j]
    first, inv = _unique_u64(h)
    if np.array_equal(words[first][inv], words):
        return col[first], inv
    uniq, inv = np.unique(col, return_inverse=True)
    return uniq, inv.reshape(n)


def _unique_u64(h: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(an index of each distinct value, the inverse) of a uint64 array, by one
    unstable sort."""
    n = len(h)
    order = np.argsort(h)
    hs = h[order]
    flag = np.empty(n, dtype=bool)
    flag[0] = True
    np.not_equal(hs[1:], hs[:-1], out=flag[1:])
    gid = np.cumsum(flag) - 1
    inv = np.empty(n, dtype=np.intp)
    inv[order] = gid
    return order[flag], inv


def intern_table(db, table: Table) -> np.ndarray:
    """int32 ``[n, arity]`` constant ids of a table's arguments."""
    n = len(table)
    out = np.empty((n, table.arity), dtype=np.int32)
    for j, col in enumerate(table.columns):
        out[:, j] = intern_column(db, col)
    return out
