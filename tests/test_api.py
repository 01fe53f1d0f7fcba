"""The library API: ``pslc.load``, ``pslc.lint``, ``pslc.lint_text``; values, never prints."""

from __future__ import annotations

from pathlib import Path

import pytest

import pslc
from pslc.api import lint_file, read_rule_file, resolve_schema
from pslc.diagnostics import Severity
from pslc.errors import ParseError
from pslc.model.schema import find_schema

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "rules" / "street" / "paper.psl"


def test_load_paper():
    model = pslc.load(PAPER)
    assert len(model.rules) == 20 and len(model.duplicates) == 1
    assert model.schema_origin.endswith("paper.schema.toml")
    istype = model.predicate("IsType")
    assert istype.open and istype.arity == 3 and "tr_sign" in istype.domains[1]
    assert model.predicate("DISTANCE").closed
    dup = model.duplicates[0]
    assert model.rules[dup.kept].weight == pytest.approx(0.542) and dup.weight == pytest.approx(0.841)


def test_load_with_explicit_schema(tmp_path):
    rules = tmp_path / "r.psl"
    rules.write_text("1: Knows(A, B) >> Knows(B, A)\n")
    (tmp_path / "decl.toml").write_text('[predicates.KNOWS]\nargs = ["a", "b"]\nopen = true\n')
    assert pslc.load(rules).predicate("knows").closed is None  # inferred
    assert pslc.load(rules, schema=tmp_path / "decl.toml").predicate("knows").open
    with pytest.raises(ParseError) as info:
        pslc.load(rules, schema=tmp_path / "missing.toml")
    assert info.value.diagnostics[0].severity is Severity.ERROR


@pytest.mark.parametrize("content,code", [
    (None, "PSL280"), ("dir", "PSL280"), (b"\x00\x01\x02", "PSL281"), (b"1: A('\xe9') >> B(X)", "PSL281"),
    ("", "PSL009"), ("// only a comment\n", "PSL009"), ("1: A('x) >> B(X)", "PSL005"),
    ("1: A(X) >> B(X) /* open", "PSL006"),
])
def test_load_bad_input(tmp_path, content, code):
    path = tmp_path / "bad.psl"
    if content == "dir":
        path.mkdir()
    elif isinstance(content, bytes):
        path.write_bytes(content)
    elif content is not None:
        path.write_text(content)
    with pytest.raises(ParseError) as info:
        pslc.load(path)
    assert code in [d.code for d in info.value.diagnostics]
    assert next(d.code for d in pslc.lint(path) if d.severity is Severity.ERROR) == code


def test_load_collects_all_errors(tmp_path):
    path = tmp_path / "many.psl"
    path.write_text("1: A(X) >> B(X, Y)\n1: A(X) >>\n1: C(X) & >> D(X)\n1: A(X, Y) >> B(X)\n")
    with pytest.raises(ParseError) as info:
        pslc.load(path)
    lines = sorted(d.location()[0] for d in info.value.diagnostics if d.severity is Severity.ERROR)
    assert lines == [1, 2, 3, 4]


def test_lint_text():
    diags = pslc.lint_text("1: Lived(P, L) & Lived(Q, L2) >> Knows(P, Q)")
    assert [d.code for d in diags] == ["PSL120", "PSL201", "PSL201"]
    assert diags[0].severity is Severity.INFO and diags[0].file == "<string>"
    assert pslc.lint_text("1: A(X) >> B(X)", path="x.psl")[0].file == "x.psl"


def test_lint_text_with_schema_object():
    from pslc.model.schema import load_schema_file

    schema = load_schema_file(ROOT / "rules" / "street" / "paper.schema.toml")
    diags = pslc.lint_text("1: ISTYPE(O, 'pedestrian', I) >> ~ISTYPE(O, 'tr_sign', I)", schema=schema)
    assert {d.code for d in diags} >= {"PSL209", "PSL207"}
    assert "PSL120" not in {d.code for d in diags}


def test_lint_many_paths(tmp_path):
    a, b = tmp_path / "a.psl", tmp_path / "b.psl"
    a.write_text("1: A(X) >> B(X)\n")
    diags = pslc.lint([a, b])
    assert [(Path(d.file).name, d.code) for d in diags] == [("a.psl", "PSL120"), ("b.psl", "PSL280")]
    assert pslc.lint(str(a)) == lint_file(a)


def test_read_rule_file_normalises(tmp_path):
    path = tmp_path / "crlf.psl"
    path.write_bytes("\ufeff1: A(X) >> B(X)\r\n".encode("utf-8"))
    source, diags = read_rule_file(path)
    assert not diags and source.text == "1: A(X) >> B(X)\n"


def test_schema_lookup(tmp_path):
    rules = tmp_path / "variant.psl"
    rules.write_text("1: A(X) >> B(X)\n")
    assert find_schema(rules) is None
    (tmp_path / "base.schema.toml").write_text("")
    assert find_schema(rules) == tmp_path / "base.schema.toml"
    (tmp_path / "schema.toml").write_text("")
    assert find_schema(rules) == tmp_path / "schema.toml"
    (tmp_path / "variant.schema.toml").write_text("")
    assert find_schema(rules) == tmp_path / "variant.schema.toml"
    (tmp_path / "schema.toml").unlink()
    (tmp_path / "variant.schema.toml").unlink()
    (tmp_path / "other.schema.toml").write_text("")
    assert find_schema(rules) is None  # two candidates: no guess


def test_resolve_schema_errors(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[predicates.X]\narity = 0\n")
    schema, diags = resolve_schema(bad, None)
    assert schema is None and diags and diags[0].severity is Severity.ERROR


def test_library_does_not_print(tmp_path, capsys):
    pslc.lint(tmp_path / "missing.psl")
    pslc.lint_text("1: A(X) >>")
    with pytest.raises(ParseError):
        pslc.load(tmp_path / "missing.psl")
    assert capsys.readouterr() == ("", "")
