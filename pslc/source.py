"""Source files and spans: every source-derived value points back at the text."""

from __future__ import annotations

import bisect
import re
from dataclasses import dataclass, field


_LINE_END = re.compile(r"\r\n?|\n")


@dataclass(frozen=True, slots=True)
class Span:
    """Half-open character range ``[start, end)`` in one source file."""

    start: int
    end: int

    def __post_init__(self) -> None:
        if self.end < self.start:
            object.__setattr__(self, "end", self.start)


@dataclass(frozen=True)
class SourceFile:
    """A named text with a line index; line and column are computed only when rendering."""

    name: str
    text: str
    _line_starts: tuple[int, ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        starts = [0]
        if "\r" in self.text:  # `\r\n` and a lone `\r` end a line too (as the reference reads them)
            starts.extend(m.end() for m in _LINE_END.finditer(self.text))
        else:
            find = self.text.find
            pos = find("\n")
            while pos != -1:
                starts.append(pos + 1)
                pos = find("\n", pos + 1)
        object.__setattr__(self, "_line_starts", tuple(starts))

    def line_col(self, offset: int) -> tuple[int, int]:
        """1-based line and column (in characters) of a character offset."""
        offset = max(0, min(offset, len(self.text)))
        line = bisect.bisect_right(self._line_starts, offset) - 1
        return line + 1, offset - self._line_starts[line] + 1

    def line_text(self, line: int) -> str:
        """The text of a 1-based line, without its newline."""
        if line < 1 or line > len(self._line_starts):
            return ""
        start = self._line_starts[line - 1]
        if line < len(self._line_starts):
            return self.text[start:self._line_starts[line]].rstrip("\r\n")
        return self.text[start:]

    def line_bounds(self, line: int) -> tuple[int, int]:
        """``[start, end)`` offsets of a 1-based line, its line end included."""
        if line < 1 or line > len(self._line_starts):
            return len(self.text), len(self.text)
        start = self._line_starts[line - 1]
        end = self._line_starts[line] if line < len(self._line_starts) else len(self.text)
        return start, end

    @property
    def n_lines(self) -> int:
        return len(self._line_starts)
