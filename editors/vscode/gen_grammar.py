"""Generate the extension's TextMate grammar from ``grammar/psl.lark``.

    python editors/vscode/gen_grammar.py > editors/vscode/syntaxes/psl-rules.tmLanguage.json

Every token pattern is the lark terminal's own regular expression (the tokens of
``pslc``'s lexer), given a TextMate scope; only strings and block comments, which
span lines, become begin/end rules. ``tests/test_vscode.py`` checks that the
committed file is this script's output, and that the grammar colours rule files
as pslc's lexer reads them.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
NAME = "psl-rules"

# terminal -> scope, in the order TextMate tries them at one position (longer
# operators before their prefixes, as the lexer's priorities order them)
SCOPES = [
    ("EXPONENT", "keyword.operator.exponent"),
    ("THEN", "keyword.operator.implication"),
    ("IMPLIEDBY", "keyword.operator.implication"),
    ("TERM_OPERATOR", "keyword.operator.comparison"),
    ("RELATION", "keyword.operator.relation"),
    ("AND", "keyword.operator.logical"),
    ("OR", "keyword.operator.logical"),
    ("NOT", "keyword.operator.negation"),
    ("MIN_MAX", "support.function.builtin"),
    ("NUMBER", "constant.numeric"),
    ("PLUS", "keyword.operator.arithmetic"),
    ("MINUS", "keyword.operator.arithmetic"),
    ("STAR", "keyword.operator.arithmetic"),
    ("SLASH", "keyword.operator.arithmetic"),
    ("DOT", "punctuation.terminator.rule"),
    ("COMMA", "punctuation.separator.comma"),
    ("COLON", "punctuation.separator.colon"),
    ("LPAR", "punctuation.section.parens.begin"),
    ("RPAR", "punctuation.section.parens.end"),
    ("LSQB", "punctuation.section.brackets.begin"),
    ("RSQB", "punctuation.section.brackets.end"),
    ("LBRACE", "punctuation.section.braces.begin"),
    ("RBRACE", "punctuation.section.braces.end"),
]
# spanning lines: begin/end rules (the lark patterns are checked to be these)
STRING_RE = r"""(?:(?s:'(\\[\\'"tnr]|[^\\'])*')|(?s:"(\\[\\'"tnr]|[^\"])*"))"""
BLOCK_RE = "\\/\\*(.|\n)*?\\*\\/"
LINE_RE = "(\\/\\/|#)[^\r\n]*"


def terminals() -> dict[str, str]:
    import lark

    sys.path.insert(0, str(ROOT))
    from pslc.syntax.grammar import grammar_text

    parser = lark.Lark(grammar_text(), parser="lalr", lexer="basic")
    return {t.name: t.pattern.to_regexp() for t in parser.terminals}


def noncapturing(regex: str) -> str:
    """``regex`` with its groups made non-capturing (so that captures number ours only)."""
    out, i, in_class = [], 0, False
    while i < len(regex):
        ch = regex[i]
        if ch == "\\":
            out.append(regex[i:i + 2])
            i += 2
            continue
        if in_class:
            in_class = ch != "]"
        elif ch == "[":
            in_class = True
        elif ch == "(" and regex[i + 1:i + 2] != "?":
            out.append("(?:")
            i += 1
            continue
        out.append(ch)
        i += 1
    return "".join(out)


def _scope(name: str) -> str:
    return f"{name}.{NAME}"


def grammar() -> dict:
    regex = terminals()
    for name, expected in (("STRING", STRING_RE), ("BLOCK_COMMENT", BLOCK_RE), ("LINE_COMMENT", LINE_RE)):
        if regex[name] != expected:
            raise SystemExit(f"gen_grammar: the lark terminal {name} changed ({regex[name]!r}); "
                             "update the begin/end rules in editors/vscode/gen_grammar.py")
    regex = {name: noncapturing(r) for name, r in regex.items()}
    ident, number = regex["IDENT"], regex["NUMBER"]
    escape = {"name": _scope("constant.character.escape"), "match": "\\\\[\\\\'\"tnr]"}
    patterns = [
        {"name": _scope("comment.line"), "match": regex["LINE_COMMENT"]},
        {"name": _scope("comment.block"), "begin": "/\\*", "end": "\\*/"},
        {"name": _scope("string.quoted.single"), "begin": "'", "end": "'", "patterns": [escape]},
        {"name": _scope("string.quoted.double"), "begin": "\"", "end": "\"", "patterns": [escape]},
        # a weight: a number before `:` (a filter's `:` follows a name, never a number)
        {"match": f"(?<![\\w.$])({number})\\s*(:)",
         "captures": {"1": {"name": _scope("constant.numeric.weight")},
                      "2": {"name": _scope("punctuation.separator.weight")}}},
        # `|X|` and a filter's `{X:` name a summation variable
        {"match": f"(\\|)\\s*({ident})\\s*(\\|)",
         "captures": {"1": {"name": _scope("keyword.operator.cardinality")},
                      "2": {"name": _scope("variable.parameter.summation")},
                      "3": {"name": _scope("keyword.operator.cardinality")}}},
        {"match": f"(\\{{)\\s*({ident})\\s*(:)",
         "captures": {"1": {"name": _scope("punctuation.section.braces.begin")},
                      "2": {"name": _scope("variable.parameter.summation")},
                      "3": {"name": _scope("punctuation.separator.colon")}}},
        # `+X` as an argument: a summation variable (a `+` before a predicate is a sum)
        {"match": f"(\\+)\\s*({ident})(?![\\w$]|\\s*\\()",
         "captures": {"1": {"name": _scope("keyword.operator.summation")},
                      "2": {"name": _scope("variable.parameter.summation")}}},
        {"name": _scope("entity.name.function.predicate"), "match": f"{ident}(?=\\s*\\()"},
        {"name": _scope("variable.other"), "match": ident},
    ]
    for name, scope in SCOPES:
        patterns.append({"name": _scope(scope), "match": regex[name]})
    return {
        "$schema": "https://raw.githubusercontent.com/martinring/tmlanguage/master/tmlanguage.json",
        "name": "PSL rules",
        "scopeName": f"source.{NAME}",
        "comment": "Generated from grammar/psl.lark by editors/vscode/gen_grammar.py; do not edit.",
        "fileTypes": ["psl"],
        "patterns": patterns,
    }


def render() -> str:
    return json.dumps(grammar(), indent=2, ensure_ascii=False) + "\n"


if __name__ == "__main__":
    sys.stdout.write(render())
