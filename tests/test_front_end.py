"""One front end: declarations from any source drive the same checks in every command.

Each kind of declaration source (a PSL 2.4 runtime config in JSON or YAML, a PSL 2.3
``.data`` file, ``--schema FILE``, the schema beside the rules) is given to every
command that reads rules; each must stop with the same positioned diagnostics.
"""

import json
import re
from pathlib import Path

import pytest

import pslc
from pslc.api import front_end, load
from pslc.cli import main
from pslc.errors import ParseError
from pslc.front import data_declarations
from pslc.pipeline import load_inputs
from pslc.source import SourceFile

CASES = {
    # an undeclared predicate: the reference stops with "Undefined predicate Q"
    "undeclared": ("1: Q(X) >> B(X)\n1: A(X) >> B(X)\n", {("PSL101", 1, 4)}),
    # an open predicate inside a filter
    "open-filter": ("B(+X) <= 1 . {X: B(X)}\n1: A(X) >> B(X)\n", {("PSL113", 1, 18)}),
    "open-filter-negated": ("1: A(X) >> B(X)\nB(+X) <= 1 . {X: ~B(X)}\n", {("PSL113", 2, 19)}),
}

SOURCES = ("json", "yaml", "data", "schema-option", "schema-beside")
COMMANDS = ("lint", "infer", "learn", "audit", "explain", "compile")


def _write_sources(root: Path) -> None:
    tsv = root / "tsv"
    tsv.mkdir()
    (tsv / "a_obs.tsv").write_text("a\t1\nb\t0\n")
    (tsv / "b_targets.tsv").write_text("a\nb\n")
    (tsv / "b_truth.tsv").write_text("a\t1\nb\t0\n")
    preds = {"A/1": {"observations": ["tsv/a_obs.tsv"]},
             "B/1": {"targets": ["tsv/b_targets.tsv"], "truth": ["tsv/b_truth.tsv"]}}
    (root / "config.json").write_text(json.dumps({"predicates": preds}))
    (root / "config.yaml").write_text(
        "predicates:\n  A/1:\n    observations: [tsv/a_obs.tsv]\n"
        "  B/1:\n    targets: [tsv/b_targets.tsv]\n    truth: [tsv/b_truth.tsv]\n")
    (root / "knows.data").write_text(
        "predicates:\n  A/1: closed\n  B/1: open\nobservations:\n  A: tsv/a_obs.tsv\n"
        "targets:\n  B: tsv/b_targets.tsv\ntruth:\n  B: tsv/b_truth.tsv\n")
    schema = "[predicates.A]\narity = 1\nopen = false\n\n[predicates.B]\narity = 1\nopen = true\n"
    (root / "decls.toml").write_text(schema)


@pytest.fixture(scope="module")
def root(tmp_path_factory):
    r = tmp_path_factory.mktemp("front")
    _write_sources(r)
    for name, (text, _) in CASES.items():
        (r / f"{name}.psl").write_text(text)
        beside = r / "beside" / name
        beside.mkdir(parents=True)
        (beside / "rules.psl").write_text(text)
        (beside / "rules.schema.toml").write_text((r / "decls.toml").read_text())
    return r


def _rules_and_options(root: Path, case: str, source: str, command: str) -> tuple[str, list[str]]:
    """The rule file and the declaration/data options for one cell of the matrix."""
    rules = str(root / f"{case}.psl")
    data_file = {"json": "config.json", "yaml": "config.yaml", "data": "knows.data"}.get(source)
    if source == "schema-beside":
        rules = str(root / "beside" / case / "rules.psl")
        return rules, ([] if command == "lint" else ["--data", str(root / "tsv")])
    if source == "schema-option":
        opts = ["--schema", str(root / "decls.toml")]
        return rules, opts + ([] if command == "lint" else ["--data", str(root / "tsv")])
    # lint takes the data's declarations through --schema; the others read them from --data
    return rules, (["--schema" if command == "lint" else "--data", str(root / data_file)])


def _run(command: str, rules: str, opts: list[str], out: Path) -> list[str]:
    extra = {"lint": [], "audit": ["--no-solve"], "infer": ["-o", str(out / "infer"), "-q"],
             "learn": ["-o", str(out / "learned.psl"), "-q"], "explain": ["--atom", "B('a')"],
             "compile": ["-o", str(out / "c.npz"), "-q"]}[command]
    return [command, rules, *opts, *extra]


_FULL = re.compile(r"^error\[(PSL\d{3})\][^\n]*\n\s*--> [^\n]*?:(\d+):(\d+)", re.M)
_CONCISE = re.compile(r"^\S*?:(\d+):(\d+): (PSL\d{3}) ", re.M)


def _errors(text: str) -> set[tuple[str, int, int]]:
    found = {(c, int(a), int(b)) for c, a, b in _FULL.findall(text)}
    found |= {(c, int(a), int(b)) for a, b, c in _CONCISE.findall(text)
              if c.startswith("PSL1") or c.startswith("PSL0")}
    return found


@pytest.mark.parametrize("source", SOURCES)
@pytest.mark.parametrize("case", sorted(CASES))
@pytest.mark.parametrize("command", COMMANDS)
def test_every_command_runs_the_front_end_checks(root, tmp_path, capsys, command, case, source):
    rules, opts = _rules_and_options(root, case, source, command)
    argv = _run(command, rules, opts, tmp_path)
    code = main(argv)
    cap = capsys.readouterr()
    found = _errors(cap.out + cap.err)
    assert code == 1, (argv, cap.out, cap.err)
    assert found == CASES[case][1], (argv, cap.out, cap.err)
    assert not (tmp_path / "infer").exists() and not (tmp_path / "learned.psl").exists()


@pytest.mark.parametrize("source", ("json", "yaml", "data"))
def test_a_clean_model_still_solves_with_the_data_declarations(root, tmp_path, source):
    rules = tmp_path / "ok.psl"
    rules.write_text("1: A(X) >> B(X) ^2\n0.1: ~B(X) ^2\n")
    data = root / {"json": "config.json", "yaml": "config.yaml", "data": "knows.data"}[source]
    assert main(["infer", str(rules), "--data", str(data), "-o", str(tmp_path / "o"), "-q"]) == 0
    inputs = load_inputs(str(rules), str(data))
    assert inputs.model.predicate("B").closed is False and inputs.model.predicate("A").closed is True


def test_rules_inside_a_config_are_checked_with_its_declarations(root, tmp_path, capsys):
    cfg = json.loads((root / "config.json").read_text())
    cfg["predicates"] = {k: {p: [str(root / f) for f in fs] for p, fs in v.items()}
                         for k, v in cfg["predicates"].items()}
    cfg["rules"] = ["1: A(X) >> B(X)", "1: Q(X) >> B(X)"]
    path = tmp_path / "with-rules.json"
    path.write_text(json.dumps(cfg))
    assert main(["infer", str(path), "-o", str(tmp_path / "o"), "-q"]) == 1
    err = capsys.readouterr().err
    assert "PSL101" in err and "undeclared predicate `Q`" in err


def test_the_library_calls_take_the_data_declarations(root):
    with pytest.raises(ParseError) as e:
        load(root / "undeclared.psl", data=root / "config.json")
    assert [d.code for d in e.value.diagnostics if d.severity.value == "error"] == ["PSL101"]
    with pytest.raises(ParseError):
        load_inputs(str(root / "open-filter.psl"), str(root / "knows.data"))
    diags = pslc.lint(root / "undeclared.psl", data=root / "config.yaml")
    assert {(d.code, d.location()[0]) for d in diags if d.severity.value == "error"} == {("PSL101", 1)}
    # without declarations the same text is inferred, not rejected
    fe = front_end(SourceFile("<s>", (root / "undeclared.psl").read_text()))
    assert not fe.errors and fe.declarations is None


def test_data_declarations_of_each_source(root):
    for name in ("config.json", "config.yaml", "knows.data"):
        decls, diags = data_declarations(root / name)
        assert not diags and set(decls.predicates) == {"A", "B"}
        assert decls.get("B").open is True and decls.get("A").open is False
    assert data_declarations(root / "tsv") == (None, [])
    assert data_declarations({"A/1": {"observations": [("a",)]}}) == (None, [])


def test_the_collector_is_restored_when_a_stage_fails(monkeypatch):
    import gc

    import pslc.model.resolve as resolve_module

    def boom(*a, **k):
        raise RuntimeError("boom")

    monkeypatch.setattr(resolve_module, "resolve", boom)
    assert gc.isenabled()
    for call in (lambda: pslc.lint_text("1: A(X) >> B(X)"), lambda: pslc.load_model_text("1: A(X) >> B(X)")):
        with pytest.raises(RuntimeError, match="boom"):
            call()
        assert gc.isenabled()
    gc.disable()
    try:
        with pytest.raises(RuntimeError):
            pslc.lint_text("1: A(X) >> B(X)")
        assert not gc.isenabled()  # a caller's choice is kept
    finally:
        gc.enable()
