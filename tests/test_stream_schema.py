"""The schema's `partition_by`: the argument that partitions the rules, for `pslc infer --stream`."""

import json
import shutil
from pathlib import Path

import pytest

from pslc.cli import main
from pslc.data.synthetic import generate_paper_data
from pslc.errors import ConfigError
from pslc.front import load, model_from_text
from pslc.model.schema import PredicateDecl, Schema, load_schema_file
from pslc.stream.partition import by_argument

ROOT = Path(__file__).resolve().parents[1]
STREET = ROOT / "rules" / "street"


def _rules(tmp_path: Path, partition_line: str) -> Path:
    shutil.copy(STREET / "paper.psl", tmp_path / "paper.psl")
    text = (STREET / "paper.schema.toml").read_text()
    (tmp_path / "paper.schema.toml").write_text(f"# partitioning\n{partition_line}\n\n{text}")
    return tmp_path / "paper.psl"


def test_the_schema_names_the_partition_argument(tmp_path):
    model = load(_rules(tmp_path, 'partition_by = "image"'))
    assert model.partition_by == "image"
    part, diag = by_argument(model, model.partition_by)
    assert diag is None
    assert part.variable == "I" and set(part.positions.values()) == {2}
    assert set(part.positions) == {"ISTYPE", "DISTANCE", "HASCOLOR", "INTERSECTIONUNDER", "INTERSECTIONBEHIND"}


@pytest.mark.parametrize("line, message", [
    ('partition_by = "frame"', 'no declared predicate has an argument of that name'),
    ("partition_by = 3", "must be the name of a predicate argument"),
    ('partition_by = ""', "must be the name of a predicate argument"),
])
def test_a_bad_partition_by_is_an_error_at_its_line(tmp_path, line, message):
    path = tmp_path / "s.schema.toml"
    path.write_text(f'# a comment\n\n{line}\n[predicates.T]\nargs = ["a", "image"]\n')
    with pytest.raises(ConfigError) as e:
        load_schema_file(path)
    d = e.value.diagnostics[0]
    assert d.code == "PSL401" and message in d.message and d.line == 3 and d.path == str(path)


def test_partition_by_in_a_json_schema(tmp_path):
    path = tmp_path / "s.json"
    path.write_text('{"partition_by": "img",\n "predicates": {"T": {"args": ["a", "img"]}}}\n')
    assert load_schema_file(path).partition_by == "img"


def _schema(**args) -> Schema:
    return Schema(predicates={k: PredicateDecl(name=k, args=v) for k, v in args.items()}, partition_by="g")


@pytest.mark.parametrize("text, message, at", [
    ("1: Link(A, B, G) & T(B, G) >> T(A, G) ^2\n1: T(A, 'g1') >> Link(A, A, 'g1') ^2\n",
     "`g` of T is a constant here", (2, 4)),
    ("1: Link(A, B, G) & T(B, H) >> T(A, G) ^2\n", "two different variables at `g` (G and H)", (1, 20)),
    ("1: Link(A, B, G) & U(B) >> T(A, G) ^2\n", "U has no argument `g`", (1, 20)),
    ("1: Link(A, B, G) >> T(A, G) ^2\n1.0 * T(A, +G) = 1.0 .\n", "`g` of T is a summed variable", (2, 7)),
])
def test_a_rule_that_breaks_the_partitioning_is_pointed_at(text, message, at):
    decls = _schema(LINK=["a", "b", "g"], T=["a", "g"], U=["a"])
    model = model_from_text(text, "r.psl", schema=decls)
    assert model.partition_by == "g"
    part, diag = by_argument(model, "g")
    assert part is None and diag.code == "PSL462" and message in diag.message
    assert diag.source is model.source and model.source.line_col(diag.span.start) == at


def test_a_fitting_schema_partitions_a_model_detection_would_read_otherwise():
    # detection takes the first position that fits (A); the schema says G
    model = model_from_text("1: Link(A, G) >> T(A, G) ^2\n", "r.psl", schema=_schema(LINK=["a", "g"], T=["a", "g"]))
    part, diag = by_argument(model, "g")
    assert diag is None and part.positions == {"LINK": 1, "T": 1} and part.variable == "G"


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    return generate_paper_data(tmp_path_factory.mktemp("d") / "8x5", 8, 5, seed=1)


def test_infer_stream_uses_the_schemas_partition_by(data, tmp_path):
    rules = _rules(tmp_path, 'partition_by = "image"')
    out = tmp_path / "out"
    assert main(["infer", str(rules), "--data", str(data), "-o", str(out), "-q", "--stream", "--batch-mb", "0.01"]) == 0
    doc = json.loads((out / "summary.json").read_text())
    assert doc["stream"]["partitioned_by"] == "I" and doc["stream"]["partitions"] == 8


def test_infer_stream_refuses_a_schema_partition_that_does_not_fit(data, tmp_path, capsys):
    rules = _rules(tmp_path, 'partition_by = "object"')  # DISTANCE has object1/object2
    assert main(["infer", str(rules), "--data", str(data), "-o", str(tmp_path / "o"), "-q", "--stream"]) == 1
    err = capsys.readouterr().err
    assert "PSL462" in err and "DISTANCE has no argument `object`" in err
    assert "paper.psl:13:20" in err  # the first DISTANCE atom, in the paper's sixth rule
    assert not (tmp_path / "o").exists() or not any((tmp_path / "o").iterdir())
    # the command line's --partition-by still wins over the schema
    assert main(["infer", str(rules), "--data", str(data), "-o", str(tmp_path / "o2"), "-q", "--stream",
                 "--partition-by", "I"]) == 0
