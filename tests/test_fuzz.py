"""Property-based robustness: 10,000 mutated rule texts (4 tests of 2,500 examples).

Mutations of the paper's rules and of the conformance corpus (characters and
tokens deleted, inserted, duplicated and swapped) never raise out of
``parse_source`` + ``resolve``, and every problem is a diagnostic with a
position inside the text.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pslc.model.resolve import resolve
from pslc.model.schema import PredicateDecl, Schema
from pslc.source import SourceFile
from pslc.syntax.parse import parse_source

ROOT = Path(__file__).resolve().parents[1]

PAPER = """\
0.768: INTERSECTIONUNDER(O1, 'r', I) >> ISTYPE(O1, 'ped', I) ^2
3.2E-5: INTERSECTIONBEHIND(O1, 'bckgr', I) >> ISTYPE(O1, 'ped', I) ^2
0.234: ~INTERSECTIONBEHIND(O1, 'bckgr', I) & ~INTERSECTIONUNDER(O1, 'pw', I)
& ~INTERSECTIONUNDER(O1, 'gr', I) & ~INTERSECTIONUNDER(O1, 'r', I)
>> ~ISTYPE(O1, 'ped', I) ^2
0.372: (O1 % O2) & DISTANCE(O1, O2, I) & ISTYPE(O2, 'ped', I)
>> ISTYPE(O1, 'ped', I) ^2
0.542: HASCOLOR(O3, 'white', I) & HASCOLOR(O3, 'blue', I) >> ISTYPE(O3, 'tr_sign', I) ^2
0.476: ~INTERSECTIONBEHIND(O3, 'bckgr', I) >> ~ISTYPE(O3, 'tr_sign', I) ^2
1.0 * ISTYPE(O, +Type, I) = 1.0 .
"""


def _bases() -> list[str]:
    out = [r for r in PAPER.split("\n") if r.strip()]
    out += [PAPER] + PAPER.split("\n\n")
    paper = ROOT / "rules" / "street" / "paper.psl"
    if paper.exists():
        out.append(paper.read_text(encoding="utf-8"))
    cases = ROOT / "tests" / "fixtures" / "conformance" / "cases.jsonl"
    if cases.exists():
        out += [json.loads(line)["rule"] for line in cases.open(encoding="utf-8") if line.strip()]
    return out


BASES = _bases()
SCHEMA = Schema(predicates={n: PredicateDecl(name=n, arity=a, open=o) for n, a, o in [
    ("INTERSECTIONUNDER", 3, False), ("INTERSECTIONBEHIND", 3, False), ("DISTANCE", 3, False),
    ("HASCOLOR", 3, False), ("ISTYPE", 3, True), ("SINGLE", 1, False), ("DOUBLE", 2, False),
    ("NICE", 1, False), ("KNOWS", 2, False), ("CAT", 1, False)]}, origin="fuzz")
CHARS = list("()[]{},.:;&|~!^%=<>+-*/@#'\"\\ \n\t0129eEAXx_$") + ["\x00", "é", "\u2028"]
TOKENS = ["&", "&&", "|", "||", ">>", "->", "<<", "<-", "~", "!", "^2", "^1", "^", "==", "!=", "~=",
          "%", "=", "<=", ">=", "+", "-", "*", "/", ".", ":", ",", "(", ")", "{", "}", "[", "]",
          "@Max", "@Min", "|X|", "1", "0.5", "3.2E-5", "1e+5", ".1", "'c'", '"d"', "'", "A", "+A",
          "Single(A)", "ISTYPE(O1, 'ped', I)", "//", "#", "/*", "*/", "\n", "0.1:"]
_TOKEN_RE = re.compile(r"\s+|'(?:\\.|[^\\'])*'|\"(?:\\.|[^\\\"])*\"|[A-Za-z_$][\w$]*|\d+(?:\.\d+)?|.", re.S)

# one mutation: (operation, position in [0, 1), argument)
MUTATION = st.tuples(st.sampled_from(["del", "ins", "dup", "swap"]),
                     st.floats(0, 1, exclude_max=True, allow_nan=False), st.integers(0, 10_000))
EXAMPLES = settings(max_examples=2500, deadline=None, database=None, derandomize=True,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


def mutate_chars(text: str, ops) -> str:
    for op, where, arg in ops:
        n = len(text)
        i = int(where * (n + 1)) if op == "ins" else int(where * n) if n else 0
        if op == "ins":
            text = text[:i] + CHARS[arg % len(CHARS)] + text[i:]
        elif n == 0:
            continue
        elif op == "del":
            text = text[:i] + text[i + 1:]
        elif op == "dup":
            text = text[:i] + text[i] + text[i:]
        elif i + 1 < n:
            text = text[:i] + text[i + 1] + text[i] + text[i + 2:]
    return text


def mutate_tokens(text: str, ops) -> str:
    toks = _TOKEN_RE.findall(text)
    for op, where, arg in ops:
        n = len(toks)
        i = int(where * (n + 1)) if op == "ins" else int(where * n) if n else 0
        if op == "ins":
            toks.insert(i, TOKENS[arg % len(TOKENS)])
        elif n == 0:
            continue
        elif op == "del":
            del toks[i]
        elif op == "dup":
            toks.insert(i, toks[i])
        elif i + 1 < n:
            toks[i], toks[i + 1] = toks[i + 1], toks[i]
    return "".join(toks)


def check(text: str) -> None:
    source = SourceFile("fuzz.psl", text)
    program, diags = parse_source(source)
    for schema in (SCHEMA, None):
        model, more = resolve(program, schema)
        for d in diags + more:
            assert d.source is source and d.span is not None, d
            assert 0 <= d.span.start <= d.span.end <= len(text), (d.one_line(), d.span, len(text))
            d.location()
            for lab in d.labels:
                assert 0 <= lab.span.start <= lab.span.end <= len(text)
        assert len(model.rules) + len(model.duplicates) >= len(program.rules) - len(more)


@EXAMPLES
@given(st.sampled_from(BASES), st.lists(MUTATION, min_size=1, max_size=3))
def test_character_mutations(base, ops):
    check(mutate_chars(base, ops))


@EXAMPLES
@given(st.sampled_from(BASES), st.lists(MUTATION, min_size=1, max_size=4))
def test_token_mutations(base, ops):
    check(mutate_tokens(base, ops))


@EXAMPLES
@given(st.lists(st.sampled_from(BASES), min_size=2, max_size=4),
       st.lists(MUTATION, min_size=1, max_size=3), st.booleans())
def test_mutated_multi_rule_files(parts, ops, by_token):
    text = "\n".join(parts)
    check(mutate_tokens(text, ops) if by_token else mutate_chars(text, ops))


@EXAMPLES
@given(st.sampled_from(BASES), st.sampled_from(BASES), st.floats(0, 1), st.floats(0, 1))
def test_spliced_rules(a, b, x, y):
    """The head of one rule glued to the tail of another."""
    check(a[: int(x * len(a))] + b[int(y * len(b)):])
