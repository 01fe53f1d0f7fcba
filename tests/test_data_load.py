"""Loading data: every source format gives the same database, and every bad input
gives a diagnostic with the right code, message and location."""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

import numpy as np
import pytest

from pslc.codes import lookup, registry
from pslc.data.database import ObjectDatabase
from pslc.data.load import DataSet, check_targets_cover, load_database, missing_target_diagnostic
from pslc.diagnostics import Severity, render_full
from pslc.errors import DataError
from pslc.model.resolve import resolve
from pslc.model.schema import PredicateDecl, Schema
from pslc.syntax.parse import parse
from pslc.textio import loads_lenient_json, to_strict_json

FIXTURE = Path(__file__).parent / "fixtures" / "data" / "knows"

EXPECTED = {
    "KNOWS": {
        "observed": [(("alice", "bob"), 0.9), (("bob", "carol"), 0.4), (("carol", "alice"), 1.0)],
        "targets": [(("alice", "carol"), None), (("bob", "alice"), None), (("carol", "bob"), None)],
        "truth": [(("alice", "carol"), 1.0), (("bob", "alice"), 0.0)],
    },
    "LIVED": {
        "observed": [(("alice", "paris"), 1.0), (("bob", "paris"), 1.0), (("carol", "lyon"), 1.0)],
        "targets": [],
        "truth": [],
    },
}


def snapshot(db: ObjectDatabase) -> dict:
    out = {}
    for name, pd in sorted(db.predicates.items()):
        out[name] = {}
        for part in ("observed", "targets", "truth"):
            rows = getattr(pd, part)
            items = []
            for i in range(len(rows)):
                v = float(rows.values[i])
                items.append((tuple(db.decode(rows.args[i])), None if np.isnan(v) else v))
            out[name][part] = sorted(items)
    return out


def model_of(text: str, schema: Schema | None = None):
    model, diags = resolve(parse(text, "rules.psl"), schema)
    assert not [d for d in diags if d.severity is Severity.ERROR], diags
    return model


KNOWS_MODEL = (FIXTURE / "knows.psl").read_text()


def load_error(source, **kw) -> DataError:
    with pytest.raises(DataError) as ei:
        load_database(source, **kw)
    return ei.value


def only(err: DataError, code: str):
    found = [d for d in err.diagnostics if d.code == code]
    assert found, f"no {code} in {[d.one_line() for d in err.diagnostics]}"
    return found[0]


def write(path: Path, text: str | bytes) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text, encoding="utf-8")
    return path


# -- every format, one database ------------------------------------------------------------------
def _python_lists() -> dict:
    return {
        "Knows/2": {
            "observations": [("alice", "bob", 0.9), ("bob", "carol", "0.4"), ["carol", "alice", 1]],
            "targets": [("alice", "carol"), ("bob", "alice"), ("carol", "bob")],
            "truth": [("alice", "carol", 1.0), ("bob", "alice", 0.0)],
        },
        "Lived": {"observations": [("alice", "paris"), ("bob", "paris"), ("carol", "lyon")]},
    }


def _python_arrays() -> dict:
    return {
        "KNOWS": {
            "observations": np.array([["alice", "bob", "0.9"], ["bob", "carol", "0.4"], ["carol", "alice", "1"]]),
            "targets": np.array([["alice", "carol"], ["bob", "alice"], ["carol", "bob"]]),
            "truth": np.array([["alice", "carol", "1"], ["bob", "alice", "0"]], dtype=object),
        },
        "lived/2": {"observations": np.array([["alice", "paris"], ["bob", "paris"], ["carol", "lyon"]])},
    }


@pytest.mark.parametrize("source", [
    "config.json", "configs/config.yaml", "knows.data", "data", "python-lists", "python-arrays",
    "python-paths", "pandas",
])
def test_every_format_loads_the_same_database(source):
    if source == "python-lists":
        src = _python_lists()
    elif source == "python-arrays":
        src = _python_arrays()
    elif source == "python-paths":
        d = FIXTURE / "data"
        src = {"Knows/2": {"observations": d / "knows_obs.tsv", "targets": [str(d / "knows_targets.tsv")],
                           "truth": d / "knows_truth.tsv"},
               "Lived/2": {"observations": d / "lived_obs.tsv"}}
    elif source == "pandas":
        pd = pytest.importorskip("pandas")
        src = {"Knows/2": {
            "observations": pd.DataFrame({"a": ["alice", "bob", "carol"], "b": ["bob", "carol", "alice"],
                                          "value": [0.9, 0.4, 1.0]}),
            "targets": pd.DataFrame({"a": ["alice", "bob", "carol"], "b": ["carol", "alice", "bob"]}),
            "truth": pd.DataFrame({"a": ["alice", "bob"], "b": ["carol", "alice"], "v": [1, 0]})},
            "Lived/2": {"observations": pd.DataFrame([["alice", "paris"], ["bob", "paris"], ["carol", "lyon"]])}}
    else:
        src = FIXTURE / source
    ds = load_database(src)
    assert isinstance(ds, DataSet)
    assert snapshot(ds.infer) == EXPECTED
    assert ds.learn is None
    knows, lived = ds.declarations.get("knows"), ds.declarations.get("LIVED")
    assert (knows.arity, knows.open, lived.arity, lived.open) == (2, True, 2, False)
    assert not ds.infer.predicate("KNOWS").closed and ds.infer.predicate("LIVED").closed
    assert not [d for d in ds.diagnostics if d.severity is not Severity.INFO]


def test_config_gives_rules_and_options():
    ds = load_database(FIXTURE / "config.json")
    assert ds.kind == "config" and ds.origin == FIXTURE / "config.json"
    assert Path(ds.rules).resolve() == (FIXTURE / "knows.psl").resolve()
    assert ds.options == {"inference.normalize": "false"}
    ds = load_database(FIXTURE / "configs" / "config.yaml")
    assert Path(ds.rules).resolve() == (FIXTURE / "knows.psl").resolve()


def test_directory_with_model_takes_arities_from_the_model():
    model = model_of(KNOWS_MODEL)
    ds = load_database(FIXTURE / "data", model=model)
    assert snapshot(ds.infer) == EXPECTED
    assert not ds.diagnostics  # no PSL418 guesses: the model gives the arities


def test_model_predicates_without_data_are_declared_empty(tmp_path):
    write(tmp_path / "knows_targets.tsv", "a\tb\n")
    model = model_of("1: Lived(P, L) & Likes(P, L) >> Knows(P, P) ^2")
    ds = load_database(tmp_path, model=model)
    assert ds.infer.predicate("LIKES").closed and len(ds.infer.predicate("LIKES").observed) == 0
    assert ds.infer.predicate("LIVED").arity == 2
    assert ds.declarations.get("LIKES").open is False


def test_directory_names_are_case_insensitive_and_accept_variants(tmp_path):
    write(tmp_path / "KNOWS_Observations.txt", "alice\tbob\t0.5\n")
    write(tmp_path / "knows_target.tsv", "bob\talice\n")
    write(tmp_path / "Knows_truth.TSV", "bob\talice\t1\n")
    write(tmp_path / "knows_obs_v2.tsv", "x\ty\n")
    write(tmp_path / "meta.json", "{}")
    ds = load_database(tmp_path)
    s = snapshot(ds.infer)
    assert s["KNOWS"] == {"observed": [(("alice", "bob"), 0.5)], "targets": [(("bob", "alice"), None)],
                          "truth": [(("bob", "alice"), 1.0)]}
    ignored = [d for d in ds.diagnostics if d.code == "PSL420"]
    assert len(ignored) == 1 and "knows_obs_v2.tsv" in ignored[0].message
    assert ignored[0].path.endswith("knows_obs_v2.tsv")


def test_paper_layout_from_gen_paper_data(tmp_path):
    gen = Path("/work/shared/tools/refpsl/gen_paper_data.py")
    if not gen.exists():
        pytest.skip("needs ../shared/tools/refpsl")
    import subprocess
    import sys

    subprocess.run([sys.executable, str(gen), "--images", "3", "--objects", "4", "--out", str(tmp_path)],
                   check=True, capture_output=True)
    meta = json.loads((tmp_path / "meta.json").read_text())
    ds = load_database(tmp_path)
    db = ds.infer
    assert len(db.predicate("ISTYPE").targets) == meta["rows"]["istype_targets"]
    assert len(db.predicate("DISTANCE").observed) == meta["rows"]["distance_obs"]
    assert not db.predicate("ISTYPE").closed and db.predicate("HASCOLOR").closed
    assert set(np.unique(db.predicate("ISTYPE").truth.values)) <= {0.0, 1.0}


def test_inline_rows_and_files_mix(tmp_path):
    write(tmp_path / "data" / "knows_obs.tsv", "alice\tbob\t0.9\n")
    cfg = {"predicates": {
        "Knows/2": {"observations": ["data/knows_obs.tsv", ["bob", "carol", 0.4], ["carol", "alice"]],
                    "targets": [["alice", "carol"], ["bob", "alice"], ["carol", "bob"]],
                    "truth": [["alice", "carol", "1.0"], ["bob", "alice", 0]]},
        "Lived/2": {"observations": [["alice", "paris"], ["bob", "paris"], ["carol", "lyon"]]}}}
    ds = load_database(write(tmp_path / "c.json", json.dumps(cfg)))
    assert snapshot(ds.infer) == EXPECTED
    # inline rows point at the config line that holds them
    rows = ds.infer.predicate("LIVED").observed
    assert ds.where("LIVED", "observed", 0) == (str(tmp_path / "c.json"), 1)
    assert rows.lines is not None


def test_inline_rows_yaml_numbers_and_booleans(tmp_path):
    # as in the reference, each inline row alone has arity or arity + 1 elements
    cfg = write(tmp_path / "c.yaml", "predicates:\n  Flag/2:\n    observations:\n      - [1, true, 0.25]\n"
                                     "      - [2, false]\n    targets: [[3, x, 0.5], [4, y]]\n")
    s = snapshot(load_database(cfg).infer)
    assert s["FLAG"]["observed"] == [(("1", "true"), 0.25), (("2", "false"), 1.0)]
    assert s["FLAG"]["targets"] == [(("3", "x"), 0.5), (("4", "y"), None)]
    write(cfg, "predicates:\n  Flag/2:\n    observations:\n      - [1, true, 0.25]\n      - [2]\n")
    d = only(load_error(cfg), "PSL406")
    assert d.line == 3 and d.message == "inline row 2 has 1 element, expected 2 (the arguments of FLAG/2) or 3 (and a value)"


def test_learn_infer_split(tmp_path):
    write(tmp_path / "learn_obs.tsv", "a\tb\t0.2\n")
    write(tmp_path / "infer_obs.tsv", "c\td\t0.7\n")
    write(tmp_path / "shared_obs.tsv", "e\tf\n")
    cfg = """{
      "rules": ["1.0: Knows(A, B) >> Friends(A, B) ^2"],
      "learn": {"rules": ["2.0: Knows(A, B) >> Friends(A, B) ^2"], "options": {"x": 1}},
      "infer": {"options": {"y": "2"}},
      "options": {"z": true},
      "predicates": {
        "Knows/2": {"observations": {"all": ["shared_obs.tsv"], "learn": ["learn_obs.tsv"],
                                      "infer": ["infer_obs.tsv"]}},
        "Friends/2": {"targets": {"learn": [["a", "b"]], "infer": [["c", "d"], ["e", "f"]]},
                      "truth": {"learn": [["a", "b", 1]]}},
        "Only/1": {"targets": {"learn": [["a"]]}}
      }
    }"""
    ds = load_database(write(tmp_path / "c.json", cfg))
    infer, learn = snapshot(ds.infer), snapshot(ds.learn)
    assert infer["KNOWS"]["observed"] == [(("c", "d"), 0.7), (("e", "f"), 1.0)]
    assert learn["KNOWS"]["observed"] == [(("a", "b"), 0.2), (("e", "f"), 1.0)]
    assert infer["FRIENDS"]["targets"] == [(("c", "d"), None), (("e", "f"), None)]
    assert learn["FRIENDS"]["truth"] == [(("a", "b"), 1.0)] and infer["FRIENDS"]["truth"] == []
    # open iff targets in this split (or force-open), as the reference's isOpen(useInfer)
    assert ds.learn.predicate("ONLY").closed is False and ds.infer.predicate("ONLY").closed is True
    assert ds.declarations.get("ONLY").open is False
    assert ds.rules == ["1.0: Knows(A, B) >> Friends(A, B) ^2"]
    assert ds.learn_rules == ["2.0: Knows(A, B) >> Friends(A, B) ^2"]
    assert ds.options == {"z": "true", "y": "2"}
    # the learn split as the database for inference
    ds2 = load_database(tmp_path / "c.json", partition="learn")
    assert snapshot(ds2.infer) == learn and ds2.learn is None


def test_force_open_without_targets(tmp_path):
    ds = load_database(write(tmp_path / "c.json", '{"predicates": {"P/1": {"force-open": true}}}'))
    assert not ds.infer.predicate("P").closed and ds.declarations.get("P").open


def test_relative_and_absolute_paths(tmp_path):
    data = write(tmp_path / "elsewhere" / "x.tsv", "a\n")
    cfg = {"predicates": {"P/1": {"observations": [str(data), "../elsewhere/x.tsv"]}}}
    ds = load_database(write(tmp_path / "conf" / "c.json", json.dumps(cfg)))
    assert snapshot(ds.infer)["P"]["observed"] == [(("a",), 1.0)]  # twice, same value: one atom
    assert [d.code for d in ds.diagnostics] == ["PSL411"]


def test_lenient_json_forms(tmp_path):
    text = """# yaml-style comment
    {
      'predicates': {  // java comment
        'P/1': {'observations': [['it''s'], ["x", +0.5], ['y', 00.25],],},
      },
      /* block
         comment */
    }"""
    strict = to_strict_json(text)
    assert strict.count("\n") == text.count("\n")  # lines are kept for error messages
    with pytest.raises(ValueError):
        loads_lenient_json(text)  # '' inside single quotes is not an escape
    raw = loads_lenient_json(text.replace("'it''s'", "'it\\'s \"q\"'"))
    assert raw["predicates"]["P/1"]["observations"] == [["it's \"q\""], ["x", 0.5], ["y", 0.25]]
    ds = load_database(write(tmp_path / "c.json", text.replace("'it''s'", "'z'")))
    assert snapshot(ds.infer)["P"]["observed"] == [(("x",), 0.5), (("y",), 0.25), (("z",), 1.0)]


def test_tsv_trimming_blank_lines_crlf_and_bom(tmp_path):
    f = write(tmp_path / "p_obs.tsv", b"\xef\xbb\xbf\n  a\tb\t0.5  \r\n\r\n\t\nc\td\t1\r\n\n")
    ds = load_database(tmp_path)
    assert snapshot(ds.infer)["P"]["observed"] == [(("a", "b"), 0.5), (("c", "d"), 1.0)]
    assert ds.where("P", "observed", 0) == (str(f), 2)
    assert ds.where("P", "observed", 1) == (str(f), 5)
    # the first non-empty line decides: it has a value, so line 5 must have one
    write(f, "\n  a\tb\t0.5\nc\td\n")
    d = only(load_error(tmp_path), "PSL406")
    assert (d.line, d.message) == (3, "2 columns, expected 3 (P/2: arguments and a value, as on line 2)")


def test_values_default_and_target_initial_values(tmp_path):
    write(tmp_path / "p_obs.tsv", "a\nb\n")
    write(tmp_path / "q_targets.tsv", "a\t0.3\nb\t0.6\n")
    model = model_of("1: P(X) >> Q(X) ^2")
    ds = load_database(tmp_path, model=model)
    assert snapshot(ds.infer)["P"]["observed"] == [(("a",), 1.0), (("b",), 1.0)]
    assert snapshot(ds.infer)["Q"]["targets"] == [(("a",), 0.3), (("b",), 0.6)]


def test_same_atom_same_value_is_a_note_and_kept_once(tmp_path):
    write(tmp_path / "p_obs.tsv", "a\tb\t0.5\nc\td\t1\na\tb\t0.50\n")
    ds = load_database(tmp_path, model=model_of("1: P(X, Y) >> Q(X, Y) ^2"))
    assert snapshot(ds.infer)["P"]["observed"] == [(("a", "b"), 0.5), (("c", "d"), 1.0)]
    (d,) = [d for d in ds.diagnostics if d.code == "PSL411"]
    assert d.severity is Severity.INFO and d.line == 3 and "P('a', 'b')" in d.message


def test_where_names_each_file(tmp_path):
    a = write(tmp_path / "a.tsv", "x\ny\n")
    b = write(tmp_path / "b.tsv", "\n\nz\n")
    ds = load_database({"P/1": {"observations": [a, b]}})
    assert ds.where("P", "observed", 2) == (str(b), 3)
    assert ds.where("P", "observed", 1) == (str(a), 2)


def test_object_database_is_wrapped():
    db = ObjectDatabase()
    db.add_observations("P", [("a",)])
    ds = load_database(db, model=model_of("1: P(X) >> Q(X) ^2"))
    assert ds.infer is db and ds.declarations.get("Q").arity == 1


# -- errors, each with its location -----------------------------------------------------------------
def test_wrong_column_count(tmp_path):
    f = write(tmp_path / "knows_obs.tsv", "alice\tbob\t0.9\nbob\tcarol\t0.4\ncarol\t0.4\nx\ty\tz\t1\n")
    err = load_error(tmp_path, model=model_of(KNOWS_MODEL))
    d1, d2 = [d for d in err.diagnostics if d.code == "PSL406"]
    assert (d1.path, d1.line, d1.column) == (str(f), 3, 10)  # just past the end of the line
    assert d1.message == "2 columns, expected 3 (KNOWS/2: arguments and a value, as on line 1)"
    assert (d2.line, d2.column) == (4, 7) and d2.message.startswith("4 columns, expected 3")  # the extra column
    assert d1.help and "help:" in render_full(d1)


def test_first_line_with_wrong_column_count(tmp_path):
    f = write(tmp_path / "knows_obs.tsv", "a\tb\tc\td\na\tb\n")
    d = only(load_error(tmp_path, model=model_of(KNOWS_MODEL)), "PSL406")
    assert (d.path, d.line) == (str(f), 1) and "expected 2" in d.message


def test_non_numeric_value(tmp_path):
    f = write(tmp_path / "knows_obs.tsv", "alice\tbob\t0.9\nbob\tcarol\tyes\n")
    d = only(load_error(tmp_path, model=model_of(KNOWS_MODEL)), "PSL408")
    assert (d.path, d.line, d.column) == (str(f), 2, 11)
    assert d.message == "value `yes` is not a number"


def test_header_line_is_a_non_numeric_value(tmp_path):
    write(tmp_path / "knows_obs.tsv", "person\tfriend\tvalue\nalice\tbob\t0.9\n")
    d = only(load_error(tmp_path, model=model_of(KNOWS_MODEL)), "PSL408")
    assert d.line == 1 and "header" in d.help


@pytest.mark.parametrize("value", ["1.5", "-0.1", "nan", "inf"])
def test_value_out_of_range(tmp_path, value):
    f = write(tmp_path / "knows_truth.tsv", f"alice\tbob\t1\nbob\tcarol\t{value}\n")
    d = only(load_error(tmp_path, model=model_of(KNOWS_MODEL)), "PSL409")
    assert (d.path, d.line, d.column) == (str(f), 2, 11)
    assert d.message == f"value {value} is outside [0, 1]"


def test_value_out_of_range_in_python_rows():
    d = only(load_error({"P/1": {"observations": [("a", 0.5), ("b", 2.0)]}}), "PSL409")
    assert d.line == 2 and "row 2" in d.message and d.path == "<python: P observations>"


def test_same_atom_with_different_values(tmp_path):
    f = write(tmp_path / "knows_obs.tsv", "alice\tbob\t0.9\nbob\tcarol\t0.4\nalice\tbob\t0.2\n")
    d = only(load_error(tmp_path, model=model_of(KNOWS_MODEL)), "PSL410")
    assert (d.path, d.line) == (str(f), 3)
    assert d.message == f"KNOWS('alice', 'bob') is observed twice with different values: 0.2 here, 0.9 at {f}:1"


def test_same_atom_with_different_values_across_files(tmp_path):
    a = write(tmp_path / "a.tsv", "alice\tbob\t0.9\n")
    b = write(tmp_path / "b.tsv", "carol\tdave\t1\nalice\tbob\t0.3\n")
    cfg = write(tmp_path / "c.json", json.dumps({"predicates": {"Knows/2": {"truth": ["a.tsv", "b.tsv"]}}}))
    d = only(load_error(cfg), "PSL410")
    assert (d.path, d.line) == (str(b), 2) and f"{a}:1" in d.message and "in the truth" in d.message


def test_atom_both_observed_and_target(tmp_path):
    o = write(tmp_path / "knows_obs.tsv", "alice\tbob\t1.0\nbob\tcarol\t0.4\n")
    t = write(tmp_path / "knows_targets.tsv", "carol\talice\nbob\tcarol\n")
    d = only(load_error(tmp_path, model=model_of(KNOWS_MODEL)), "PSL412")
    assert d.severity is Severity.ERROR
    assert (d.path, d.line) == (str(t), 2)
    assert d.message == f"KNOWS('bob', 'carol') is both observed ({o}:2) and a target"


def test_observed_and_target_in_learn_split_only(tmp_path):
    cfg = {"predicates": {"K/1": {"observations": {"learn": [["a"]]}, "targets": [["a"], ["b"]]}}}
    err = load_error(write(tmp_path / "c.json", json.dumps(cfg)))
    d = only(err, "PSL412")
    assert "learn split" in d.message and d.path == str(tmp_path / "c.json") and d.line == 1


def test_targets_for_a_closed_predicate_in_data_file(tmp_path):
    write(tmp_path / "k.txt", "a\tb\n")
    f = write(tmp_path / "x.data", "predicates:\n  Knows/2: closed\ntargets:\n  Knows: k.txt\n")
    d = only(load_error(f), "PSL413")
    assert (d.path, d.line) == (str(f), 4)
    assert "Knows/2" in d.help and "declares closed" in d.message and "k.txt" in d.message


def test_targets_for_a_predicate_the_schema_declares_closed(tmp_path):
    write(tmp_path / "knows_targets.tsv", "a\tb\n")
    schema = Schema(predicates={"KNOWS": PredicateDecl(name="Knows", arity=2, open=False)})
    model = model_of("1: Knows(A, B) >> Knows(B, A) ^2", schema)
    d = only(load_error(tmp_path, model=model), "PSL413")
    assert d.path == str(tmp_path / "knows_targets.tsv")


def test_undeclared_predicate_in_data_file(tmp_path):
    write(tmp_path / "k.txt", "a\tb\n")
    f = write(tmp_path / "x.data", "predicates:\n  Knows/2: open\nobservations:\n  Knws: k.txt\n")
    d = only(load_error(f), "PSL414")
    assert (d.path, d.line) == (str(f), 4)
    assert str(tmp_path / "k.txt") in d.message and "Knws" in d.message
    assert "did you mean `Knows/2`" in d.help


def test_undeclared_predicate_in_folder_for_a_model(tmp_path):
    f = write(tmp_path / "knws_obs.tsv", "a\tb\n")
    write(tmp_path / "knows_targets.tsv", "a\tb\n")
    d = only(load_error(tmp_path, model=model_of(KNOWS_MODEL)), "PSL414")
    assert d.path == str(f) and str(f) in d.message and "KNWS" in d.message
    assert "did you mean KNOWS" in d.help


def test_undeclared_predicate_in_config_is_a_note(tmp_path):
    cfg = write(tmp_path / "c.json", '{"predicates": {"Knows/2": {}, "Other/1": {"observations": [["a"]]}}}')
    ds = load_database(cfg, model=model_of("1: Knows(A, B) >> Knows(B, A) ^2"))
    (d,) = [d for d in ds.diagnostics if d.code == "PSL419"]
    assert d.line == 1 and "OTHER" in d.message


@pytest.mark.parametrize("line,what", [
    ("alice bob 0.9", "uses spaces"),
    ("alice\tbob 0.9", "mixes tabs and spaces"),
    ("alice,bob,0.9", "uses commas"),
])
def test_tab_space_confusion(tmp_path, line, what):
    f = write(tmp_path / "knows_obs.tsv", f"carol\tdave\t1\n{line}\n")
    d = only(load_error(tmp_path, model=model_of(KNOWS_MODEL)), "PSL407")
    assert (d.path, d.line) == (str(f), 2)
    assert d.message == f"columns must be separated by tabs: this line {what}" + (" (CSV)" if "comma" in what else "")


def test_space_separated_file_without_arity(tmp_path):
    write(tmp_path / "knows_obs.tsv", "alice bob 0.9\n")
    d = only(load_error(tmp_path), "PSL407")
    assert d.line == 1 and "columns must be separated by tabs" in d.message


def test_constants_may_contain_spaces(tmp_path):
    write(tmp_path / "lived_obs.tsv", "alice\tnew york\n")
    ds = load_database(tmp_path, model=model_of(KNOWS_MODEL))
    assert snapshot(ds.infer)["LIVED"]["observed"] == [(("alice", "new york"), 1.0)]


def test_empty_argument(tmp_path):
    f = write(tmp_path / "knows_obs.tsv", "alice\tbob\t1\nalice\t\t1\n")
    d = only(load_error(tmp_path, model=model_of(KNOWS_MODEL)), "PSL417")
    assert (d.path, d.line, d.column) == (str(f), 2, 7) and d.message == "argument 2 is empty"


def test_empty_file_is_a_warning(tmp_path):
    f = write(tmp_path / "knows_obs.tsv", "\n  \n")
    write(tmp_path / "knows_targets.tsv", "a\tb\n")
    ds = load_database(tmp_path, model=model_of(KNOWS_MODEL))
    (d,) = [d for d in ds.diagnostics if d.code == "PSL405"]
    assert d.severity is Severity.WARNING and d.path == str(f) and "only blank lines" in d.message


def test_missing_data_file_names_the_config_line(tmp_path):
    cfg = write(tmp_path / "c.json", '{\n  "predicates": {\n    "Knows/2": {\n      "observations": ["nope.tsv"]\n    }\n  }\n}\n')
    d = only(load_error(cfg), "PSL403")
    assert (d.path, d.line) == (str(cfg), 4)
    assert str(tmp_path / "nope.tsv") in d.message and "relative" in d.help


def test_missing_rule_file(tmp_path):
    cfg = write(tmp_path / "c.yaml", "rules: model.psl\npredicates: {}\n")
    d = only(load_error(cfg), "PSL403")
    assert d.line == 1 and "model.psl" in d.message


def test_missing_source_and_empty_folder(tmp_path):
    d = only(load_error(tmp_path / "nothing.json"), "PSL403")
    assert "does not exist" in d.message
    (tmp_path / "empty").mkdir()
    d = only(load_error(tmp_path / "empty"), "PSL403")
    assert d.message == f"no data files in `{tmp_path / 'empty'}`"


def test_binary_file(tmp_path):
    f = write(tmp_path / "knows_obs.tsv", b"alice\tbob\t1\n\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR")
    d = only(load_error(tmp_path, model=model_of(KNOWS_MODEL)), "PSL404")
    assert d.path == str(f) and "binary" in d.message and d.line == 4  # the first NUL


def test_non_utf8_file(tmp_path):
    f = write(tmp_path / "knows_obs.tsv", "alice\tbob\t1\nJos\u00e9\tana\t1\n".encode("latin-1"))
    d = only(load_error(tmp_path, model=model_of(KNOWS_MODEL)), "PSL404")
    assert (d.path, d.line, d.column) == (str(f), 2, 4)
    assert d.message == f"data file `{f}` is not valid UTF-8 (byte 0xe9)" and "iconv" in d.help


def test_folder_as_data_file(tmp_path):
    (tmp_path / "sub").mkdir()
    cfg = write(tmp_path / "c.json", '{"predicates": {"P/1": {"observations": ["sub"]}}}')
    d = only(load_error(cfg), "PSL404")
    assert "is a folder" in d.message and d.line == 1


@pytest.mark.skipif(os.name != "posix" or os.geteuid() == 0, reason="root reads everything")
def test_unreadable_file(tmp_path):
    f = write(tmp_path / "p_obs.tsv", "a\n")
    f.chmod(0)
    try:
        d = only(load_error(tmp_path), "PSL404")
        assert "permission denied" in d.message
    finally:
        f.chmod(0o644)


def test_invalid_json_config(tmp_path):
    cfg = write(tmp_path / "c.json", '{\n  "predicates": {\n    "P/1": {"observations": [["a"]]}\n    "Q/1": {}\n  }\n}\n')
    d = only(load_error(cfg), "PSL401")
    assert (d.path, d.line) == (str(cfg), 4) and d.message.startswith("invalid JSON")


def test_invalid_yaml_config(tmp_path):
    cfg = write(tmp_path / "c.yaml", "predicates:\n  P/1:\n    observations: [a\n  Q/1: {}\n")
    d = only(load_error(cfg), "PSL401")
    assert d.path == str(cfg) and d.message.startswith("invalid YAML") and d.line in (3, 4)


def test_config_that_is_not_a_mapping(tmp_path):
    d = only(load_error(write(tmp_path / "c.json", "[1, 2]")), "PSL401")
    assert "mapping" in d.message


def test_unknown_top_level_key_in_data_file(tmp_path):
    write(tmp_path / "k.txt", "a\tb\n")
    f = write(tmp_path / "x.data", "predicates:\n  Knows/2: open\ntarget:\n  Knows: k.txt\n")
    d = only(load_error(f), "PSL402")
    assert (d.path, d.line) == (str(f), 3)
    assert d.message == "unknown top-level key `target` in the .data file"
    assert d.help.startswith("did you mean `targets`?")


def test_data_file_predicate_without_open_or_closed(tmp_path):
    f = write(tmp_path / "x.data", "predicates:\n  Knows/2: [block]\n")
    d = only(load_error(f), "PSL401")
    assert d.line == 2 and "must be declared `open` or `closed`" in d.message


@pytest.mark.parametrize("cfg,code,line,msg", [
    ('{"predicates": {},\n "option": {}}', "PSL402", 2, "unknown top-level key `option` in the runtime config"),
    ('{"predicates": {"P/1": {\n "observation": []}}}', "PSL402", 2, "predicate `P/1`: unknown key `observation`"),
    ('{"predicates": {"P/1": {"observations": {\n "test": []}}}}', "PSL402", 2,
     "predicate `P/1`: unknown split `test` in `observations`"),
    ('{"predicates": {\n "P/1": {"observations": "p.tsv"}}}', "PSL401", 2,
     "predicate `P/1`: `observations` must be a list (of paths or rows) or an object split by all/learn/infer"),
    ('{"predicates": {\n "P/2": {"arity": 3}}}', "PSL415", 2, "predicate `P/2`: arity 3 disagrees with `/2` in its name"),
    ('{"predicates": {\n "P": {"types": ["UniqueStringID"], "arity": 2}}}', "PSL415", 2,
     "predicate `P`: 1 types for arity 2"),
    ('{"predicates": {\n "P/1/2": {}}}', "PSL401", 2, "predicate `P/1/2`: a name may not contain a slash"),
    ('{"predicates": {\n "Sim/2": {"function": "org.x.Sim"}}}', "PSL421", 2,
     "predicate `Sim/2`: `function` predicates (Java classes) are not supported"),
    ('{"rules": 3, "predicates": {}}', "PSL401", 1, "`rules` must be a path to a .psl file or a list of rule strings"),
])
def test_config_structure_errors(tmp_path, cfg, code, line, msg):
    f = write(tmp_path / "c.json", cfg)
    d = only(load_error(f), code)
    assert (d.path, d.line, d.message) == (str(f), line, msg)
    assert d.help


def test_inline_row_of_the_wrong_length(tmp_path):
    f = write(tmp_path / "c.json", '{"predicates": {"P/2": {\n  "observations": [["a", "b"], ["a", "b", "c", "d"]]}}}')
    d = only(load_error(f), "PSL406")
    assert (d.path, d.line) == (str(f), 2) and "inline row 2 has 4 elements" in d.message


def test_arity_disagrees_with_the_model(tmp_path):
    f = write(tmp_path / "c.json", '{"predicates": {\n  "Knows/3": {"observations": [["a", "b", "c"]]}}}')
    d = only(load_error(f, model=model_of(KNOWS_MODEL)), "PSL415")
    assert (d.path, d.line) == (str(f), 2) and d.message == "KNOWS has arity 3 in the data but 2 in the rules"


def test_unknown_arity(tmp_path):
    d = only(load_error(write(tmp_path / "c.json", '{"predicates": {"P": {"force-open": true}}}')), "PSL415")
    assert "arity of P is unknown" in d.message


def test_errors_of_all_files_are_collected(tmp_path):
    write(tmp_path / "knows_obs.tsv", "alice\tbob\t2\n")
    write(tmp_path / "lived_obs.tsv", "alice paris\n")
    err = load_error(tmp_path, model=model_of(KNOWS_MODEL))
    assert {d.code for d in err.diagnostics} == {"PSL409", "PSL407"}
    assert str(err).startswith(str(tmp_path))  # the exception's text is the first diagnostic


def test_errors_are_ordered_by_file_and_line(tmp_path):
    write(tmp_path / "k.tsv", "alice\tbob\t0.9\nbob carol 0.4\nx\ty\t7\nalice\tbob\t0.2\n")
    write(tmp_path / "t.tsv", "alice\tbob\n")
    cfg = write(tmp_path / "c.json", '{\n "predicates": {\n  "Knows/2": {"observations": ["k.tsv"], '
                                     '"targets": ["t.tsv"],},\n  "Lived/2": {"observatons": []}\n }\n}\n')
    err = load_error(cfg)
    got = [(Path(d.path).name, d.line, d.code) for d in err.diagnostics]
    assert got == [("c.json", 4, "PSL402"), ("k.tsv", 2, "PSL407"), ("k.tsv", 3, "PSL409"),
                   ("k.tsv", 4, "PSL410"), ("t.tsv", 1, "PSL412")]
    assert all(d.help for d in err.diagnostics)


def test_python_rows_errors():
    err = load_error({"P/2": {"observations": [("a", "b", 0.5), ("c", "d", "high"), ("e",), ("f", "", 1)]}})
    assert [(d.code, d.line) for d in err.diagnostics] == [("PSL408", 2), ("PSL406", 3), ("PSL417", 4)]
    assert err.diagnostics[0].message == "value `high` of row 2 is not a number"
    assert err.diagnostics[1].message == "row 3 has 1 element, expected 3, as in row 1 (arguments and a value)"


def test_conflicting_target_initial_values(tmp_path):
    f = write(tmp_path / "q_targets.tsv", "a\t0.2\nb\na\t0.7\n")
    err = load_error(tmp_path, model=model_of("1: P(X) >> Q(X) ^2"))
    assert err  # line 2 lacks the initial value that line 1 has
    write(f, "a\t0.2\nb\t0.1\na\t0.7\n")
    d = only(load_error(tmp_path, model=model_of("1: P(X) >> Q(X) ^2")), "PSL410")
    assert d.line == 3 and "initial values" in d.message


def test_legacy_yaml_data_file_with_types(tmp_path):
    write(tmp_path / "k.txt", "a\tb\n")
    f = write(tmp_path / "legacy.yaml", "predicates:\n  Knows/2: [open, {types: [UniqueStringID, UniqueStringID]}]\n"
                                        "  Lived:\n    - closed\n    - types: [UniqueStringID, UniqueStringID]\n"
                                        "observations:\n  Lived/2: k.txt\ntargets:\n  Knows: [k.txt]\n")
    ds = load_database(f)
    assert ds.kind == "data"
    assert snapshot(ds.infer)["LIVED"]["observed"] == [(("a", "b"), 1.0)]
    assert ds.declarations.get("KNOWS").open and not ds.declarations.get("LIVED").open


def test_directory_without_model_notes_inferred_arities():
    ds = load_database(FIXTURE / "data")
    notes = {Path(d.path).name: d for d in ds.diagnostics if d.code == "PSL418"}
    assert set(notes) == {"knows_targets.tsv", "lived_obs.tsv"}
    assert notes["lived_obs.tsv"].message == "arity of LIVED taken from the first row: 2 arguments"


def test_many_errors_are_capped_per_file(tmp_path):
    rows = "".join(f"a{i}\tb\t{1 + i}\n" for i in range(35))
    f = write(tmp_path / "knows_obs.tsv", "x\ty\t1\n" + rows)
    err = load_error(tmp_path, model=model_of(KNOWS_MODEL))
    shown = [d for d in err.diagnostics if d.code == "PSL409"]
    assert len(shown) == 20 and [d.line for d in shown] == list(range(3, 23))
    (more,) = [d for d in err.diagnostics if d.code == "PSL422"]
    assert more.path == str(f) and more.message == "and 14 more errors in this file (the first 20 are shown)"
    assert err.diagnostics.index(more) == err.diagnostics.index(shown[-1]) + 1  # listed after them


# -- missing targets: the grounder's diagnostic ------------------------------------------------------
def test_missing_target_diagnostic():
    d = missing_target_diagnostic("istype", ["o2", "ped", "img0"], 7, "paper.psl",
                                  rule_text="0.372: DISTANCE(O1, O2, I) & ISTYPE(O2, 'ped', I) >> ISTYPE(O1, 'ped', I) ^2",
                                  targets_path="data/istype_targets.tsv", count=3)
    assert d.code == "PSL416" and d.name == "missing-target" and d.severity is Severity.ERROR
    assert (d.path, d.line) == ("paper.psl", 7)
    assert d.message == "open atom ISTYPE('o2', 'ped', 'img0') is needed by the rule on line 7 but is not a target"
    assert "data/istype_targets.tsv" in d.help and any("2 more open atoms" in n for n in d.notes)
    # with the rule's source, it points at the atom
    model = model_of("1: Knows(A, B) >> Friends(A, B) ^2")
    atom = model.rules[0].negative[0]
    d = missing_target_diagnostic("friends", ["a", "b"], 1, None, source=model.source, span=atom.span)
    assert d.location()[:2] == (1, 19) and "^" in render_full(d)


def test_check_targets_cover(tmp_path):
    cfg = write(tmp_path / "c.json", '{"predicates": {"Knows/2": {"observations": [["a", "b"]]},'
                                     ' "Friends/2": {"force-open": true}}}')
    ds = load_database(cfg)
    model = model_of("1.0: Knows(A, B) >> Friends(A, B) ^2\n")
    (d,) = check_targets_cover(model, ds.infer)
    assert d.code == "PSL416" and d.severity is Severity.WARNING and d.line == 1 and "FRIENDS" in d.message


# -- the codes ----------------------------------------------------------------------------------------
def test_data_codes_are_registered_and_documented():
    codes = [c for k, c in registry().items() if k.startswith("PSL4")]
    assert len(codes) >= 20
    assert lookup("PSL401").name == "invalid-config"
    assert lookup("missing-target").code == "PSL416"
    for c in codes:
        assert c.summary and c.what, c.code
        if c.severity is Severity.ERROR:
            assert c.why, c.code


# -- speed (printed, not asserted) ---------------------------------------------------------------------
def test_million_row_tsv_load_time(tmp_path):
    n = 1_000_000
    rng = np.random.default_rng(0)
    vals = rng.random(n)
    text = "".join(f"o{i % 20:02d}\tc{i % 7}\timg{i // 20:06d}\t{v:.4f}\n" for i, v in zip(range(n), vals))
    (tmp_path / "data").mkdir()
    write(tmp_path / "data" / "big_obs.tsv", text)
    cfg = write(tmp_path / "c.json", '{"predicates": {"Big/3": {"observations": ["data/big_obs.tsv"]}}}')
    t0 = time.perf_counter()
    ds = load_database(cfg)
    dt = time.perf_counter() - t0
    rows = ds.infer.predicate("BIG").observed
    print(f"\n1e6-row TSV: load_database {dt:.2f} s ({n / dt / 1e6:.2f} M rows/s)")
    assert len(rows) == n
    assert ds.infer.decode(rows.args[n - 1]) == ["o19", f"c{(n - 1) % 7}", "img049999"]
    assert abs(rows.values[n - 1] - round(vals[n - 1], 4)) < 1e-12
