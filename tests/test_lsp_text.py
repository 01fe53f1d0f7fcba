"""Positions for the language server: offsets <-> (line, UTF-16 / UTF-8 / UTF-32 column)."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from pslc.lsp.text import LineIndex, normalise


def test_utf16_columns_count_surrogate_pairs():
    text = "1: A('💥', X) >> B(X) ^2\nC(é)"
    idx = LineIndex(text)
    x = text.index("X")
    assert idx.position(x) == (0, x + 1)  # the emoji is two UTF-16 code units
    assert idx.offset(0, x + 1) == x
    assert LineIndex(text, "utf-32").position(x) == (0, x)
    assert LineIndex(text, "utf-8").position(x) == (0, x + 3)
    assert idx.position(text.index("é") + 1) == (1, 3)


def test_line_breaks_as_the_protocol_counts_them():
    text = normalise("a\r\nb\rc\nd")
    assert text == "a\nb\rc\nd"
    idx = LineIndex(text)
    assert idx.n_lines == 4
    assert [idx.line_text(i) for i in range(4)] == ["a", "b", "c", "d"]
    assert idx.position(text.index("c")) == (2, 0)
    assert idx.offset(9, 0) == len(text) and idx.offset(1, 99) == text.index("b") + 1


@settings(max_examples=300, deadline=None, database=None, derandomize=True)
@given(st.text(alphabet=st.sampled_from(list("ab é💥\n\r\t'")), max_size=60), st.data())
def test_offset_and_position_round_trip(text, data):
    text = normalise(text)
    for enc in ("utf-16", "utf-8", "utf-32"):
        idx = LineIndex(text, enc)
        off = data.draw(st.integers(0, len(text)))
        line, col = idx.position(off)
        back = idx.offset(line, col)
        # an offset inside a line break maps to the end of its line
        assert back == off or text[back:off].strip("\r\n") == ""
