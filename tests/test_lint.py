"""The linter: one fixture per code (expected hits marked on their lines), rendered
snapshots, the paper's rules, selection, ``noqa``, configuration and duplicate policy."""

from __future__ import annotations

import re
from collections import Counter
from pathlib import Path

import pytest
from snapshot_util import assert_snapshot

from pslc import codes
from pslc.api import lint_file, lint_text, load
from pslc.config import LintConfig, PslcConfig, config_from_file, find_config
from pslc.diagnostics import Severity, render
from pslc.errors import ConfigError
from pslc.lint import apply_duplicate_policy, lint_model
from pslc.lint.registry import CHECKS, Selection, all_checks

ROOT = Path(__file__).resolve().parents[1]
FIXTURES = ROOT / "tests" / "fixtures" / "lint"
PAPER = ROOT / "rules" / "street" / "paper.psl"
FIXTURE_FILES = sorted(p for p in FIXTURES.rglob("PSL2*.psl"))
MARK = re.compile(r"#\s*((?:PSL\d{3}\s*)+)$")


def _fixture_code(path: Path) -> str:
    return path.name[:6]


def _diagnostics(path: Path):
    rel = path.relative_to(ROOT).as_posix()
    try:
        return lint_file(rel)
    except ConfigError as e:
        return list(e.diagnostics)


def _marks(path: Path, code: str) -> Counter:
    """(file, line) -> expected count of ``code``, from `# PSL2xx` markers."""
    out: Counter = Counter()
    files = [path] + [path.with_name(path.stem + ".schema.toml")]
    for f in files:
        if not f.is_file():
            continue
        rel = f.relative_to(ROOT).as_posix()
        for n, line in enumerate(f.read_text(encoding="utf-8", errors="replace").splitlines(), 1):
            m = MARK.search(line)
            if m:
                out[(rel, n)] += m.group(1).split().count(code)
    return +out


@pytest.fixture(autouse=True)
def _in_root(monkeypatch):
    monkeypatch.chdir(ROOT)


@pytest.mark.parametrize("path", FIXTURE_FILES, ids=lambda p: p.name)
def test_fixture_hits(path):
    code = _fixture_code(path)
    diags = _diagnostics(path)
    found = Counter((d.file, d.location()[0]) for d in diags if d.code == code)
    expected = _marks(path, code)
    if not expected:  # files that cannot be read: the diagnostic has no rule line
        assert [d.code for d in diags] == [code]
        return
    assert found == expected


@pytest.mark.parametrize("path", FIXTURE_FILES, ids=lambda p: p.name)
@pytest.mark.parametrize("fmt", ["full", "concise"])
def test_fixture_snapshot(path, fmt):
    diags = _diagnostics(path)
    assert_snapshot(f"lint/{path.stem}.{fmt}.txt", render(diags, fmt))


def test_every_lint_code_has_a_fixture():
    lint_codes = [c.code for c in codes.registry().values() if c.code.startswith("PSL2")]
    have = {_fixture_code(p) for p in FIXTURE_FILES}
    assert sorted(set(lint_codes) - have) == []
    assert {c.code for c in all_checks()} == {f"PSL2{i:02d}" for i in range(1, 15)}
    for c in CHECKS:  # PSL213 (a spaced operator) is a note on a rule that means what it says
        assert codes.lookup(c).severity is (Severity.INFO if c == "PSL213" else Severity.WARNING)


# ------------------------------------------------------------------- paper ----
def test_paper_rules_as_printed():
    diags = lint_file(PAPER.relative_to(ROOT).as_posix())
    assert not [d for d in diags if d.severity is Severity.ERROR]
    assert all(d.severity is Severity.WARNING for d in diags)
    by_code = Counter(d.code for d in diags)
    # what the issue requires: the duplicate pair, three `%` rules, three near-zero weights
    assert by_code["PSL202"] == 1 and by_code["PSL203"] == 3 and by_code["PSL205"] == 3
    # and, beyond it: O3 / O4 may be O1 itself in rules 7 and 8 (DISTANCE is symmetric)
    assert by_code == Counter({"PSL203": 3, "PSL205": 3, "PSL204": 2, "PSL202": 1})
    dup = next(d for d in diags if d.code == "PSL202")
    assert dup.location()[0] == 42 and dup.labels[0].span.start < dup.span.start
    assert "line 38" in dup.message and "`0.841`" in dup.message and "`0.542`" in dup.message
    assert "0.542" in dup.labels[0].message
    weights = sorted(d.message.split("`")[1] for d in diags if d.code == "PSL205")
    assert weights == ["0.002", "1.4E-4", "3.2E-5"]
    assert sorted(d.location()[0] for d in diags if d.code == "PSL203") == [13, 16, 19]
    assert_snapshot("lint/paper.concise.txt", render(diags, "concise"))
    assert_snapshot("lint/paper.full.txt", render(diags, "full"))


def test_cleaned_rules_are_clean():
    assert lint_file("rules/street/cleaned.psl") == []
    model = load("rules/street/cleaned.psl")
    assert model.schema_origin.endswith("paper.schema.toml")
    assert len(model.rules) == 17 and not model.duplicates


# ----------------------------------------------------------- selection ----
def _codes(diags):
    return sorted(d.code for d in diags)


TEXT = "1: Lived(P1, L1) & Lived(P2, L2) >> Knows(P1, P2) ^2\n0: Knows(A, B) >> Knows(B, A)\n"


@pytest.mark.parametrize("select,ignore,expected", [
    (["ALL"], [], ["PSL120", "PSL201", "PSL201", "PSL206"]),
    (["PSL201"], [], ["PSL201", "PSL201"]),
    (["PSL2"], ["singleton-variable"], ["PSL206"]),
    (["ALL"], ["PSL2", "PSL1"], []),
    (["PSL20"], ["PSL2"], ["PSL201", "PSL201", "PSL206"]),  # the more specific pattern wins
])
def test_select_ignore(select, ignore, expected):
    cfg = LintConfig(select=select, ignore=ignore)
    assert _codes(lint_text(TEXT, config=cfg)) == expected


def test_errors_are_never_ignored():
    cfg = LintConfig(select=["PSL201"], ignore=["ALL"])
    diags = lint_text("1: A(X) >> B(X, Y)\n1: A(X) & ", config=cfg)
    assert {d.code for d in diags} == {"PSL103", "PSL017"}


def test_selection_patterns():
    sel = Selection(("PSL2",), ("PSL205", "duplicate-rule"))
    assert sel.enabled("PSL201") and not sel.enabled("PSL205") and not sel.enabled("PSL202")
    assert not sel.enabled("PSL120")


def test_per_file_ignores(tmp_path):
    (tmp_path / "pslc.toml").write_text('[lint]\nper-file-ignores = { "legacy/*.psl" = ["PSL201"] }\n')
    (tmp_path / "legacy").mkdir()
    for name in ("legacy/a.psl", "b.psl"):
        (tmp_path / name).write_text(TEXT)
    cfg_a = PslcConfig.model_validate(config_from_file(tmp_path / "pslc.toml").model_dump()
                                      | {"path": str(tmp_path / "pslc.toml")})
    assert "PSL201" not in _codes(lint_file(tmp_path / "legacy" / "a.psl", config=cfg_a))
    assert "PSL201" in _codes(lint_file(tmp_path / "b.psl"))
    assert "PSL201" not in _codes(lint_file(tmp_path / "legacy" / "a.psl"))


def test_noqa_forms():
    text = ("1: Lived(P1, L1) & Lived(P2, L2) >> Knows(P1, P2)  // noqa: PSL201,PSL204\n"
            "1: Lived(P1, L3) & Lived(P2, L4) >> Knows(P1, P2)  # NOQA\n"
            "1: Lived(P1, L5) & Lived(P2, L6) >> Knows(P1, P2)  /* noqa: PSL206 */\n")
    diags = lint_text(text, config=LintConfig(ignore=["PSL120"]))
    assert [(d.code, d.location()[0]) for d in diags] == [("PSL201", 3), ("PSL201", 3)]


def test_noqa_does_not_hide_errors():
    diags = lint_text("1: A(X) >> B(Y)  # noqa\n")
    assert "PSL103" in _codes(diags)


# ---------------------------------------------------------- duplicates ----
DUPS = "0.5: A(X) >> B(X)\n0.25: ~B(X) >> ~A(X)\n1: C(X) >> B(X)\n0.125: A(X) >> B(X)\n"


def test_duplicate_policy_sum():
    model = load_text(DUPS)
    assert model.weights == (0.5, 1.0)
    summed = apply_duplicate_policy(model, "sum")
    assert summed.weights == (0.875, 1.0) and summed.duplicates == model.duplicates
    assert apply_duplicate_policy(model, "first") is model
    with pytest.raises(ValueError):
        apply_duplicate_policy(model, "last")
    diags = lint_text(DUPS, config=LintConfig(duplicates="sum", ignore=["PSL120"]))
    assert [d.code for d in diags] == ["PSL202", "PSL202"]
    assert "summed" in diags[0].message and "`0.875`" in diags[0].help


def test_duplicate_policy_split_arithmetic():
    model = load_text("1: A(+X) = 1 {X: B(X) | C(X)}\n2: A(+X) = 1 {X: B(X) | C(X)}\n")
    assert len(model.rules) == 2 and len(model.duplicates) == 1
    assert apply_duplicate_policy(model, "sum").weights == (3.0, 3.0)


def load_text(text):
    from pslc.model.resolve import resolve
    from pslc.syntax.parse import parse

    model, diags = resolve(parse(text))
    assert not diags
    return model


def test_lint_model_direct():
    model = load_text(TEXT)
    assert _codes(lint_model(model, [], LintConfig(select=["PSL206"]))) == ["PSL206"]
    assert _codes(lint_model(model)) == ["PSL201", "PSL201", "PSL206"]


# -------------------------------------------------------------- config ----
def test_config_from_pyproject(tmp_path):
    (tmp_path / "pyproject.toml").write_text(
        '[tool.pslc]\nselect = ["PSL2"]\n[tool.pslc.lint]\nduplicates = "sum"\nweight-ratio = 0.1\n'
        '[tool.pslc.solver]\nmax_iter = 10\n')
    (tmp_path / "sub").mkdir()
    assert find_config(tmp_path / "sub" / "x.psl") == tmp_path / "pyproject.toml"
    cfg = config_from_file(tmp_path / "pyproject.toml")
    assert cfg.lint.select == ["PSL2"] and cfg.lint.duplicates == "sum" and cfg.lint.weight_ratio == 0.1
    assert cfg.model_extra["solver"] == {"max_iter": 10}


def test_config_pslc_toml_wins(tmp_path):
    (tmp_path / "pyproject.toml").write_text("[tool.pslc.lint]\nstrict = true\n")
    (tmp_path / "pslc.toml").write_text("[lint]\nstrict = false\n")
    assert find_config(tmp_path / "a.psl") == tmp_path / "pslc.toml"
    (tmp_path / "pslc.toml").unlink()
    assert config_from_file(find_config(tmp_path / "a.psl")).lint.strict is True


def test_pyproject_without_pslc_table_is_skipped(tmp_path):
    (tmp_path / "pyproject.toml").write_text("[project]\nname = 'x'\n")
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "pyproject.toml").write_text("[tool.other]\n")
    found = find_config(tmp_path / "sub" / "a.psl")
    assert found is None or tmp_path not in found.parents


@pytest.mark.parametrize("body,needle", [
    ('[lint]\nselect = "PSL201"\n', "valid list"),
    ('[lint]\nselct = ["PSL201"]\n', "unknown key `selct`"),
    ('[lint]\nignore = ["PSL999"]\n', "unknown code `PSL999`"),
    ('[lint]\nduplicates = "max"\n', "`lint.duplicates`"),
    ('[lint]\nweight-ratio = 2\n', "`lint.weight-ratio`"),
    ('[lint\n', "invalid TOML"),
])
def test_config_errors(tmp_path, body, needle):
    path = tmp_path / "pslc.toml"
    path.write_text(body)
    with pytest.raises(ConfigError) as info:
        config_from_file(path)
    d = info.value.diagnostics[0]
    assert d.code == "PSL290" and needle in d.message and d.file == str(path)
    if "=" in body and "TOML" not in needle:
        assert d.line == 2


# ------------------------------------------------------------ spaced operators ----
@pytest.mark.parametrize("text, usual", [
    ("1: A(X) & & C(X) >> B(X)", "&&"),
    ("1: A(X) & C(X) >> B(X) |  | D(X)", "||"),
    ("1: A(X) & C(Y) & (X ! = Y) >> B(X)", "!="),
    ("1: A(X) & C(Y) & (X ~ = Y) >> B(X)", "~="),
    ("1: A(X) & C(Y) & (X =\t= Y) >> B(X)", "=="),
    ("A(+X) = 1 . {X: B(X) & & C(X)}", "&&"),
])
def test_spaced_operator_note_and_its_fix(text, usual):
    from pslc.syntax.unparse import format_text

    notes = [d for d in lint_text(text) if d.code == "PSL213"]
    assert len(notes) == 1 and notes[0].severity is Severity.INFO
    d = notes[0]
    written = text[d.span.start:d.span.end]
    assert written[0] + written[-1] == usual and f"write `{usual}`" in d.help
    fixed = text[:d.span.start] + usual + text[d.span.end:]  # the suggested fix
    assert not [d for d in lint_text(fixed) if d.code == "PSL213"]
    assert format_text(fixed) == format_text(text)  # means the same; fmt writes the usual spelling
    assert not [d for d in lint_text(format_text(text)) if d.code == "PSL213"]
    assert not [d for d in lint_text(text + "  # noqa: PSL213") if d.code == "PSL213"]


def test_a_rule_with_an_error_gets_the_error_not_the_note():
    codes_ = [d.code for d in lint_text("1: A(X) & & & C(X) >> B(X)\n1: A(X) & & C(X) >> D(X)")]
    assert "PSL001" in codes_ and codes_.count("PSL213") == 1  # the note is on the valid rule only


def test_spaced_operator_with_a_comment_inside_is_not_rewritten_by_the_help():
    [d] = [d for d in lint_text("1: A(X) & /* why */ & C(X) >> B(X)") if d.code == "PSL213"]
    assert "move the comment out" in d.help and "`& … &`" in d.message


def test_spaced_operator_in_a_config_points_into_it(tmp_path):
    from pslc.lint.config_rules import lint_config

    text = '{"rules": ["1: A(X) & & C(X) >> B(X)"],\n "predicates": {"A/1": {}, "B/1": {}, "C/1": {}}}'
    (tmp_path / "c.json").write_text(text)
    [d] = [d for d in lint_config(str(tmp_path / "c.json")) if d.code == "PSL213"]
    assert d.location()[:2] == (1, text.index("& &") + 1)
