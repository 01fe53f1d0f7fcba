"""Regressions of the lexer and parser on unusual but valid input (issues 12 §3 and 13)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

import pslc
from pslc.api import lint_text
from pslc.source import SourceFile
from pslc.syntax import lexer
from pslc.syntax.parse import parse, parse_source
from pslc.syntax.unparse import format_text


def errors(text: str) -> list[str]:
    return [d.code for d in lint_text(text) if d.severity.value == "error"]


# ------------------------------------------------------------ spaced operators ----
@pytest.mark.parametrize("spaced, usual", [
    ("1: A(X) & & C(X) >> B(X)", "1: A(X) & C(X) >> B(X)\n"),
    ("1: A(X) && C(X) >> B(X)", "1: A(X) & C(X) >> B(X)\n"),
    ("1: A(X) >> B(X) | | C(X)", "1: A(X) >> B(X) | C(X)\n"),
    ("1: A(X) & /* c */ & C(X) >> B(X)", "/* c */\n1: A(X) & C(X) >> B(X)\n"),
    ("1: A(X) & A(Y) & (X = = Y) >> B(X)", "1: A(X) & A(Y) & (X == Y) >> B(X)\n"),
    ("1: A(X) & A(Y) & (X ! = Y) >> B(X)", "1: A(X) & A(Y) & (X != Y) >> B(X)\n"),
    ("1: A(X) & A(Y) & (X ~ = Y) >> B(X)", "1: A(X) & A(Y) & (X != Y) >> B(X)\n"),
    ("B(+X) <= 1 . {X: A(X) | | C(X)}", "B(+X) <= 1 . {X: A(X) | C(X)}\n"),
])
def test_spaced_operators_are_accepted_and_formatted_the_usual_way(spaced, usual):
    assert errors(spaced) == []
    assert format_text(spaced) == usual
    assert format_text(usual) == usual and len(parse(spaced).rules) == 1


def test_spaced_operator_spans_cover_both_characters():
    program = parse("1: A(X) & A(Y) & (X ! = Y) >> B(X)")
    special = next(lit.atom for lit in program.rules[0].body if isinstance(lit.atom, pslc.syntax.ast.SpecialAtom))
    assert special.op == "!="


@pytest.mark.parametrize("text", ["1: A(X) & & & C(X) >> B(X)", "1: A(X) &&& C(X) >> B(X)",
                                  "1: A(X) & A(Y) & (X = = = Y) >> B(X)"])
def test_three_characters_are_still_an_error(text):
    assert "PSL001" in errors(text) or "PSL011" in errors(text)


# ------------------------------------------------------------------- line ends ----
def test_a_lone_carriage_return_ends_a_line_comment():
    text = "0.5: A(X) >> B(X) // c\r1: B(X) >> C(X)\r2: C(X) >> D(X)\r"
    assert len(parse(text).rules) == 3
    assert len(pslc.load_model_text(text).rules) == 3
    assert format_text(text) == "0.5: A(X) >> B(X)  // c\n1: B(X) >> C(X)\n2: C(X) >> D(X)\n"


def test_a_lone_carriage_return_counts_as_a_line_for_positions(tmp_path):
    f = tmp_path / "cr.psl"
    f.write_bytes(b"1: A(X) >> B(X)\r1: A(X) >> \r")
    diags = pslc.lint(f)
    bad = [d for d in diags if d.severity.value == "error"]
    assert bad and bad[0].location()[0] == 2
    src = SourceFile("x", "a\rb\r\nc\nd")
    assert [src.line_text(i) for i in (1, 2, 3, 4)] == ["a", "b", "c", "d"]
    assert src.line_col(2) == (2, 1) and src.line_col(5) == (3, 1)


# ---------------------------------------------------------------------- digits ----
@pytest.mark.parametrize("text", ["\u0661: A(X) >> B(X)", "\uff11: A(X) >> B(X)",
                                  "1: A(X) >> B(X) ^\uff12", "1: A(X\u0661) >> B(X\u0661)"])
def test_only_ascii_digits_are_digits(text):
    assert "PSL004" in errors(text)


def test_schema_arities_take_ascii_digits_only():
    from pslc.errors import ConfigError
    from pslc.model.schema import schema_from_runtime_config

    with pytest.raises(ConfigError):
        schema_from_runtime_config({"predicates": {"Knows/\u0662": {}}}, "c.json")
    assert schema_from_runtime_config({"predicates": {"Knows/2": {}}}, "c.json").get("KNOWS").arity == 2


# ------------------------------------------------------------------ token memo ----
def test_the_token_memo_may_fill_up_in_the_middle_of_a_text(monkeypatch):
    spec = lexer.lex_spec()
    monkeypatch.setattr(spec, "memo_limit", 50)
    spec.code_memo.clear()
    text = "".join(f"1: A(X, 'c{i}') >> B(X)\n" for i in range(400))
    program, diags = parse_source(SourceFile("<memo>", text))
    assert not diags and len(program.rules) == 400
    assert program.rules[399].body[0].atom.args[1].value == "c399"
    assert len(spec.code_memo) <= 51


# ------------------------------------------------------------------- long lines ----
def test_many_rules_on_one_line_parse_like_separate_lines():
    one = " ".join(f"1: A(X, 'c{i}') >> B(X)" for i in range(3000))
    many = "\n".join(f"1: A(X, 'c{i}') >> B(X)" for i in range(3000))
    assert errors(one) == []
    assert len(parse(one).rules) == len(parse(many).rules) == 3000


# --------------------------------------------------------------- lark internals ----
def test_lark_is_in_the_tested_range_and_has_what_pslc_reads():
    """Fails loudly on a lark upgrade that moves the internals the lexer and driver read."""
    import re

    import lark

    from pslc.syntax import shapes
    from pslc.syntax.grammar import LARK_TESTED, basic_lexer, lalr_table

    version = tuple(int(x) for x in re.findall(r"\d+", lark.__version__)[:3])
    lo, hi = LARK_TESTED
    assert lo <= version < hi, f"lark {lark.__version__} is outside the tested range {LARK_TESTED}"
    lexer_, flags = basic_lexer()
    assert lexer_.terminals and isinstance(flags, int)
    table, shift, rules = lalr_table()
    assert table.states and "start" in table.start_states and rules
    assert shapes.driver() is not None


def test_without_the_driver_lark_parses_every_chunk_the_same(monkeypatch):
    from pslc.syntax import parse as P
    from pslc.syntax import shapes

    text = "1: A(X) >> B(X) ^2\nA(X) + B(X) <= 1 .\nB(+X) = 1 . {X: C(X)}\n1: A(X) & & C(X) >> B(X)\n"
    P.clear_cache()
    fast = parse(text)
    monkeypatch.setattr(P, "driver", lambda: None)
    P.clear_cache()
    assert parse(text) == fast
    assert shapes.driver() is not None


# ------------------------------------------------------------------ grammar cache ----
def _fresh_lark():
    import lark

    from pslc.syntax.grammar import GRAMMAR_NAME, OPTIONS, grammar_text

    return lark.Lark(grammar_text(), source_path=GRAMMAR_NAME, **OPTIONS)


def _same_parser(a, b):
    ta, tb = a.parser.parser.parser.parse_table, b.parser.parser.parser.parse_table
    assert [t.name for t in a.terminals] == [t.name for t in b.terminals]
    assert ta.start_states == tb.start_states and ta.end_states == tb.end_states
    assert {s: {k: (type(act).__name__, str(arg)) for k, (act, arg) in row.items()} for s, row in ta.states.items()} \
        == {s: {k: (type(act).__name__, str(arg)) for k, (act, arg) in row.items()} for s, row in tb.states.items()}
    text = "1: A(X) & B(X, 'c') >> C(X) | D(X) ^2\n2 * A(X) + B(X, Y) <= 1 . {Y: C(Y)}"
    assert a.parse(text) == b.parse(text)


def test_grammar_cache_is_json_and_loads_the_same_parser(tmp_path, monkeypatch):
    """The on-disk grammar cache is data (JSON with a hash), never a pickle (issue 14)."""
    import json
    import pickle

    from pslc.syntax import grammar

    def no_pickle(*a, **k):
        raise AssertionError("the grammar cache must not be unpickled")

    monkeypatch.setattr(pickle, "load", no_pickle)
    monkeypatch.setattr(pickle, "loads", no_pickle)
    monkeypatch.setenv("PSLC_CACHE_DIR", str(tmp_path))
    path = grammar.cache_file()
    assert path.endswith(".json") and path.startswith(str(tmp_path))
    fresh = _fresh_lark()
    assert grammar._load_cached(path) is None  # no file yet
    grammar._save_cached(path, fresh)
    head, _, payload = Path(path).read_bytes().partition(b"\n")
    assert json.loads(head)["format"] == 1 and json.loads(payload)  # plain JSON
    _same_parser(grammar._load_cached(path), fresh)
    assert [p.name for p in tmp_path.iterdir()] == [Path(path).name]  # no temporary file left


@pytest.mark.parametrize("damage", ["truncate", "tamper", "garbage", "empty"])
def test_a_damaged_grammar_cache_is_ignored(tmp_path, monkeypatch, damage):
    from pslc.syntax import grammar

    monkeypatch.setenv("PSLC_CACHE_DIR", str(tmp_path))
    path = Path(grammar.cache_file())
    grammar._save_cached(str(path), _fresh_lark())
    data = path.read_bytes()
    path.write_bytes({"truncate": data[:len(data) // 2], "tamper": data.replace(b'"start"', b'"stArt"', 1),
                      "garbage": b"\x80\x04\x95 not json", "empty": b""}[damage])
    assert grammar._load_cached(str(path)) is None  # the caller builds the parser instead


def test_the_cache_is_used_by_a_new_process(tmp_path):
    import subprocess
    import sys

    env = dict(os.environ, PSLC_CACHE_DIR=str(tmp_path))
    code = ("from pslc.syntax.parse import parse_source; from pslc.source import SourceFile; "
            "print(len(parse_source(SourceFile('x', '1: A(X) & & B(X) >> C(X)'))[0].rules))")
    for _ in range(2):
        run = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120,
                             check=False)
        assert run.returncode == 0 and run.stdout.strip() == "1", run.stderr
    [f] = tmp_path.iterdir()
    assert f.suffix == ".json" and f.read_bytes().startswith(b'{"format": 1')


def test_diagnostics_on_one_long_line_show_a_window_of_it(tmp_path, capsys):
    """Issue 13 #15: each diagnostic printed the whole (10 MB) line: quadratic output."""
    from pslc.cli import main

    n = 2000
    f = tmp_path / "one.psl"
    f.write_text(" ".join(f"1: A(X, Y{i}) >> B(X)" for i in range(n)) + "\n")
    assert main(["lint", str(f)]) == 0
    out = capsys.readouterr()
    text = out.out + out.err
    assert text.count("PSL201") == n
    assert len(text) < 600 * n  # a window per diagnostic, not the whole line
    assert "1: A(X, Y1999) >> B(X)" in text and "…" in text


# ------------------------------------------------------------------- recursion ----
def _chain(op: str, n: int) -> str:
    return f" {op} ".join(f"A{i % 50}(X)" for i in range(n))


def test_a_100k_atom_rule_parses():
    program = parse("1: " + _chain("&", 100_000) + " >> B(X)")
    assert len(program.rules[0].body) == 100_000
    program = parse(_chain("+", 100_000) + " <= 1 .")
    assert len(program.rules[0].lhs) == 100_000


@pytest.mark.parametrize("text", [
    "1: " + _chain("&", 5_000) + " >> B(X)",
    "1: A(X) >> " + _chain("|", 5_000),
    _chain("+", 5_000) + " <= 1 .",
    "1: " + "(" * 10_000 + "A(X)" + ")" * 10_000 + " >> B(X)",
    "(" * 10_000 + "A(X)" + ")" * 10_000 + " <= 1 .",
])
def test_long_and_deep_rules_lint_and_format(text):
    assert errors(text) == []
    assert len(pslc.load_model_text(text).rules) == 1
    assert format_text(format_text(text)) == format_text(text)


@pytest.mark.parametrize("text", [
    "1: " + "(" * 10_000 + "A(X)" + ")" * 9_999 + " >> B(X)",
    "1: " + _chain("&", 5_000) + " >> ",
    "1: " + _chain("&", 5_000) + " >> B(X) = 2\nB(X) >> C(X) .",  # the lark path (juxtaposition)
])
def test_long_and_deep_broken_rules_get_positioned_errors(text):
    diags = [d for d in lint_text(text) if d.severity.value == "error"]
    assert diags and all(d.location()[0] is not None for d in diags)


def test_a_filter_too_deep_is_a_positioned_error():
    text = "B(+X) <= 1 . {X: " + _chain("&", 2_000) + "}"
    diags = [d for d in lint_text(text) if d.severity.value == "error"]
    assert [d.code for d in diags] == ["PSL018"] and diags[0].location()[:2] == (1, 14)
    assert errors("B(+X) <= 1 . {X: " + _chain("&", 150) + "}") == []


# ------------------------------------------------------------ fmt and noqa ----
@pytest.mark.parametrize("text", [
    "1: A(X) # noqa: PSL999\n   & B(X, Y) # noqa: PSL201\n   >> C(X) ^2\n",
    "1: A(X) & B(X, Y) # noqa: PSL201\n   >> C(X) ^2 # noqa: PSL999\n",
    "1: A(X) & B(X, Y) // noqa: singleton-variable\n   >> C(X) ^2 // noqa: nonsense\n",
])
def test_fmt_keeps_what_the_noqa_comments_of_a_multiline_rule_mean(text):
    """Issue 13 #18: fmt joins them on one line; the second one must still count (PSL291)."""
    formatted = format_text(text)
    assert formatted.count("\n") == 1
    codes = lambda t: sorted(d.code for d in lint_text(t) if d.code != "PSL120")
    assert codes(formatted) == codes(text) == ["PSL291"]
