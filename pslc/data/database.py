"""The object database: observations, targets and truth per predicate, interned
to integer ids and kept as numpy columns (never one Python object per atom).

Constants are strings (the reference's default ``UniqueStringID``); the order
used by ``%`` is their string order, available as :meth:`ObjectDatabase.rank`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Iterable, Sequence

import numpy as np


@dataclass
class AtomRows:
    """Rows of one partition of one predicate.

    Attributes:
        args: int32 ``[n, arity]`` constant ids.
        values: float64 ``[n]`` soft truth values (targets: the initial value, NaN when none).
        path: the file the rows came from, if any (for messages).
        lines: int32 ``[n]`` 1-based line numbers in ``path``, if known.
    """

    args: np.ndarray
    values: np.ndarray
    path: str | None = None
    lines: np.ndarray | None = None

    @classmethod
    def empty(cls, arity: int) -> "AtomRows":
        return cls(np.zeros((0, arity), dtype=np.int32), np.zeros(0, dtype=np.float64))

    def __len__(self) -> int:
        return int(self.values.shape[0])

    def concat(self, other: "AtomRows") -> "AtomRows":
        if len(self) == 0:
            return other
        if len(other) == 0:
            return self
        lines = None
        if self.lines is not None and other.lines is not None and self.path == other.path:
            lines = np.concatenate([self.lines, other.lines])
        return AtomRows(np.concatenate([self.args, other.args]), np.concatenate([self.values, other.values]),
                        self.path if self.path == other.path else None, lines)

    def where(self, i: int) -> tuple[str | None, int | None]:
        """(path, line) of row ``i``, for messages."""
        line = int(self.lines[i]) if self.lines is not None else None
        return self.path, line


@dataclass
class PredicateData:
    """All data of one predicate. ``closed`` is True when it has no targets
    (the reference's rule in 2.4: open iff it has targets or ``force-open``)."""

    name: str
    arity: int
    observed: AtomRows
    targets: AtomRows
    truth: AtomRows
    force_open: bool = False

    @property
    def closed(self) -> bool:
        return len(self.targets) == 0 and not self.force_open


@dataclass
class ObjectDatabase:
    """Constants interned to ids, and per-predicate atom rows."""

    constants: list[str] = field(default_factory=list)
    index: dict[str, int] = field(default_factory=dict)
    predicates: dict[str, PredicateData] = field(default_factory=dict)
    _rank: np.ndarray | None = field(default=None, repr=False)

    # -- constants -------------------------------------------------------------
    def intern(self, values: Iterable[str]) -> np.ndarray:
        """Ids of the given constants, adding new ones."""
        idx = self.index
        consts = self.constants
        out = []
        for v in values:
            i = idx.get(v)
            if i is None:
                i = len(consts)
                idx[v] = i
                consts.append(v)
            out.append(i)
        self._rank = None
        return np.asarray(out, dtype=np.int32)

    def intern_matrix(self, rows: Sequence[Sequence[str]], arity: int) -> np.ndarray:
        flat = self.intern(v for r in rows for v in r)
        return flat.reshape(len(rows), arity)

    def rank(self) -> np.ndarray:
        """``rank[id]``: the position of each constant in string order (for ``%``)."""
        if self._rank is None or len(self._rank) != len(self.constants):
            order = np.argsort(np.asarray(self.constants, dtype=object), kind="stable")
            rank = np.empty(len(order), dtype=np.int64)
            rank[order] = np.arange(len(order))
            self._rank = rank
        return self._rank

    def constant_id(self, value: str) -> int | None:
        return self.index.get(value)

    # -- predicates ----------------------------------------------------------------
    def predicate(self, name: str, arity: int | None = None) -> PredicateData:
        """The data of a predicate, created empty on first use."""
        key = name.upper()
        pd = self.predicates.get(key)
        if pd is None:
            if arity is None:
                raise KeyError(name)
            pd = PredicateData(key, arity, AtomRows.empty(arity), AtomRows.empty(arity),
                               AtomRows.empty(arity))
            self.predicates[key] = pd
        return pd

    def add_rows(self, partition: str, name: str, rows: Sequence[Sequence[str]],
                 values: Sequence[float] | np.ndarray | None = None, *, arity: int | None = None,
                 path: str | None = None, lines: Sequence[int] | None = None) -> None:
        """Add rows to ``observed``, ``targets`` or ``truth`` of a predicate.

        ``values`` defaults to 1.0 for observations and truth (the reference's
        default) and NaN (no initial value) for targets.
        """
        if partition not in ("observed", "targets", "truth"):
            raise ValueError(f"unknown partition {partition!r}")
        ar = arity if arity is not None else (len(rows[0]) if len(rows) else None)
        pd = self.predicate(name, ar)
        args = self.intern_matrix(rows, pd.arity) if len(rows) else np.zeros((0, pd.arity), np.int32)
        if values is None:
            fill = np.nan if partition == "targets" else 1.0
            vals = np.full(len(rows), fill, dtype=np.float64)
        else:
            vals = np.asarray(values, dtype=np.float64)
        new = AtomRows(args, vals, path, None if lines is None else np.asarray(lines, dtype=np.int32))
        setattr(pd, partition, getattr(pd, partition).concat(new))

    def add_observations(self, name, rows, values=None, **kw) -> None:
        self.add_rows("observed", name, rows, values, **kw)

    def add_targets(self, name, rows, values=None, **kw) -> None:
        self.add_rows("targets", name, rows, values, **kw)

    def add_truth(self, name, rows, values=None, **kw) -> None:
        self.add_rows("truth", name, rows, values, **kw)

    def declare(self, name: str, arity: int, force_open: bool = False) -> PredicateData:
        pd = self.predicate(name, arity)
        pd.force_open = pd.force_open or force_open
        return pd

    # -- views ----------------------------------------------------------------------
    def n_atoms(self) -> int:
        return sum(len(p.observed) + len(p.targets) for p in self.predicates.values())

    def decode(self, ids: np.ndarray) -> list[str]:
        c = self.constants
        return [c[i] for i in ids]
