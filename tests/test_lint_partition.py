"""`pslc lint` checks the schema's `partition_by`: a rule that breaks it is PSL214 (a warning),
at the atom and with the words `pslc infer --stream` refuses it with (PSL462); a bad value is
PSL401 at the key's line. Through the command line."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from pslc.cli import main
from pslc.front import model_from_text
from pslc.model.schema import PredicateDecl, Schema
from pslc.stream.partition import by_argument

ROOT = Path(__file__).resolve().parents[1]
STREET = ROOT / "rules" / "street"

SCHEMA = ('partition_by = "g"\n\n[predicates.LINK]\nargs = ["a", "b", "g"]\nopen = false\n\n'
          '[predicates.T]\nargs = ["a", "g"]\nopen = true\n\n[predicates.U]\nargs = ["a"]\nopen = false\n')

# the cases of tests/test_stream_schema.py, and more
CASES = [
    "1: Link(A, B, G) & T(B, G) >> T(A, G) ^2\n1: T(A, 'g1') >> Link(A, A, 'g1') ^2\n",
    "1: Link(A, B, G) & T(B, H) & Link(B, A, H) >> T(A, G) ^2\n",
    "1: Link(A, B, G) & U(B) >> T(A, G) ^2\n",
    "1: Link(A, B, G) >> T(A, G) ^2\n1.0 * T(A, +G) = 1.0 .\n",
    "1: Link(A, B, G) >> T(A, G) ^2\n1.0 * T(A, +B) = 1.0 . {B: Link(A, B, 'x')}\n",
    "1: Link(A, B, G) & ~U(A) >> T(A, G) ^2\n",
    "1: Link(A, B, G) & Link(B, A, H) >> T(A, G) | T(B, H) ^2\n",
    "1.0 * T(A, G) + 2.0 * T(B, H) <= 1.0 .\n",
]


def _lint(tmp_path: Path, rules: str, schema: str = SCHEMA, *extra: str, name: str = "r.schema.toml"):
    (tmp_path / "r.psl").write_text(rules, encoding="utf-8")
    (tmp_path / name).write_text(schema, encoding="utf-8")
    args = ["lint", str(tmp_path / "r.psl"), "--format", "json", *extra]
    if name != "r.schema.toml":
        args += ["--schema", str(tmp_path / name)]
    return args


def _run(args, capsys) -> tuple[int, list[dict]]:
    rc = main(args)
    out = capsys.readouterr().out
    return rc, json.loads(out)


def _stream_diag(rules: str):
    decls = Schema(predicates={k: PredicateDecl(name=k, args=v) for k, v in
                               {"LINK": ["a", "b", "g"], "T": ["a", "g"], "U": ["a"]}.items()}, partition_by="g")
    model = model_from_text(rules, "r.psl", schema=decls)
    return model, by_argument(model, "g")[1]


@pytest.mark.parametrize("rules", CASES)
def test_lint_reports_the_atom_infer_stream_reports(tmp_path, capsys, rules):
    rc, diags = _run(_lint(tmp_path, rules), capsys)
    found = [d for d in diags if d["code"] == "PSL214"]
    model, first = _stream_diag(rules)
    assert first is not None and first.code == "PSL462"
    # the first one lint reports is the one infer --stream refuses with: the same atom, the same words
    d = found[0]
    assert (d["line"], d["column"]) == model.source.line_col(first.span.start)
    assert d["message"].split("partition_by): ", 1)[1] == first.message.split("partition_by): ", 1)[1]
    assert d["severity"] == "warning" and "PSL462" in d["help"]
    assert rc == 0  # a warning: `pslc infer` without --stream solves these rules
    assert _run(_lint(tmp_path, rules) + ["--strict"], capsys)[0] == 1


def test_lint_reports_every_rule_that_breaks_it(tmp_path, capsys):
    rules = ("1: Link(A, B, G) & T(B, G) >> T(A, G) ^2\n"       # fine
             "1: T(A, 'g1') >> Link(A, A, 'g1') ^2\n"            # a constant
             "1: Link(A, B, G) & U(B) >> T(A, G) ^2\n"           # U has no g
             "1: Link(A, B, G) & T(B, H) & Link(B, A, H) >> T(A, G) ^2\n")  # two variables
    _, diags = _run(_lint(tmp_path, rules), capsys)
    assert [(d["line"], d["column"]) for d in diags if d["code"] == "PSL214"] == [(2, 4), (3, 20), (4, 20)]
    # selection and noqa apply to it as to every warning
    _, diags = _run(_lint(tmp_path, rules, SCHEMA, "--ignore", "PSL214"), capsys)
    assert not [d for d in diags if d["code"] == "PSL214"]
    _, diags = _run(_lint(tmp_path, rules.replace("'g1') ^2\n", "'g1') ^2  # noqa: PSL214\n")), capsys)
    assert [d["line"] for d in diags if d["code"] == "PSL214"] == [3, 4]


def test_a_partitioned_model_and_one_without_partition_by_are_clean(tmp_path, capsys):
    rules = "1: Link(A, B, G) & T(B, G) >> T(A, G) ^2\n1.0 * T(+A, G) <= 1.0 .\n"
    rc, diags = _run(_lint(tmp_path, rules), capsys)
    assert rc == 0 and not [d for d in diags if d["code"] == "PSL214"]
    # without partition_by nothing is claimed
    rc, diags = _run(_lint(tmp_path, CASES[0], SCHEMA.replace('partition_by = "g"\n', "")), capsys)
    assert rc == 0 and not [d for d in diags if d["code"] == "PSL214"]


def _paper(tmp_path: Path, line: str) -> Path:
    shutil.copy(STREET / "paper.psl", tmp_path / "paper.psl")
    text = (STREET / "paper.schema.toml").read_text()
    (tmp_path / "paper.schema.toml").write_text(f"# partitioning\n{line}\n\n{text}")
    return tmp_path / "paper.psl"


def test_paper_rules_partitioned_by_image_and_not_by_object(tmp_path, capsys):
    rules = _paper(tmp_path, 'partition_by = "image"')
    rc, diags = _run(["lint", str(rules), "--format", "json"], capsys)
    assert rc == 0 and not [d for d in diags if d["code"] == "PSL214"]
    _paper(tmp_path, 'partition_by = "object"')  # DISTANCE has object1/object2
    rc, diags = _run(["lint", str(rules), "--format", "json"], capsys)
    found = [d for d in diags if d["code"] == "PSL214"]
    # the first is where infer --stream points (tests/test_stream_schema.py: paper.psl:13:20)
    assert (found[0]["line"], found[0]["column"]) == (13, 20)
    assert "DISTANCE has no argument `object`" in found[0]["message"]
    assert len(found) == len({d["line"] for d in found})  # one per rule


def test_infer_stream_and_lint_agree_through_the_command_line(tmp_path, capsys):
    rules = CASES[2]
    (tmp_path / "data").mkdir()
    (tmp_path / "data" / "link_obs.tsv").write_text("a\tb\tg1\t1\n")
    (tmp_path / "data" / "t_targets.tsv").write_text("a\tg1\nb\tg1\n")
    _, diags = _run(_lint(tmp_path, rules), capsys)
    d = next(d for d in diags if d["code"] == "PSL214")
    rc = main(["infer", str(tmp_path / "r.psl"), "--data", str(tmp_path / "data"), "-o", str(tmp_path / "o"), "-q",
               "--stream"])
    err = capsys.readouterr().err
    assert rc == 1 and "PSL462" in err and f"r.psl:{d['line']}:{d['column']}" in err


@pytest.mark.parametrize("value, message", [
    ('"frame"', "no declared predicate has an argument of that name"),
    ("3", "must be the name of a predicate argument"),
    ('""', "must be the name of a predicate argument"),
    ('["g"]', "must be the name of a predicate argument"),
    ("{ g = 1 }", "must be the name of a predicate argument"),
])
@pytest.mark.parametrize("fmt", ["toml", "json", "yaml"])
def test_a_bad_partition_by_is_psl401_at_its_line(tmp_path, capsys, value, message, fmt):
    if fmt == "toml":
        schema, name, line = f"# partitioning\n\npartition_by = {value}\n{SCHEMA.split(chr(10), 2)[2]}", \
            "s.schema.toml", 3
    else:
        v = {"{ g = 1 }": '{"g": 1}'}.get(value, value)
        if fmt == "json":
            schema, name, line = ('{\n  "predicates": {"T": {"args": ["a", "g"], "open": true}},\n'
                                  f'  "partition_by": {v}\n}}\n'), "s.json", 3
        else:
            schema, name, line = f"predicates:\n  T: {{args: [a, g], open: true}}\npartition_by: {v}\n", "s.yaml", 3
    rc, diags = _run(_lint(tmp_path, "1: T(A, G) >> T(A, G) ^2\n", schema, name=name), capsys)
    bad = [d for d in diags if d["code"] == "PSL401"]
    assert rc == 1 and len(bad) == 1
    assert message in bad[0]["message"] and bad[0]["line"] == line and bad[0]["file"].endswith(name)
