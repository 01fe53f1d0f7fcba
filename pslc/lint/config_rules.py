"""Rule files that are PSL 2.4 runtime configs (issue 12 §7).

linqs/psl-examples keeps each model's rules inline in its runtime config
(``"rules": ["1.0: HasCat(A, C) & Link(A, B) >> HasCat(B, C) ^2", ...]``, JSON with ``#``/``//``
comments and trailing commas, or YAML). ``pslc lint CONFIG.json`` checks those rules with the
config's declarations (its data files are not read), and every diagnostic points into the
config file itself: each rule string is parsed in a *shadow* of the file — the same text with
everything but that string's content blanked, newlines kept — so offsets, lines and columns are
the file's. ``pslc fmt CONFIG.json`` rewrites the rule strings in place, leaving every other
byte of the file as it was.

A string with escapes (``\\"``, ``\\u00e9``) decodes shorter than it is written: its text is
placed at its first character and padded, so positions after the first escape are a few
columns early (still on the right string).
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass, replace
from pathlib import Path

from pslc.diagnostics import Diagnostic
from pslc.source import SourceFile, Span

CONFIG_SUFFIXES = (".json", ".yaml", ".yml")

_TOKEN = re.compile(r'''"(?:[^"\\\n]|\\.)*"|'(?:[^'\\\n]|\\.)*'|//[^\n]*|#[^\n]*|/\*.*?\*/|\s+'''
                    r'''|[{}\[\]:,]|[^\s{}\[\]:,"'/#]+|.''', re.DOTALL)


@dataclass(frozen=True)
class RuleString:
    """One rule string of a config: its value, where its content is in the file, its quoting."""

    value: str
    start: int  # the content's first character (after the opening quote)
    end: int  # after the content's last character (before the closing quote)
    quote: str  # '"', "'", or "" (a plain or block YAML scalar)


@dataclass(frozen=True)
class ConfigRules:
    """What a config's top-level ``rules`` holds: inline strings, a path, or nothing usable."""

    strings: tuple[RuleString, ...] | None = None
    path: str | None = None
    offset: int | None = None  # where ``rules`` is written


def is_config(path: str) -> bool:
    return Path(path).suffix.lower() in CONFIG_SUFFIXES


# ------------------------------------------------------------------ locating ----
def _decode_json_string(tok: str) -> str:
    if tok[0] == "'":  # the reference's lenient JSON: single quotes
        body, out, i = tok[1:-1], [], 0
        while i < len(body):
            if body[i] == "\\" and i + 1 < len(body) and body[i + 1] == "'":
                out.append("'")
                i += 2
                continue
            out.append('\\"' if body[i] == '"' else body[i])
            i += 1
        tok = '"' + "".join(out) + '"'
    return json.loads(tok)


def _json_tokens(text: str):
    for m in _TOKEN.finditer(text):
        tok = m.group(0)
        if tok[0].isspace() or tok.startswith(("//", "#", "/*")):
            continue
        yield tok, m.start()


def _json_rules(text: str) -> ConfigRules:
    """The top-level ``rules`` of lenient JSON text (only the structure around it is read)."""
    tokens = list(_json_tokens(text))
    depth, i, n = 0, 0, len(tokens)
    while i < n:
        tok, pos = tokens[i]
        if tok in "{[":
            depth += 1
        elif tok in "}]":
            depth -= 1
        elif depth == 1 and tok[0] in "\"'" and i + 2 < n and tokens[i + 1][0] == ":":
            try:
                key = _decode_json_string(tok)
            except ValueError:
                key = None
            if key == "rules":
                return _json_rules_value(tokens, i + 2, pos)
        i += 1
    return ConfigRules()


def _json_rules_value(tokens, i: int, key_pos: int) -> ConfigRules:
    tok, pos = tokens[i]
    if tok[0] in "\"'":
        return ConfigRules(path=_decode_json_string(tok), offset=pos)
    if tok != "[":
        return ConfigRules(offset=key_pos)
    out = []
    for tok, pos in tokens[i + 1:]:
        if tok == "]":
            return ConfigRules(strings=tuple(out), offset=key_pos)
        if tok == ",":
            continue
        if tok[0] not in "\"'" or len(tok) < 2:
            return ConfigRules(offset=key_pos)  # not a list of strings
        out.append(RuleString(_decode_json_string(tok), pos + 1, pos + len(tok) - 1, tok[0]))
    return ConfigRules(offset=key_pos)


def _yaml_rules(text: str) -> ConfigRules:
    import yaml

    root = yaml.compose(text, Loader=yaml.SafeLoader)
    if not isinstance(root, yaml.MappingNode):
        return ConfigRules()
    for key, value in root.value:
        if not (isinstance(key, yaml.ScalarNode) and key.value == "rules"):
            continue
        if isinstance(value, yaml.ScalarNode):
            return ConfigRules(path=value.value, offset=value.start_mark.index)
        if not isinstance(value, yaml.SequenceNode) or not all(
                isinstance(v, yaml.ScalarNode) for v in value.value):
            return ConfigRules(offset=key.start_mark.index)
        out = []
        for v in value.value:
            s, e = v.start_mark.index, v.end_mark.index
            quote = v.style if v.style in ("'", '"') else ""
            if quote:
                s, e = s + 1, e - 1
            out.append(RuleString(v.value, s, e, quote))
        return ConfigRules(strings=tuple(out), offset=key.start_mark.index)
    return ConfigRules()


def config_rules(text: str, path: str) -> ConfigRules:
    """Locate the top-level ``rules`` of a config's text (JSON for ``.json``, else YAML)."""
    if Path(path).suffix.lower() == ".json":
        return _json_rules(text)
    return _yaml_rules(text)


def shadow(text: str, rules, blank: str | None = None) -> str:
    """``text`` with everything blanked (newlines kept) except the given rules' contents
    (``blank``: ``text`` already blanked, to reuse it for many rules)."""
    out = blank if blank is not None else _BLANK.sub(" ", text)
    for r in rules:
        width = r.end - r.start
        value = r.value[:width]
        out = out[:r.start] + value + " " * (width - len(value)) + out[r.end:]
    return out


_BLANK = re.compile(r"[^\n]")


# ------------------------------------------------------------------- linting ----
def _read(path: str) -> tuple[SourceFile | None, object, list[Diagnostic]]:
    """The config's text (as a source file) and its parsed form, or the diagnostics why not."""
    from pslc.data.config import SpecError, looks_like_data_file, read_structured

    try:
        raw, text, _ = read_structured(Path(path))
    except SpecError as e:
        return None, None, list(e.diagnostics)
    source = SourceFile(path, text.replace("\r\n", "\n"))
    if not isinstance(raw, dict) or looks_like_data_file(raw):
        return source, raw, [Diagnostic(
            "PSL401", f"`{path}` is not a PSL 2.4 runtime config with `rules`", path=path,
            help="lint the .psl rule file itself (a PSL 2.3 .data file holds no rules); pass this file "
                 "as `--schema` for its declarations")]
    return source, raw, []


def rules_file(path: str) -> str | None:
    """The rule file a config's ``rules`` names (relative to the config), if it names one."""
    source, _, diags = _read(path)
    if diags:
        return None
    found = config_rules(source.text, path)
    return str(Path(path).parent / found.path) if found.path is not None else None


def lint_config(path: str, schema=None, config=None) -> list[Diagnostic]:
    """Lint the inline rule strings of a runtime config (positions in the config), with the
    declarations of ``schema`` or else of the config itself. (A config whose ``rules`` names a
    file: lint that file, :func:`rules_file`.)"""
    from pslc.lint import lint_model

    source, _, diags = _read(path)
    if diags:
        return diags
    found = config_rules(source.text, path)
    if found.strings is None:
        line = source.line_col(found.offset)[0] if found.offset is not None else None
        return [Diagnostic("PSL401", "the config has no `rules` to check" if found.offset is None else
                           "`rules` must be a path to a .psl file or a list of rule strings"
                           if found.path is None else "`rules` names a rule file: lint that file",
                           path=path, line=line,
                           help='"rules": "model.psl"  or  "rules": ["1.0: A(X) >> B(X) ^2"]')]
    fe, diags = _front_end(path, schema, source, found.strings, program_in_shadow=True)
    if fe is None:
        return diags
    out = lint_model(fe.model, diags, config, schema=fe.declarations)
    return [_in_file(d, source) for d in out]


def config_model(path: str, schema=None):
    """The model of a config's inline rule strings, for the commands that run it: positions in
    the config file, declarations from ``schema`` or else the config (``(model, diagnostics)``;
    ``model`` is ``None`` when ``rules`` is not a list of strings)."""
    source, _, diags = _read(path)
    if diags:
        return None, diags
    found = config_rules(source.text, path)
    if found.strings is None:
        return None, []
    fe, diags = _front_end(path, schema, source, found.strings, program_in_shadow=False)
    if fe is None:
        return None, diags
    return fe.model, [_in_file(d, source) for d in diags]


def _front_end(path: str, schema, source: SourceFile, strings, *, program_in_shadow: bool):
    """The rule strings through the one front end (:func:`pslc.front.front_end`), parsed in
    place (:func:`_parse_strings`), with the declarations of ``schema`` or else of the config:
    ``(front end, diagnostics)``, or ``(None, diagnostics)`` when the declarations cannot be
    read. ``program_in_shadow``: the program's source is the shadow text (lint) rather than
    the config's (the commands that run it)."""
    from pslc.front import front_end, resolve_schema
    from pslc.syntax.ast import Program

    decls, diags = resolve_schema(schema if schema is not None else path, None)
    if diags:
        return None, diags
    blank = _BLANK.sub(" ", source.text)
    whole = SourceFile(path, shadow(source.text, strings, blank))

    def parse(src: SourceFile):
        rules, comments, diags, spaced = _parse_strings(path, source.text, strings, src, blank)
        return Program(tuple(rules), tuple(comments), src if program_in_shadow else source, tuple(spaced)), diags

    fe = front_end(whole, schema=decls, find=False, parse=parse)
    return fe, fe.diagnostics + _split_filters(fe.model, strings, whole if program_in_shadow else source)


def _parse_strings(path: str, text: str, strings, whole: SourceFile, blank: str):
    """Parse every rule string: all at once (linear in the file), then on its own each string
    that did not come out as exactly one rule of its own or that has a diagnostic."""
    from bisect import bisect_right

    from pslc.syntax.parse import parse_source

    program, diags = parse_source(whole)
    starts = [r.start for r in strings]

    def owner(span) -> int | None:
        k = bisect_right(starts, span.start) - 1
        return k if k >= 0 and span.start < strings[k].end + 1 and span.end <= strings[k].end else None

    per = [[] for _ in strings]
    redo = set()
    for rule in program.rules:
        k = owner(rule.span)
        if k is None:  # a rule across two strings: parse every string it touches alone
            lo = max(bisect_right(starts, rule.span.start) - 1, 0)
            redo.update(range(lo, bisect_right(starts, rule.span.end - 1)))
        else:
            per[k].append(rule)
    redo.update(k for k, found in enumerate(per) if len(found) != 1)
    for d in diags:
        k = owner(d.span) if d.span is not None else None
        if k is not None:
            redo.add(k)
    rules, out, spaced = [], [], set(program.spaced)
    for k, r in enumerate(strings):
        if k not in redo:
            rules.extend(per[k])
            continue
        alone, d = parse_source(SourceFile(path, shadow(text, [r], blank)))
        rules.extend(alone.rules)
        out.extend(d)
        spaced.update(alone.spaced)
        if len(alone.rules) > 1 and not d:
            out.append(_one_rule_each(whole, r, f"holds {len(alone.rules)} rules"))
    rules.sort(key=lambda rule: rule.span.start)
    return rules, list(program.comments), out, sorted(spaced, key=lambda s: s.start)


def _one_rule_each(whole: SourceFile, r: RuleString, what: str) -> Diagnostic:
    return Diagnostic("PSL401", f"a rule string of the config {what}", source=whole, span=Span(r.start, r.end),
                      label="one rule per string",
                      help="the reference reads each string of `rules` as exactly one rule (`Expected 1 "
                           "rule, found 2`); give each rule its own string, and a filter with `|` one rule "
                           "per disjunct")


def _split_filters(model, strings, whole: SourceFile) -> list[Diagnostic]:
    """A disjunctive filter makes one rule per disjunct: the reference's loadRule refuses it."""
    from bisect import bisect_right

    starts = [r.start for r in strings]
    seen, out = set(), []
    for rule in model.rules:
        if getattr(rule, "split_of", None) is None or rule.split_of in seen:
            continue
        seen.add(rule.split_of)
        k = bisect_right(starts, rule.span.start) - 1
        if k >= 0:
            n = sum(1 for x in model.rules if getattr(x, "split_of", None) == rule.split_of)
            out.append(_one_rule_each(whole, strings[k], f"splits into {n} rules (a filter with `|`)"))
    return out


def _in_file(d: Diagnostic, source: SourceFile) -> Diagnostic:
    """The diagnostic on the config's own text (same offsets), so excerpts show the file."""
    if d.source is None or d.source.name != source.name:
        return d
    return replace(d, source=source)


# ---------------------------------------------------------------- formatting ----
def format_config(path: str, text: str) -> tuple[str | None, list[Diagnostic]]:
    """The config's text with every inline rule string in the canonical form (one line each);
    everything else byte for byte as it was. ``None`` and the diagnostics when a rule has
    syntax errors or the config has no inline rules."""
    import yaml

    from pslc.errors import ParseError
    from pslc.syntax.unparse import format_text

    try:
        found = config_rules(text, path)
    except yaml.YAMLError as e:  # a damaged YAML config: where it breaks
        mark = getattr(e, "problem_mark", None)
        return None, [Diagnostic("PSL401", f"invalid YAML: {getattr(e, 'problem', None) or e}", path=path,
                                 line=mark.line + 1 if mark is not None else None,
                                 column=mark.column + 1 if mark is not None else None)]
    if found.strings is None:
        where = "names a rule file: format that file" if found.path is not None else "has no inline `rules`"
        return None, [Diagnostic("PSL401", f"`{path}` {where}; `pslc fmt` formats .psl files and the "
                                           "inline rule strings of runtime configs", path=path)]
    pieces, at, errors = [], 0, []
    for r in found.strings:
        try:
            new = format_text(r.value, path, 1000).strip()
        except ParseError:  # the same errors, positioned in the config
            errors.extend(_in_file(d, SourceFile(path, text)) for d in _parse_errors(path, text, r))
            continue
        if new == r.value:
            continue
        pieces.append(text[at:r.start - (1 if r.quote else 0)])
        pieces.append(_quoted(new, r.quote))
        at = r.end + (1 if r.quote else 0)
    if errors:
        return None, errors
    pieces.append(text[at:])
    return "".join(pieces), []


def _parse_errors(path: str, text: str, r: RuleString) -> list[Diagnostic]:
    from pslc.syntax.parse import parse_source

    _, diags = parse_source(SourceFile(path, shadow(text, [r])))
    return [d for d in diags if d.severity.value == "error"]


def _quoted(value: str, quote: str) -> str:
    """A JSON string, which is also a YAML double-quoted scalar (whatever the quoting was)."""
    return json.dumps(value, ensure_ascii=False)
