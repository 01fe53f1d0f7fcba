"""Offsets in the analysed text and LSP positions (lines, UTF-16 columns).

The server analyses the document with ``\\r\\n`` turned into ``\\n`` (as the
front end reads files), which keeps every line and column where the editor has
it. Lines break at ``\\n``, ``\\r\\n`` and a lone ``\\r``, as the protocol says;
columns count UTF-16 code units unless the client chose ``utf-32``/``utf-8``.
"""

from __future__ import annotations

import bisect
import re

_BREAK = re.compile(r"\r\n|\r|\n")


def normalise(text: str) -> str:
    """The text the front end sees: ``\\r\\n`` line ends as ``\\n``."""
    return text.replace("\r\n", "\n") if "\r" in text else text


class LineIndex:
    """Line starts of one text and conversions between offsets and positions."""

    __slots__ = ("encoding", "starts", "text")

    def __init__(self, text: str, encoding: str = "utf-16"):
        self.text = text
        self.encoding = encoding
        starts = [0]
        if "\r" in text:
            starts += [m.end() for m in _BREAK.finditer(text)]
        else:
            find = text.find
            pos = find("\n")
            while pos != -1:
                starts.append(pos + 1)
                pos = find("\n", pos + 1)
        self.starts = starts

    @property
    def n_lines(self) -> int:
        return len(self.starts)

    def line_end(self, line: int) -> int:
        """Offset of the end of a 0-based line, before its line break."""
        if line + 1 >= len(self.starts):
            return len(self.text)
        end = self.starts[line + 1]
        text = self.text
        while end > self.starts[line] and text[end - 1] in "\r\n":
            end -= 1
        return end

    def line_text(self, line: int) -> str:
        if line < 0 or line >= len(self.starts):
            return ""
        return self.text[self.starts[line]:self.line_end(line)]

    def _width(self, s: str) -> int:
        if s.isascii() or self.encoding == "utf-32":
            return len(s)
        if self.encoding == "utf-8":
            return len(s.encode("utf-8", "surrogatepass"))
        return len(s) + sum(1 for ch in s if ord(ch) > 0xFFFF)

    def position(self, offset: int) -> tuple[int, int]:
        """0-based (line, character) of an offset (clamped into the text)."""
        offset = max(0, min(offset, len(self.text)))
        line = bisect.bisect_right(self.starts, offset) - 1
        start = self.starts[line]
        end = self.line_end(line)
        return line, self._width(self.text[start:min(offset, end)])

    def offset(self, line: int, character: int) -> int:
        """The offset of a 0-based position; past the end of a line is its end."""
        if line < 0:
            return 0
        if line >= len(self.starts):
            return len(self.text)
        start, end = self.starts[line], self.line_end(line)
        seg = self.text[start:end]
        if seg.isascii() or self.encoding == "utf-32":
            return start + max(0, min(character, len(seg)))
        units = 0
        for i, ch in enumerate(seg):
            if units >= character:
                return start + i
            if self.encoding == "utf-8":
                units += len(ch.encode("utf-8", "surrogatepass"))
            else:
                units += 2 if ord(ch) > 0xFFFF else 1
        return end
