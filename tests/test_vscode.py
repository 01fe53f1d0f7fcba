"""The VS Code extension (editors/vscode/): its TextMate grammar is generated from
grammar/psl.lark, colours rule files as pslc's own lexer reads them (driven by
vscode-textmate + vscode-oniguruma under node, as VS Code does), and the
extension packages to a .vsix with @vscode/vsce.

The node tests install the extension's npm packages (``npm ci``) on first use;
they skip only when node is not installed.
"""

from __future__ import annotations

import importlib.util
import json
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
EXT = ROOT / "editors" / "vscode"
GRAMMAR = EXT / "syntaxes" / "psl-rules.tmLanguage.json"

SAMPLE = """\
// a line comment
# another one
/* a block
   comment */
1.0: Knows(A, B) && Knows(B, C) -> Knows(A, C) ^2
2: Likes(P, "x\\"y") << Friends(P, Q) & ~Likes(Q, 'it\\'s') ^1
Friends(A, B) >> Friends(B, A) .
1: Lived(P, L1) & !Lived(P, L2) & (L1 != L2) & (P == P) & (L1 ~= L2) >> Moved(P) || Stays(P)
Knows(+X, 'b') <= 1 .
1: 2 * Score(A, +B) / |B| - @Max[1, 0.5] >= 0.3E-2 ^2 {B: Link(A, B) & !Edge(A, B)}
"""


def _gen():
    spec = importlib.util.spec_from_file_location("gen_grammar", EXT / "gen_grammar.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_grammar_is_generated_from_the_lark_grammar():
    assert GRAMMAR.read_text(encoding="utf-8") == _gen().render(), \
        "regenerate: python editors/vscode/gen_grammar.py > editors/vscode/syntaxes/psl-rules.tmLanguage.json"


def test_extension_manifest():
    pkg = json.loads((EXT / "package.json").read_text(encoding="utf-8"))
    lang = pkg["contributes"]["languages"][0]
    assert lang["id"] == "psl-rules" and ".psl" in lang["extensions"]
    assert pkg["contributes"]["grammars"][0]["path"] == "./syntaxes/psl-rules.tmLanguage.json"
    conf = json.loads((EXT / "language-configuration.json").read_text(encoding="utf-8"))
    assert conf["comments"] == {"lineComment": "//", "blockComment": ["/*", "*/"]}
    assert "\"lsp\"" in (EXT / "extension.js").read_text(encoding="utf-8")


# ------------------------------------------------------------------ node ----
@pytest.fixture(scope="module")
def node_modules():
    node, npm = shutil.which("node"), shutil.which("npm")
    if node is None or npm is None:
        pytest.skip("node and npm are not installed (the VS Code extension's tests need them)")
    if not (EXT / "node_modules" / "vscode-textmate").is_dir() or \
            not (EXT / "node_modules" / "@vscode" / "vsce").is_dir():
        done = subprocess.run([npm, "ci", "--no-audit", "--no-fund"], cwd=EXT, capture_output=True,
                              text=True, timeout=600, check=False)
        assert done.returncode == 0, f"npm ci failed in editors/vscode:\n{done.stderr[-2000:]}"
    return node


def _colour(node: str, files: list[Path]) -> dict[str, list[list[str]]]:
    """Per file, per line, the scope of every character."""
    done = subprocess.run([node, "test/colour.js", *map(str, files)], cwd=EXT, capture_output=True,
                          text=True, timeout=120, check=True)
    out = {}
    for entry in json.loads(done.stdout):
        lines = Path(entry["file"]).read_text(encoding="utf-8").split("\n")
        per_char = [[""] * len(line) for line in lines]
        for line, start, end, scopes in entry["tokens"]:
            for c in range(start, end):
                per_char[line][c] = scopes
        out[entry["file"]] = per_char
    return out


# what each terminal of grammar/psl.lark is coloured as
EXPECTED = {
    "NUMBER": "constant.numeric", "STRING": "string.quoted", "EXPONENT": "keyword.operator.exponent",
    "THEN": "keyword.operator.implication", "IMPLIEDBY": "keyword.operator.implication",
    "AND": "keyword.operator.logical", "OR": "keyword.operator", "NOT": "keyword.operator.negation",
    "TERM_OPERATOR": "keyword.operator.comparison", "RELATION": "keyword.operator.relation",
    "MIN_MAX": "support.function.builtin", "PLUS": "keyword.operator", "MINUS": "keyword.operator.arithmetic",
    "STAR": "keyword.operator.arithmetic", "SLASH": "keyword.operator.arithmetic",
    "DOT": "punctuation.terminator.rule", "LINE_COMMENT": "comment.line", "BLOCK_COMMENT": "comment.block",
    "COLON": "punctuation.separator", "COMMA": "punctuation.separator.comma",
    "LPAR": "punctuation.section.parens", "RPAR": "punctuation.section.parens",
    "LSQB": "punctuation.section.brackets", "RSQB": "punctuation.section.brackets",
    "LBRACE": "punctuation.section.braces", "RBRACE": "punctuation.section.braces",
}


def _expected(tok, text: str) -> str:
    if tok.type == "IDENT":
        rest = text[tok.end_pos:].lstrip()
        return "entity.name.function.predicate" if rest.startswith("(") else "variable"
    return EXPECTED[tok.type]


def test_grammar_colours_rule_files_as_the_lexer_reads_them(node_modules, tmp_path):
    import lark

    from pslc.syntax.grammar import grammar_text

    sample = tmp_path / "sample.psl"
    sample.write_text(SAMPLE, encoding="utf-8")
    files = [ROOT / "rules" / "street" / "paper.psl", ROOT / "rules" / "street" / "prior.psl",
             *sorted((ROOT / "rules" / "examples").glob("*.psl")), sample]
    colours = _colour(node_modules, files)
    lexer = lark.Lark(grammar_text(), parser="lalr", lexer="basic")
    checked = set()
    for f in files:
        text = f.read_text(encoding="utf-8")
        per_char = colours[str(f)]
        for tok in lexer.lex(text, dont_ignore=True):
            if tok.type == "WS":
                continue
            want = _expected(tok, text)
            line, col = tok.line - 1, tok.column - 1
            for k, ch in enumerate(tok.value):
                if ch == "\n":
                    line, col = line + 1, 0
                    continue
                got = per_char[line][col]
                assert want in got, (f.name, tok.type, tok.value, tok.line, k, got)
                col += 1
            checked.add(tok.type)
    assert checked >= set(EXPECTED) | {"IDENT"} - {"LSQB", "RSQB"}


def test_paper_rule_file_colours(node_modules):
    paper = ROOT / "rules" / "street" / "paper.psl"
    text = paper.read_text(encoding="utf-8").split("\n")
    per_char = _colour(node_modules, [paper])[str(paper)]

    def scope(line: int, needle: str, nth: int = 0) -> str:
        col = -1
        for _ in range(nth + 1):
            col = text[line].index(needle, col + 1)
        spans = {per_char[line][c] for c in range(col, col + len(needle))}
        assert len(spans) == 1, (needle, spans)
        return spans.pop()
    assert "constant.numeric.weight" in scope(0, "0.768")
    assert "constant.numeric.weight" in scope(6, "3.2E-5")
    assert "entity.name.function.predicate" in scope(0, "INTERSECTIONUNDER")
    assert "variable.other" in scope(0, "O1")
    assert "string.quoted.single" in scope(0, "'r'")
    assert "keyword.operator.implication" in scope(0, ">>")
    assert "keyword.operator.exponent" in scope(0, "^2")
    assert "keyword.operator.negation" in scope(8, "~")
    assert "keyword.operator.comparison" in scope(12, "%")
    last = max(i for i, ln in enumerate(text) if ln.strip())  # 1.0 * ISTYPE(O, +Type, I) = 1.0 .
    assert "variable.parameter.summation" in scope(last, "Type")
    assert "keyword.operator.relation" in scope(last, "=")
    assert "punctuation.terminator.rule" in per_char[last][text[last].rindex(".")]


def test_vsix_builds(node_modules, tmp_path):
    out = tmp_path / "pslc.vsix"
    vsce = EXT / "node_modules" / ".bin" / "vsce"
    done = subprocess.run([str(vsce), "package", "--out", str(out)], cwd=EXT, capture_output=True,
                          text=True, timeout=300, check=False)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    names = set(zipfile.ZipFile(out).namelist())
    assert {"extension/package.json", "extension/extension.js", "extension/language-configuration.json",
            "extension/syntaxes/psl-rules.tmLanguage.json"} <= names
    assert any(n.startswith("extension/node_modules/vscode-languageclient/") for n in names)
    assert not any("vscode-textmate" in n or "/@vscode/vsce/" in n for n in names)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(pytest.main([__file__, "-q"]))
