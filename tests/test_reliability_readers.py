"""Property-based tests of the data and config readers (issue 13, items 1, 4, 9).

* The TSV reader against Python's ``csv`` module (and ``float``) over generated
  tables: field lengths 1-40 bytes, unicode, every line end, blank and padded lines,
  files with and without a final newline — same rows, same values.
* The config readers (JSON and YAML) over generated documents: a result or a
  diagnostic with a code, never an internal error; duplicate keys and deep nesting
  are diagnostics with positions.
"""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pslc.data.config import SpecError, read_structured
from pslc.data.tsv import _WordReader, parse_table
from pslc.textio import MAX_DEPTH, StructuredError, load_yaml, loads_json

SETTINGS = settings(max_examples=400, deadline=None, database=None, derandomize=True,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])

# a constant: no tab, no line end, no NUL, no leading/trailing char <= U+0020 (lines are trimmed)
_INNER = st.characters(blacklist_categories=("Cs",), blacklist_characters="\t\n\r\x00\x0b\x0c\x1c\x1d\x1e\x85\u2028\u2029")
_EDGE = _INNER.filter(lambda c: ord(c) > 32)
FIELD = st.one_of(
    st.builds(lambda a, m, b: a + m + b, _EDGE, st.text(_INNER, max_size=38), _EDGE),
    _EDGE)
VALUE = st.one_of(st.floats(0, 1), st.sampled_from([0.0, 1.0, 0.30000000000000004, 1e-300]))
LINE_END = st.sampled_from(["\n", "\r\n", "\r"])


def _rows_via_csv(text: str) -> list[list[str]]:
    """What the file says, read by the standard library: csv with tabs, no quoting,
    lines trimmed of chars <= U+0020 (Java's trim), blank lines skipped."""
    norm = text.replace("\r\n", "\n").replace("\r", "\n")
    lines = [ln.strip("".join(map(chr, range(33)))) for ln in norm.split("\n")]
    lines = [ln for ln in lines if ln]
    return list(csv.reader(io.StringIO("\n".join(lines)), delimiter="\t", quoting=csv.QUOTE_NONE,
                           lineterminator="\n"))


@st.composite
def tables(draw):
    arity = draw(st.integers(1, 3))
    n = draw(st.integers(1, 12))
    with_value = draw(st.booleans())
    rows = []
    for _ in range(n):
        row = [draw(FIELD) for _ in range(arity)]
        if with_value:
            row.append(repr(draw(VALUE)))
        rows.append(row)
    ends = [draw(LINE_END) for _ in range(n)]
    pads = draw(st.lists(st.sampled_from(["", " ", "\t ", "  "]), min_size=n, max_size=n))
    blank = draw(st.lists(st.booleans(), min_size=n, max_size=n))
    parts = []
    for row, end, pad, b in zip(rows, ends, pads, blank):
        parts.append(pad + "\t".join(row) + end + (" \n" if b else ""))
    text = "".join(parts)
    tail = draw(st.sampled_from(["keep", "strip", "spaces"]))
    if tail == "strip":
        text = text.rstrip("\r\n ")
    elif tail == "spaces":
        text += "   "
    return arity, with_value, rows, text


@SETTINGS
@given(tables())
def test_tsv_reader_matches_csv(case):
    arity, with_value, rows, text = case
    table = parse_table(text.encode("utf-8"), "x.tsv", arity, "observations")
    assert not table.has_errors, [d.message for d in table.diagnostics]
    expected = _rows_via_csv(text)
    assert len(expected) == len(rows) == len(table)
    for j in range(arity):
        got = [b.decode("utf-8") for b in table.columns[j].tolist()]
        assert got == [r[j] for r in expected]
    if with_value:
        assert table.values is not None
        np.testing.assert_array_equal(table.values, np.array([float(r[-1]) for r in expected]))
    else:
        assert table.values is None


@SETTINGS
@given(st.lists(st.binary(min_size=0, max_size=40), min_size=1, max_size=30), st.integers(0, 40))
def test_word_reader_any_field_near_the_end(fields, tail):
    """Fields of any length whose row starts anywhere, the file's last bytes included
    (the crash of issue 13 item 1: a long field in a column whose last row is short)."""
    data = b"".join(fields) + bytes(tail)
    bounds = np.cumsum([0] + [len(f) for f in fields])
    s, e = bounds[:-1].astype(np.int64), bounds[1:].astype(np.int64)
    col = _WordReader(data).column(s, e)
    assert [bytes(c) for c in col.tolist()] == [f.rstrip(b"\x00") for f in fields]


def test_issue_example_long_value_then_short_last_row(tmp_path):
    data = b"alice\tcarol\t0.30000000000000004\nbob\talice\t0\n"
    table = parse_table(data, "knows_truth.tsv", 2, "truth")
    assert not table.has_errors
    assert table.values.tolist() == [0.30000000000000004, 0.0]
    long = b"a" * 300 + b"\tb\n" + b"c\td\n"
    table = parse_table(long, "k.tsv", 2, "observations")
    assert [c.decode() for c in table.columns[0].tolist()] == ["a" * 300, "c"]


# -- configs ---------------------------------------------------------------------------------
JSON_SCALAR = st.one_of(st.none(), st.booleans(), st.integers(), st.floats(allow_nan=False), st.text(max_size=8))
JSON_DOC = st.recursive(JSON_SCALAR, lambda kids: st.one_of(
    st.lists(kids, max_size=4), st.dictionaries(st.text(max_size=6), kids, max_size=4)), max_leaves=25)


def _expect_result_or_diagnostic(path):
    try:
        read_structured(path)
    except SpecError as e:
        assert e.diagnostics and all(d.code.startswith("PSL") for d in e.diagnostics)


@SETTINGS
@given(JSON_DOC, st.sampled_from([".json", ".yaml"]), st.integers(0, 3), st.sampled_from(["", "{", "[", "}", ",", ":", "'"]))
def test_config_readers_never_fail_internally(tmp_path_factory, doc, suffix, cut, junk):
    text = json.dumps(doc)
    if cut:
        text = text[: len(text) * cut // 4] + junk
    path = tmp_path_factory.mktemp("cfg") / f"c{suffix}"
    path.write_text(text, encoding="utf-8")
    _expect_result_or_diagnostic(path)


@pytest.mark.parametrize("suffix", [".json", ".yaml"])
@pytest.mark.parametrize("shape", ["list", "dict"])
def test_deep_nesting_is_a_diagnostic(tmp_path, suffix, shape):
    n = 100_000
    text = "[" * n + "]" * n if shape == "list" else '{"a":' * n + "1" + "}" * n
    path = tmp_path / f"deep{suffix}"
    path.write_text(text)
    with pytest.raises(SpecError) as e:
        read_structured(path)
    d = e.value.diagnostics[0]
    assert d.code == "PSL401" and "nested more than" in d.message
    assert d.line == 1 and d.column is not None and d.column > MAX_DEPTH - 1


def test_nesting_up_to_the_limit_reads():
    assert loads_json("[" * MAX_DEPTH + "]" * MAX_DEPTH) is not None
    assert load_yaml("[" * MAX_DEPTH + "]" * MAX_DEPTH) is not None


@pytest.mark.parametrize("suffix", [".json", ".yaml"])
def test_huge_number_is_a_diagnostic(tmp_path, suffix):
    path = tmp_path / f"num{suffix}"
    path.write_text('{"predicates": {"A/1": {"arity": ' + "9" * 100_000 + "}}}")
    with pytest.raises(SpecError) as e:
        read_structured(path)
    assert e.value.diagnostics[0].code == "PSL401"
    assert "too long" in e.value.diagnostics[0].message


JSON_DUP = """{
  "predicates": {
    "Lived/2": {"observations": ["lived_obs.tsv"]},
    "Knows/2": {"observations": ["a.tsv"], "targets": {"all": ["t.tsv"]}},
    "Lived/2": {}
  }
}
"""
YAML_DUP = """predicates:
  Lived/2:
    observations: [lived_obs.tsv]
  Knows/2:
    observations: [a.tsv]
  Lived/2: {}
"""


@pytest.mark.parametrize("suffix,text,first,line,column",
                         [(".json", JSON_DUP, 3, 5, 5), (".yaml", YAML_DUP, 2, 6, 3)])
def test_duplicate_keys_are_rejected_with_positions(tmp_path, suffix, text, first, line, column):
    path = tmp_path / f"dup{suffix}"
    path.write_text(text)
    with pytest.raises(SpecError) as e:
        read_structured(path)
    d = e.value.diagnostics[0]
    assert d.code == "PSL401" and "duplicate key `Lived/2`" in d.message and f"line {first})" in d.message
    assert (d.line, d.column) == (line, column)


def test_same_key_in_different_objects_is_fine():
    doc = loads_json('{"a": {"x": 1}, "b": {"x": 2}, "x": 3}')
    assert doc == {"a": {"x": 1}, "b": {"x": 2}, "x": 3}
    with pytest.raises(StructuredError) as e:
        loads_json('{"a": {"x": 1}, "x": 2, "b": {"x": 3}, "x": 4}')
    assert e.value.column == 40  # the outer second `"x"`, not one inside {"b": ...}
    assert load_yaml("a: {x: 1}\nb: {x: 2}\n") == {"a": {"x": 1}, "b": {"x": 2}}


@pytest.mark.parametrize("key", ["Knows/99999999999999999999", "Knows/1001", "Knows/0"])
def test_absurd_arity_is_a_diagnostic(tmp_path, key):
    from pslc.data.config import read_runtime_config

    path = tmp_path / "c.json"
    path.write_text(json.dumps({"predicates": {key: {}}}))
    spec = read_runtime_config(path)
    assert [d.code for d in spec.diagnostics] == ["PSL415"]
    assert spec.diagnostics[0].line == 1


@pytest.mark.parametrize("digits", ["\u0662", "\uff12", "1_0", "\u0968"])  # Arabic-Indic, full-width, _, Devanagari
def test_arity_takes_ascii_digits_only(tmp_path, digits):
    """int() reads these as 2 or 10; the lexer reads numbers as ASCII digits, so the readers do."""
    from pslc.data.config import read_data_file, read_runtime_config
    from pslc.data.sources import from_python

    key = f"Knows/{digits}"
    path = tmp_path / "c.json"
    path.write_text(json.dumps({"predicates": {key: {}}}))
    data = tmp_path / "m.data"
    data.write_text(f"predicates:\n  {key}: open\n", encoding="utf-8")
    for spec in (read_runtime_config(path), read_data_file(data), from_python({key: {}})):
        assert [d.code for d in spec.diagnostics] == ["PSL401"]
        assert f"`{digits}` is not an arity" in spec.diagnostics[0].message
        assert spec.predicates == {}
    path.write_text(json.dumps({"predicates": {"Knows/2": {}, "Likes/+3": {}}}))
    spec = read_runtime_config(path)
    assert spec.diagnostics == [] and [p.arity for p in spec.predicates.values()] == [2, 3]


# -- data files that are not files (issue 13 item 8) -------------------------------------------
def _paper_data(tmp_path):
    from pslc.data.synthetic import generate_paper_data

    return generate_paper_data(tmp_path / "d", 2, 3, seed=0)


@pytest.mark.parametrize("kind", ["folder", "fifo", "dangling", "loop", "dev-zero"])
def test_a_data_name_that_is_not_a_file_is_an_error(tmp_path, kind, capsys):
    import os

    from pslc.cli import main

    data = _paper_data(tmp_path)
    victim = data / "hascolor_obs.tsv"
    victim.unlink()
    if kind == "folder":
        victim.mkdir()
    elif kind == "fifo":
        os.mkfifo(victim)
    elif kind == "dangling":
        victim.symlink_to(tmp_path / "gone.tsv")
    elif kind == "loop":
        victim.symlink_to(victim)
    else:
        victim.symlink_to("/dev/zero")
    paper = str(Path(__file__).resolve().parents[1] / "rules" / "street" / "paper.psl")
    assert main(["infer", paper, "--data", str(data), "-o", str(tmp_path / "out"), "-q"]) == 1
    err = capsys.readouterr().err
    assert "PSL404" in err and "hascolor_obs.tsv" in err and "internal error" not in err
    assert not (tmp_path / "out").exists()


def test_a_config_naming_a_fifo_is_an_error(tmp_path):
    import os

    from pslc.data.config import read_runtime_config

    os.mkfifo(tmp_path / "k.tsv")
    path = tmp_path / "c.json"
    path.write_text(json.dumps({"predicates": {"Knows/2": {"observations": ["k.tsv"]}}}))
    spec = read_runtime_config(path)
    assert [d.code for d in spec.diagnostics] == ["PSL404"] and "a FIFO" in spec.diagnostics[0].message


def test_an_image_over_opencvs_pixel_limit_is_a_diagnostic(tmp_path):
    """A PNG header claiming 40,000 x 40,000 pixels (OpenCV reads at most 2^30)."""
    pytest.importorskip("cv2")
    import struct
    import zlib

    from pslc.errors import DataError
    from pslc.scenes.imageio import read_image

    def chunk(kind: bytes, body: bytes) -> bytes:
        return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body))

    png = (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", 40_000, 40_000, 8, 2, 0, 0, 0))
           + chunk(b"IDAT", zlib.compress(b"")) + chunk(b"IEND", b""))
    path = tmp_path / "huge.png"
    path.write_bytes(png)
    with pytest.raises(DataError) as e:
        read_image(path)
    d = e.value.diagnostics[0]
    assert d.code == "PSL601" and "more pixels than OpenCV reads" in d.message


@pytest.mark.parametrize("text,suffix,needle", [
    ('{"predicates": {"Knows/99999999999999999999": {"targets": ["x"]}}}', ".json", "from 1 to 1000"),
    ('{"predicates": {"Knows/2": {}, "Knows/2": {"targets": ["x"]}}}', ".json", "duplicate key"),
    ("predicates:\n  KNOWS:\n    arity: 5000\n", ".yaml", "1000"),
    ("predicates:\n  KNOWS: {arity: 2}\n  KNOWS: {arity: 3}\n", ".yaml", "duplicate key"),
])
def test_schema_files_are_read_strictly(tmp_path, capsys, text, suffix, needle):
    from pslc.cli import main

    schema = tmp_path / f"s{suffix}"
    schema.write_text(text)
    rules = tmp_path / "r.psl"
    rules.write_text("1.0: Knows(A, B) >> Knows(B, A) ^2\n")
    assert main(["lint", "--schema", str(schema), str(rules)]) == 1
    cap = capsys.readouterr()
    text = cap.out + cap.err
    assert needle in text and "internal error" not in text


@pytest.mark.parametrize("command", ["experiment", "generate"])
def test_experiment_and_scene_configs_reject_duplicate_keys(tmp_path, capsys, command):
    from pslc.cli import main

    cfg = tmp_path / "c.yaml"
    cfg.write_text("seed: 1\nseed: 2\n" if command == "generate" else "name: a\nname: b\n")
    args = (["experiment", str(cfg), "--print-config"] if command == "experiment"
            else ["generate", "-n", "1", "--config", str(cfg), "-o", str(tmp_path / "g")])
    assert main(args) == 1
    err = capsys.readouterr().err
    assert "duplicate key" in err and "internal error" not in err


def test_a_100k_digit_value_and_a_100k_byte_constant():
    long_value = b"a\tb\t" + b"9" * 100_000 + b"\n" + b"c\td\t0.5\n"
    table = parse_table(long_value, "k.tsv", 2, "observations")
    assert [d.code for d in table.diagnostics] == ["PSL409"] and len(table) == 1
    long_constant = b"x" * 100_000 + b"\ty\t1\nz\tw\t0\n"
    table = parse_table(long_constant, "k.tsv", 2, "observations")
    assert not table.diagnostics
    assert table.columns[0][0].decode() == "x" * 100_000 and table.columns[0][1] == b"z"
