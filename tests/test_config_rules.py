"""Rule files that are PSL 2.4 runtime configs (issue 12 §7): `pslc lint CONFIG` checks the
inline rules with the config's declarations and positions in the config; `pslc fmt CONFIG`
formats the rule strings in place and keeps every other byte."""

import json

import pytest

from pslc.cli import main
from pslc.lint.config_rules import config_rules, lint_config

CITESEER = """{
    # as linqs/psl-examples writes them: comments of both kinds, trailing commas
    "options": {
        "runtime.log.level": "INFO",  // a comment
    },
    "rules": [
        "1.0: HasCat(A, C) & Link(A, B) & (A != B) >> HasCat(B, C) ^2",
        "1.0:  Link(A, B) >> Hascat(B, C)  ^2",
        "1.0: HasCat(A, C) & Lnk(A, B) >> HasCat(B, C) ^2",
        "HasCat(A, +C) = 1 .   {C: HasCat(A, C)}",
        "HasCat(A, +C) = 1 .",
    ],
    "predicates": {
        "Link/2": {"observations": ["../data/link_obs.txt"]},
        "HasCat/2": {
            "observations": ["../data/hascat_obs.txt"],
            "targets": ["../data/hascat_targets.txt"],
        },
    },
}
"""

YAML = """# the same in YAML
rules:
  - "1.0: HasCat(A, C) & Link(A, B) >> HasCat(B, C) ^2"
  - '1.0: Link(A, B) >> Hascat(B, C) ^2'
  - 1.0:HasCat(A, C)&&Lnk(A, B) >> HasCat(B, C)
predicates:
  Link/2:
    observations: [../data/link_obs.txt]
  HasCat/2:
    targets: [../data/hascat_targets.txt]
"""


def _where(text: str, needle: str, nth: int = 0) -> tuple[int, int]:
    """1-based (line, column) of the nth occurrence of needle."""
    pos = -1
    for _ in range(nth + 1):
        pos = text.index(needle, pos + 1)
    line = text.count("\n", 0, pos) + 1
    return line, pos - (text.rfind("\n", 0, pos) + 1) + 1


def test_lint_json_config_positions_and_declarations(tmp_path):
    cfg = tmp_path / "citeseer.json"
    cfg.write_text(CITESEER)  # the data files do not exist: they are not needed
    diags = lint_config(str(cfg))
    errors = sorted(((d.code,) + d.location()[:2]) for d in diags if d.severity.value == "error")
    assert errors == sorted([
        ("PSL103",) + _where(CITESEER, "C)  ^2"),  # C only in the head
        ("PSL101",) + _where(CITESEER, "Lnk"),  # undeclared in the config
        ("PSL113",) + _where(CITESEER, "HasCat(A, C)}"),  # HasCat is open (it has targets)
    ])
    assert all(d.source is not None and d.source.text == CITESEER for d in diags if d.span is not None)
    assert not [d for d in diags if d.code == "PSL120"]  # the config declares the predicates


def test_lint_yaml_config(tmp_path):
    cfg = tmp_path / "model.yaml"
    cfg.write_text(YAML)
    errors = sorted((d.code,) + d.location()[:2] for d in lint_config(str(cfg)) if d.severity.value == "error")
    assert errors == sorted([("PSL103",) + _where(YAML, "C) ^2'"), ("PSL101",) + _where(YAML, "Lnk")])


def test_lint_config_whose_rules_name_a_file(tmp_path, capsys):
    (tmp_path / "model.psl").write_text("1: Link(A, B) >> Knows(A, B)\n")
    cfg = tmp_path / "run.json"
    cfg.write_text(json.dumps({"rules": "model.psl", "predicates": {"Link/2": {"observations": ["x.tsv"]}}}))
    assert main(["lint", str(cfg), "--format", "concise"]) == 1
    out = capsys.readouterr().out
    assert "model.psl:1:" in out and "PSL101" in out  # Knows: not declared in the config


def test_escaped_strings_still_lint(tmp_path):
    cfg = tmp_path / "c.json"
    cfg.write_text('{"rules": ["1: Link(A, \\"b\\") >> Link(B, A)"], "predicates": {"Link/2": {}}}')
    diags = lint_config(str(cfg))
    assert [d.code for d in diags if d.severity.value == "error"] == ["PSL103"]  # B


def test_locating_rule_strings():
    found = config_rules(CITESEER, "c.json")
    assert len(found.strings) == 5
    for r in found.strings:
        assert CITESEER[r.start:r.end] == r.value and CITESEER[r.start - 1] == r.quote == '"'
    assert config_rules('{"options": {"rules": 1}}', "c.json").strings is None  # only the top level


def test_cli_lint_config_exit_code(tmp_path, capsys):
    cfg = tmp_path / "citeseer.json"
    cfg.write_text(CITESEER)
    assert main(["lint", str(cfg)]) == 1
    cap = capsys.readouterr()
    assert f"citeseer.json:{_where(CITESEER, 'Lnk')[0]}:" in cap.out and "3 errors" in cap.err
    good = tmp_path / "good.json"
    good.write_text('{"rules": ["1: Link(A, B) >> Link(B, A) ^2",], "predicates": {"Link/2": {},},}')
    assert main(["lint", str(good)]) == 0


@pytest.mark.parametrize("name, text", [("c.json", CITESEER), ("m.yaml", YAML)])
def test_fmt_formats_rule_strings_in_place(tmp_path, name, text, capsys):
    text = text.replace("Lnk", "Link").replace("Hascat(B, C)", "HasCat(B, A)")
    f = tmp_path / name
    f.write_text(text)
    assert main(["fmt", "--check", str(f)]) == 1 and f.read_text() == text  # --check writes nothing
    assert main(["fmt", str(f)]) == 0
    after = f.read_text()
    assert after != text
    assert "1.0: Link(A, B) >> HasCat(B, A) ^2" in after
    assert "1.0: HasCat(A, C) & Link(A, B) >> HasCat(B, C)" in after
    assert after.splitlines()[0] == text.splitlines()[0]  # comments and layout kept
    assert len(after.splitlines()) == len(text.splitlines())
    assert main(["fmt", "--check", str(f)]) == 0  # idempotent
    assert main(["lint", str(f)]) == (1 if name == "c.json" else 0)  # c.json: PSL113 is left


def test_fmt_refuses_a_config_with_a_broken_rule_or_without_inline_rules(tmp_path, capsys):
    bad = tmp_path / "bad.json"
    bad.write_text('{"rules": ["1: A(X) >> ", "B(X) >> C(X) ."]}')
    assert main(["fmt", str(bad)]) == 1
    assert bad.read_text() == '{"rules": ["1: A(X) >> ", "B(X) >> C(X) ."]}'
    assert "bad.json:1:" in capsys.readouterr().err
    ref = tmp_path / "ref.json"
    ref.write_text('{"rules": "model.psl"}')
    assert main(["fmt", str(ref)]) == 1
    assert "formats .psl files and the inline rule strings" in capsys.readouterr().err


def test_each_rule_string_is_a_rule_of_its_own(tmp_path):
    # read together, these two strings would make one valid rule; the reference loads each alone
    cfg = tmp_path / "c.json"
    cfg.write_text('{"rules": ["1: Link(A, B) >>", "Link(B, A) ^2", "1: Link(A, B) >> Link(B, A)"],\n'
                   ' "predicates": {"Link/2": {}}}')
    diags = lint_config(str(cfg))
    errors = [d for d in diags if d.severity.value == "error"]
    assert errors and {d.location()[0] for d in errors} == {1}
    assert min(d.span.start for d in errors) < cfg.read_text().index('"Link(B, A) ^2"')


def test_clean_rule_strings_are_parsed_in_one_pass(tmp_path, monkeypatch):
    """Linear in the file: one parse for all strings (each alone was quadratic: ~20 s for 2,000)."""
    import pslc.syntax.parse as parse_mod

    calls = []
    real = parse_mod.parse_source
    monkeypatch.setattr(parse_mod, "parse_source", lambda src: calls.append(src) or real(src))
    rules = [f"1.0: Link(A, B) & HasCat(A, 'c{i}') >> HasCat(B, 'c{i}') ^2" for i in range(300)]
    rules[7] = "1.0: Link(A, B) & Lnk(A, B) >> HasCat(B, 'x') ^2"  # a resolution error: no reparse
    rules[9] = "1.0: Link(A, B) & >> HasCat(B, 'x') ^2"  # a syntax error: this string alone again
    cfg = tmp_path / "big.json"
    cfg.write_text(json.dumps({"rules": rules, "predicates": {"Link/2": {}, "HasCat/2": {"targets": ["x"]}}},
                              indent=2))
    diags = lint_config(str(cfg))
    errors = {(d.code, d.location()[0]) for d in diags if d.severity.value == "error"}
    text = cfg.read_text()
    assert ("PSL101", text[:text.index("Lnk")].count("\n") + 1) in errors
    assert any(code.startswith("PSL0") and line == text[:text.index("& >>")].count("\n") + 1
               for code, line in errors)
    assert len(calls) == 2


@pytest.mark.parametrize("rule, what", [
    ("1: Link(A, B) >> Link(B, A) 1: ~Link(A, B)", "holds 2 rules"),
    ("HasCat(A, +C) = 1 . {C: Link(A, C) | Link(C, A)}", "splits into 2 rules"),
])
def test_a_rule_string_holds_one_rule(tmp_path, rule, what):
    # the reference: RuntimeException "Failed to parse rule", "Expected 1 rule, found 2."
    cfg = tmp_path / "c.json"
    cfg.write_text(json.dumps({"rules": ["1: Link(A, B) >> HasCat(A, B)", rule],
                               "predicates": {"Link/2": {}, "HasCat/2": {"targets": ["t"]}}}))
    errors = [d for d in lint_config(str(cfg)) if d.severity.value == "error"]
    assert [d.code for d in errors] == ["PSL401"] and what in errors[0].message
    text = cfg.read_text()
    assert text[errors[0].span.start:errors[0].span.end] == json.loads(text)["rules"][1]


def test_infer_on_a_config_points_into_it(tmp_path, capsys):
    """`pslc infer CONFIG.json` reads the inline rules as lint does: positions in the config."""
    (tmp_path / "b_targets.tsv").write_text("a\nb\n")
    (tmp_path / "single_obs.tsv").write_text("a\t1\nb\t0.5\n")
    text = ('{"rules": ["1: Single(X) >> B(X)",\n'
            '           "0 * B(X) = 1 ."],  # can never hold\n'
            ' "predicates": {"Single/1": {"observations": ["single_obs.tsv"]},\n'
            '                "B/1": {"targets": ["b_targets.tsv"]}}}\n')
    (tmp_path / "run.json").write_text(text)
    assert main(["infer", str(tmp_path / "run.json"), "-o", str(tmp_path / "out"), "-q"]) == 1
    cap = capsys.readouterr()
    assert "PSL308" in cap.out + cap.err and "run.json:2:13" in cap.out + cap.err
    good = text.replace('"0 * B(X) = 1 ."', '"1: ~B(X)"')
    (tmp_path / "run.json").write_text(good)
    assert main(["infer", str(tmp_path / "run.json"), "-o", str(tmp_path / "out"), "-q"]) == 0


def test_config_rules_go_through_the_one_front_end(tmp_path, monkeypatch):
    """lint and the commands that run a config's inline rules call pslc.front.front_end
    (issue 14), with the config's declarations and the rules parsed in place."""
    import pslc.front
    from pslc.lint.config_rules import config_model

    calls = []
    real = pslc.front.front_end

    def spy(source, **kw):
        fe = real(source, **kw)
        calls.append((source.name, kw.get("parse") is not None, fe.declarations is not None))
        return fe

    monkeypatch.setattr(pslc.front, "front_end", spy)
    path = tmp_path / "citeseer.json"
    path.write_text(CITESEER)
    codes = [d.code for d in lint_config(str(path))]
    model, diags = config_model(str(path))
    assert calls == [(str(path), True, True)] * 2
    assert sorted(codes) == sorted(d.code for d in diags) == ["PSL101", "PSL103", "PSL113"]
    assert model is not None and len(model.rules) == 2  # the rules without an error
