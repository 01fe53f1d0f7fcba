"""``pslc lint``, ``pslc fmt`` and ``pslc rule`` through ``pslc.cli.main``: exit codes,
output formats and every kind of bad input."""

from __future__ import annotations

import io
import json
from pathlib import Path

import pytest

from pslc.cli import main

ROOT = Path(__file__).resolve().parents[1]
PAPER = str(ROOT / "rules" / "street" / "paper.psl")
CLEAN = "1.0: Friends(A, B) & Friends(B, C) & (A != C) >> Friends(A, C) ^2\n"
WARN = "1.0: Lived(P1, L1) & Lived(P2, L2) >> Knows(P1, P2) ^2\n"


@pytest.fixture
def write(tmp_path):
    def _write(name: str, content: str | bytes) -> str:
        path = tmp_path / name
        if isinstance(content, bytes):
            path.write_bytes(content)
        else:
            path.write_text(content, encoding="utf-8")
        return str(path)
    return _write


# ------------------------------------------------------------------ bad input ----
BAD_INPUTS = {
    "missing": (None, "PSL280", "does not exist"),
    "directory": ("dir", "PSL280", "is a directory"),
    "binary": (b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR", "PSL281", "binary"),
    "latin1": (b"1: Person(A, 'M\xfcller') >> Knows(A, A)\n", "PSL281", "not UTF-8"),
    "empty": ("", "PSL009", "empty"),
    "blank": ("\n   \n", "PSL009", "empty"),
    "comments": ("// nothing\n# here\n/* at all */\n", "PSL009", "only comments"),
    "string": ("1: Knows(A, 'bob) >> Nice(A)\n", "PSL005", "unterminated string"),
    "comment": ("1: Knows(A, B) >> Nice(A)\n/* never closed\n", "PSL006", "unterminated block comment"),
}


def _make(tmp_path, kind):
    content = BAD_INPUTS[kind][0]
    path = tmp_path / f"{kind}.psl"
    if content == "dir":
        path.mkdir()
    elif isinstance(content, bytes):
        path.write_bytes(content)
    elif content is not None:
        path.write_text(content, encoding="utf-8")
    return str(path)


@pytest.mark.parametrize("kind", sorted(BAD_INPUTS))
@pytest.mark.parametrize("command", [["lint"], ["lint", "--format", "concise"], ["fmt"], ["fmt", "--check"]])
def test_bad_input(tmp_path, capsys, kind, command):
    path = _make(tmp_path, kind)
    assert main(command + [path]) == 1
    out, err = capsys.readouterr()
    _, code, words = BAD_INPUTS[kind]
    assert code in out + err and words in out + err
    assert "Traceback" not in out + err and "internal error" not in out + err


@pytest.mark.parametrize("kind,column", [("latin1", 16), ("string", 13)])
def test_bad_input_position(tmp_path, capsys, kind, column):
    path = _make(tmp_path, kind)
    main(["lint", "--format", "json", path])
    d = next(x for x in json.loads(capsys.readouterr().out) if x["severity"] == "error")
    assert (d["line"], d["column"]) == (1, column)


# ----------------------------------------------------------------------- lint ----
def test_lint_exit_codes(write, capsys):
    assert main(["lint", write("clean.psl", CLEAN)]) == 0
    assert main(["lint", write("warn.psl", WARN)]) == 0
    assert main(["lint", "--strict", write("warn2.psl", WARN)]) == 1
    assert main(["lint", "--strict", "--ignore", "PSL201", write("warn3.psl", WARN)]) == 0
    assert main(["lint", write("err.psl", "1: A(X) >> B(Y)\n")]) == 1
    assert main(["lint", "--select", "PSL999", write("x.psl", CLEAN)]) == 2
    capsys.readouterr()


def test_lint_strict_from_config(write, capsys):
    write("pslc.toml", "[lint]\nstrict = true\n")
    assert main(["lint", write("warn.psl", WARN)]) == 1
    capsys.readouterr()


def test_lint_bad_config(write, capsys):
    write("pslc.toml", "[lint]\nselect = 3\n")
    assert main(["lint", write("a.psl", CLEAN)]) == 2
    assert "PSL290" in capsys.readouterr().err
    assert main(["lint", "--config", write("other.toml", "[lint]\n"), write("b.psl", CLEAN)]) == 0


def test_lint_full_output(capsys):
    assert main(["lint", PAPER]) == 0
    out, err = capsys.readouterr()
    assert "warning[PSL202]: duplicate of the rule on line 38" in out
    assert " --> " in out and "^^^^^" in out and "help: " in out
    assert "9 warnings" in err


def test_lint_json(capsys):
    main(["lint", "--format", "json", PAPER])
    items = json.loads(capsys.readouterr().out)
    assert len(items) == 9
    for d in items:
        assert {"code", "name", "severity", "message", "file", "line", "column", "help"} <= set(d)
        assert d["severity"] == "warning" and d["file"].endswith("paper.psl")
    dup = next(d for d in items if d["code"] == "PSL202")
    assert dup["line"] == 42 and dup["labels"][0]["start"]["line"] == 38


def test_lint_sarif(capsys):
    main(["lint", "--format", "sarif", PAPER])
    log = json.loads(capsys.readouterr().out)
    assert log["version"] == "2.1.0" and "sarif" in log["$schema"]
    run = log["runs"][0]
    assert run["tool"]["driver"]["name"] == "pslc"
    ids = [r["id"] for r in run["tool"]["driver"]["rules"]]
    assert len(run["results"]) == 9
    for res in run["results"]:
        assert res["ruleId"] in ids and res["level"] == "warning" and res["message"]["text"]
        region = res["locations"][0]["physicalLocation"]["region"]
        assert region["startLine"] >= 1 and region["startColumn"] >= 1


def test_lint_sarif_of_errors(write, capsys):
    assert main(["lint", "--format", "sarif", write("e.psl", "1: A(X) >>\n")]) == 1
    res = json.loads(capsys.readouterr().out)["runs"][0]["results"]
    assert [r["level"] for r in res if r["ruleId"] == "PSL017"] == ["error"]


def test_lint_select_and_schema(write, capsys):
    rules = write("r.psl", "1: Under(O, 'road', I) >> IsType(O, 'ped', I)\n")
    schema = write("decl.toml", '[predicates.UNDER]\nargs = ["o", "region", "i"]\nopen = false\n'
                                'domains = { region = ["r", "pw"] }\n[predicates.ISTYPE]\n'
                                'args = ["o", "c", "i"]\nopen = true\n')
    assert main(["lint", "--format", "concise", "--schema", schema, "--select", "PSL209,PSL201", rules]) == 0
    out = capsys.readouterr().out
    assert "PSL209" in out and "PSL120" not in out
    assert main(["lint", "--schema", str(Path(schema).with_name("nope.toml")), rules]) == 1
    capsys.readouterr()


def test_lint_stdin(monkeypatch, capsys):
    monkeypatch.setattr("sys.stdin", io.StringIO(WARN))
    assert main(["lint", "--format", "concise", "-"]) == 0
    assert "<stdin>:1:16: PSL201" in capsys.readouterr().out


def test_lint_many_files(write, capsys):
    assert main(["lint", "--format", "concise", write("a.psl", WARN), write("b.psl", "1: A(X) >>\n")]) == 1
    out, err = capsys.readouterr()
    assert "a.psl:1:16" in out and "b.psl:1:9" in out and "2 files checked" in err


# ------------------------------------------------------------------------ fmt ----
UGLY = "// keep me\n1.0:A(X)&&B(X)->C(X)   # and me\n\n\n\n2: C(X) >> D(X)\n"
PRETTY = "// keep me\n1.0: A(X) & B(X) >> C(X)  # and me\n\n2: C(X) >> D(X)\n"


def test_fmt_in_place(write, capsys):
    path = write("a.psl", UGLY)
    Path(path).chmod(0o640)
    assert main(["fmt", path]) == 0
    assert Path(path).read_text() == PRETTY and Path(path).stat().st_mode & 0o777 == 0o640
    assert main(["fmt", path]) == 0 and Path(path).read_text() == PRETTY
    assert "1 file reformatted" in capsys.readouterr().err
    assert sorted(p.name for p in Path(path).parent.iterdir()) == ["a.psl"]


def test_fmt_check_and_diff(write, capsys):
    path = write("a.psl", UGLY)
    assert main(["fmt", "--check", path]) == 1
    assert Path(path).read_text() == UGLY
    assert "would reformat" in capsys.readouterr().err
    assert main(["fmt", "--diff", path]) == 1
    out = capsys.readouterr().out
    assert out.startswith("--- a/") and "+1.0: A(X) & B(X) >> C(X)  # and me" in out
    assert Path(path).read_text() == UGLY
    assert main(["fmt", "--check", write("b.psl", PRETTY)]) == 0


def test_fmt_stdin(monkeypatch, capsys):
    monkeypatch.setattr("sys.stdin", io.StringIO(UGLY))
    assert main(["fmt", "-"]) == 0
    assert capsys.readouterr().out == PRETTY
    monkeypatch.setattr("sys.stdin", io.StringIO(UGLY))
    assert main(["fmt", "--check", "-"]) == 1


def test_fmt_refuses_syntax_errors(write, capsys):
    path = write("bad.psl", "1.0:A(X)&&B(X)->C(X)\n2: A(X) >> \n")
    assert main(["fmt", path]) == 1
    err = capsys.readouterr().err
    assert "PSL017" in err and "not formatted" in err
    assert Path(path).read_text() == "1.0:A(X)&&B(X)->C(X)\n2: A(X) >> \n"


def test_fmt_keeps_resolve_errors(write, capsys):
    path = write("arity.psl", "1:A(X)>>B(X)\n1:A(X,Y)>>B(X)\n")
    assert main(["fmt", path]) == 0
    assert Path(path).read_text() == "1: A(X) >> B(X)\n1: A(X, Y) >> B(X)\n"
    capsys.readouterr()


def test_fmt_paper_is_reference_form(tmp_path, capsys):
    import shutil

    path = tmp_path / "paper.psl"
    shutil.copy(PAPER, path)
    assert main(["fmt", "--check", str(path)]) == 1
    assert main(["fmt", str(path)]) == 0
    text = path.read_text()
    assert "0.372: (O1 % O2) & DISTANCE(O1, O2, I) & ISTYPE(O2, 'ped', I) >> ISTYPE(O1, 'ped', I) ^2" in text
    assert text.endswith("\n1.0 * ISTYPE(O, +Type, I) = 1.0 .\n")
    capsys.readouterr()


# ----------------------------------------------------------------------- rule ----
@pytest.mark.parametrize("arg", ["PSL201", "psl201", "singleton-variable"])
def test_rule(capsys, arg):
    assert main(["rule", arg]) == 0
    out = capsys.readouterr().out
    assert out.startswith("# PSL201 `singleton-variable` (warning)") and "## Example" in out


def test_rule_all_and_unknown(capsys):
    assert main(["rule", "--all"]) == 0
    out = capsys.readouterr().out
    assert "PSL001" in out and "PSL211" in out
    assert main(["rule", "PSL2O1"]) == 1
    assert "unknown code" in capsys.readouterr().err
    assert main(["rule"]) == 2
    capsys.readouterr()
