"""Progress output: a tqdm bar on a terminal, plain lines anywhere else.

Logs and CI capture stderr; tqdm's nested bars write cursor-movement codes (``ESC[A``)
and carriage returns there, which read as garbage. When stderr is not a terminal, a
:class:`LineProgress` writes one plain line at the start, at every tenth of the way
(by count, so the output is the same on every machine) and at the end; a task of
fewer than ten steps gets only its end line.
"""

from __future__ import annotations

import sys
from collections.abc import Iterable, Iterator
from typing import Any, TextIO


class LineProgress:
    """The part of tqdm's interface pslc uses, as plain lines."""

    def __init__(self, iterable: Iterable | None = None, desc: str = "", total: int | None = None,
                 unit: str = "it", file: TextIO | None = None, disable: bool = False, **_: Any):
        self.iterable = iterable
        if total is None and iterable is not None and hasattr(iterable, "__len__"):
            total = len(iterable)  # type: ignore[arg-type]
        self.total, self.desc, self.unit = total, desc, unit
        self.file = file if file is not None else sys.stderr
        self.disable = disable
        self.n = 0
        self.postfix = ""
        self._next_tenth = 1
        self._closed = False
        if not disable and total and total >= 10:
            self._line(f"0/{total} {unit}")

    def _line(self, text: str) -> None:
        tail = f" ({self.postfix})" if self.postfix else ""
        print(f"{self.desc}: {text}{tail}", file=self.file, flush=True)

    def update(self, n: int | float = 1) -> None:
        self.n += n
        if self.disable or not self.total or self.total < 10:
            return
        while self._next_tenth <= 9 and self.n * 10 >= self._next_tenth * self.total:
            self._next_tenth += 1
            if self.n < self.total:
                self._line(f"{int(self.n)}/{self.total} {self.unit}")

    def set_postfix(self, refresh: bool = False, **kw: Any) -> None:
        self.postfix = ", ".join(f"{k}={v}" for k, v in kw.items())

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        if not self.disable and self.n:
            total = f"/{self.total}" if self.total else ""
            self._line(f"{int(self.n)}{total} {self.unit} done")

    def __iter__(self) -> Iterator:
        assert self.iterable is not None
        try:
            for item in self.iterable:
                yield item
                self.update(1)
        finally:
            self.close()

    def __enter__(self) -> LineProgress:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def progress(iterable: Iterable | None = None, *, desc: str = "", total: int | None = None,
             unit: str = "it", disable: bool = False, file: TextIO | None = None,
             interactive: bool | None = None, **tqdm_options: Any):
    """A progress bar over ``iterable`` (or a manual one with ``total``), on stderr.

    ``interactive`` (default: whether the output is a terminal) picks tqdm; otherwise
    plain lines. Extra keyword arguments go to tqdm only."""
    out = file if file is not None else sys.stderr
    if interactive is None:
        interactive = bool(getattr(out, "isatty", lambda: False)())
    if not interactive:
        return LineProgress(iterable, desc=desc, total=total, unit=unit, file=out, disable=disable)
    from tqdm import tqdm

    return tqdm(iterable, desc=desc, total=total, unit=unit, file=out, disable=disable,
                leave=False, dynamic_ncols=True, **tqdm_options)
