"""The parser: every construct of psl-reference.md §1, error recovery, the fast paths."""

from __future__ import annotations

import io
import logging
import sys
from pathlib import Path

import pytest

from pslc.errors import ParseError
from pslc.source import SourceFile, Span
from pslc.syntax import ast
from pslc.syntax import diagnose, lexer, shapes
from pslc.syntax import parse as P
from pslc.syntax.grammar import OPTIONS, grammar_text, parser
from pslc.syntax.parse import parse, parse_source

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))  # gen_rules, the benchmark's generator


def one(text: str) -> ast.Rule:
    program = parse(text)
    assert len(program.rules) == 1, program.rules
    return program.rules[0]


def diags(text: str) -> list:
    return parse_source(SourceFile("t.psl", text))[1]


def codes(text: str) -> list[str]:
    return [d.code for d in diags(text)]


def lits(rule) -> tuple:
    return (tuple((l.atom.predicate, l.negations) for l in rule.body),
            tuple((l.atom.predicate, l.negations) for l in rule.head))


# ---------------------------------------------------------- logical rules ----
@pytest.mark.parametrize("arrow", [">>", "->"])
def test_then_arrows(arrow):
    r = one(f"1: A(X) & B(X) {arrow} C(X) ^2")
    assert isinstance(r, ast.LogicalRule) and r.arrow == arrow and r.squared
    assert lits(r) == ((("A", 0), ("B", 0)), (("C", 0),))


@pytest.mark.parametrize("arrow", ["<<", "<-"])
def test_implied_by_is_stored_body_first(arrow):
    r = one(f"1: C(X) | D(X) {arrow} A(X) && B(X)")
    assert r.arrow == arrow
    assert lits(r) == ((("A", 0), ("B", 0)), (("C", 0), ("D", 0)))


def test_and_or_spellings():
    r = one("2: A(X) && B(X) & C(X) >> D(X) || E(X) | F(X)")
    assert [l.atom.predicate for l in r.body] == ["A", "B", "C"]
    assert [l.atom.predicate for l in r.head] == ["D", "E", "F"]


def test_bare_clauses():
    r = one("0.01: !HASCAT(A, C) ^2")
    assert r.arrow == "" and r.body == () and lits(r)[1] == (("HASCAT", 1),)
    r = one("1: ~A(X) | B(X)")
    assert lits(r) == ((), (("A", 1), ("B", 0)))


def test_stacked_negation():
    r = one("1: ~~A(X) & !!!B(X) & ~!C(X) >> ~D(X)")
    assert [l.negations for l in r.body] == [2, 3, 2] and r.head[0].negations == 1
    assert [l.negated for l in r.body] == [False, True, False]


def test_parentheses():
    r = one("1: ((Single(M)) & (Single(N))) >> (Double(M, N))")
    assert lits(r) == ((("Single", 0), ("Single", 0)), (("Double", 0),))
    r = one("1: A(X) & (B(X) & (C(X))) >> (D(X) | (E(X)))")
    assert len(r.body) == 3 and len(r.head) == 2
    r = one("1: ~(A(X)) >> B(X)")
    assert r.body[0].negations == 1


@pytest.mark.parametrize("text,code", [
    ("1: A(X) & B(X) >> C(X) & D(X)", "PSL003"),
    ("1: A(X) | B(X) >> C(X)", "PSL003"),
    ("1: A(X) & B(X)", "PSL003"),
    ("1: ~(A(X) & B(X)) >> C(X)", "PSL010"),
    ("1: A(X) >> B(X) >> C(X)", "PSL001"),
])
def test_shape_errors(text, code):
    assert code in codes(text)


def test_exponents():
    assert one("1: A(X) >> B(X) ^2").squared is True
    r = one("1: A(X) >> B(X) ^1")
    assert r.squared is False and r.exponent_span is not None
    assert one("1: A(X) >> B(X)").exponent_span is None
    assert "PSL007" in codes("1: A(X) >> B(X) ^3")
    assert "PSL007" in codes("1: A(X) >> B(X) ^ 2")
    assert "PSL013" in codes("A(X) >> B(X) ^2")


def test_hard_rules():
    r = one("A(X) >> B(X) .")
    assert r.is_hard and r.weight is None
    assert one("~Single(A) .").head[0].negations == 1
    assert "PSL002" in codes("A(X) >> B(X)")


# ---------------------------------------------------------------- numbers ----
@pytest.mark.parametrize("text,value", [
    ("1", 1.0), ("1.5", 1.5), ("3.2E-5", 3.2e-5), ("2e6", 2e6), ("5E6", 5e6),
    ("0000000001", 1.0), ("0", 0.0), ("-5.2", -5.2), ("- 5.2", -5.2), ("-1.2e6", -1.2e6),
    ("1.4E-4", 1.4e-4),
])
def test_weights(text, value):
    assert one(f"{text}: A(X) >> B(X)").weight.value == value


def test_number_lexing_rejects():
    assert "PSL008" in codes("1e+5: A(X) >> B(X)")
    assert "PSL008" in codes(".1: A(X) >> B(X)")
    assert codes("1: A(X) >> B(X) ^2 --1: C(X) >> D(X)")  # two minus signs


def test_one_dot_is_number_then_terminator():
    r = one("Single(A) = 1.")
    assert isinstance(r, ast.ArithmeticRule) and r.is_hard
    assert r.rhs[0].coefficient.value == 1.0


def test_negative_weight_after_other_rules():
    program = parse("1: A(X) >> B(X)\n-5.2: A(X) >> C(X)\n- 1: C(X) >> B(X) ^2")
    assert [r.weight.value for r in program.rules] == [1.0, -5.2, -1.0]


# -------------------------------------------------------------- constants ----
@pytest.mark.parametrize("text,value", [
    ("'bob'", "bob"), ('"bob"', "bob"), ("''", ""), ("'\\\\'", "\\"), ("'\\''", "'"),
    ('"\\""', '"'), ("'\"'", '"'), ("'a\\tb'", "a\tb"), ("'a\\nb'", "a\nb"), ("'a\\rb'", "a\rb"),
    ("'a\nb'", "a\nb"), ("'  a b  '", "  a b  "), ("'a//b#c/*d*/'", "a//b#c/*d*/"),
    ("'café 中'", "café 中"),
])
def test_quoted_constants(text, value):
    r = one(f"1: Knows(A, {text}) >> Nice(A)")
    assert r.body[0].atom.args[1] == ast.Constant(value, r.body[0].atom.args[1].span)


def test_bad_escape_and_unterminated_string():
    d = diags("1: Knows(A, 'a\\xb') >> Nice(A)")
    assert [x.code for x in d] == ["PSL005"] and "escape" in d[0].message
    assert d[0].location()[:2] == (1, 15)
    d = diags("1: Knows(A, 'ab) >> Nice(A)\n2: A(X) >> B(X)")
    assert [x.code for x in d] == ["PSL005"] and "unterminated" in d[0].message


def test_bad_character_and_unterminated_comment():
    assert codes("1: A(X) >> B(X) ;") == ["PSL004"]
    program, d = parse_source(SourceFile("t", "1: A(X) >> B(X)\n/* open ' ;\n2: C(X) >> D(X)"))
    assert [x.code for x in d] == ["PSL006"] and len(program.rules) == 1
    assert program.comments[-1].text.startswith("/* open")


# --------------------------------------------------------- special atoms ----
@pytest.mark.parametrize("spelling,canon", [
    ("==", "=="), ("!=", "!="), ("~=", "!="), ("-", "!="), ("%", "%"), ("^", "%"),
])
def test_special_atoms(spelling, canon):
    r = one(f"1: Knows(A, B) & (A {spelling} B) >> Nice(A)")
    sp = r.body[1].atom
    assert isinstance(sp, ast.SpecialAtom) and sp.op == canon
    r = one(f"1: Knows(A, B) & A{spelling}B >> Nice(A)")
    assert r.body[1].atom.op == canon


def test_special_atom_with_constants():
    sp = one("1: Knows(A, B) & 'Foo' == A >> Nice(A)").body[1].atom
    assert sp.left == ast.Constant("Foo", sp.left.span) and isinstance(sp.right, ast.Variable)


# ------------------------------------------------------------- arithmetic ----
def test_arithmetic_basics():
    r = one("1: 2 * Double(A, B) + Single(A) <= 1 ^2 {A: Single(A)}")
    assert isinstance(r, ast.ArithmeticRule) and r.relation == "<=" and r.squared
    assert [s.coefficient.value for s in r.lhs] == [2.0, 1.0]
    r = one("2 Single(A) = 1 .")
    assert r.lhs[0].coefficient.value == 2.0
    for rel in ("=", "<=", ">="):
        assert one(f"Single(A) {rel} 1 .").relation == rel


def test_summation_cardinality_min_max():
    r = one("|A| Single(+A) + @Max[1, |A|] Double(+A, B) <= @Min(2, |A|) .")
    assert isinstance(r.lhs[0].coefficient, ast.Cardinality)
    assert isinstance(r.lhs[1].coefficient, ast.MinMax) and r.lhs[1].coefficient.function == "@Max"
    assert isinstance(r.rhs[0].coefficient, ast.MinMax) and r.rhs[0].coefficient.function == "@Min"
    assert isinstance(r.lhs[0].atom.args[0], ast.SumVariable) and r.lhs[0].atom.is_summation


def test_filters_after_exponent_or_dot():
    r = one("1: Single(+A) = 1 ^2 {A: Single(A) & ~Nice(A)}")
    assert len(r.filters) == 1 and isinstance(r.filters[0].formula, ast.FilterAnd)
    r = one("Double(+A, +B) <= 1 .\n  {A: Single(A)}\n  {B: Nice(B) | Cat(B)}")
    assert [f.variable for f in r.filters] == ["A", "B"]
    assert codes("1: Single(+A) = 1 {A: Single(A)} ^2")
    assert "PSL014" in codes("1: Single(A) >> Nice(A) ^2 {A: Single(A)}")


def test_greedy_coefficient_is_the_references():
    from pslc.model.resolve import resolve

    def terms(text):
        model, d = resolve(parse(text))
        assert not d
        r = model.rules[0]
        return [t.value for t in r.terms], r.constant_value

    assert terms("1.0 + 2.0 * 3.0 * Single(A) = 99 .") == ([7.0], 99.0)
    assert terms("1.0 + 2.0 - 3.0 * Single(A) = 99 .") == ([0.0], 99.0)
    assert terms("1.0 + Single(A) = 99 .") == ([1.0], 98.0)
    assert terms("1.0 + (2.0 * 3.0 * Single(A)) = 99 .") == ([6.0], 98.0)
    assert terms("2 * 3 Single(A) = 1 .") == ([6.0], 1.0)
    assert terms("Single(A) / 2 / 2 = 1 .") == ([1.0], 1.0)
    assert terms("2 * Single(A) / 3 = 1 .")[0][0] == pytest.approx(2 / 3)
    assert terms("99 = 7 * Single(A) .") == ([-7.0], -99.0)
    assert terms("2.0 + Single(A) = Single(B) - 3.0 .") == ([1.0, -1.0], -5.0)


def test_arithmetic_errors():
    assert "PSL011" in codes("Single(A) * Nice(A) <= 1 .")
    assert "PSL011" in codes("Single(A) / Nice(A) <= 1 .")
    assert "PSL011" in codes("|A| = 1 .")
    assert "PSL011" in codes("1: A(+X) >> B(X)")
    assert "PSL011" in codes("~Single(A) = 1 .")


# ---------------------------------------------------------------- comments ----
def test_comments_anywhere():
    text = ("// header\n# another\n/* block\n comment */ 1: A(X) /* in */ & B(X) // tail\n"
            ">> C(X) # end\n ^2")
    program = parse(text)
    assert len(program.rules) == 1 and program.rules[0].squared
    assert [c.text[:2] for c in program.comments] == ["//", "# ", "/*", "/*", "//", "# "]
    assert one("1: A(X) >> B(X) // ^2").squared is False
    assert "PSL009" in codes("// only a comment\n")
    assert "PSL009" in codes("")


def test_multi_line_rules_and_spans():
    text = "0.234: ~IB(O1, 'bckgr', I) & ~IU(O1, 'pw', I)\n& ~IU(O1, 'gr', I)\n>> ~ISTYPE(O1, 'ped', I) ^2"
    r = one(text)
    assert len(r.body) == 3 and r.span == Span(0, len(text))
    a = r.head[0].atom
    assert text[a.span.start:a.span.end] == "ISTYPE(O1, 'ped', I)"
    assert text[a.name_span.start:a.name_span.end] == "ISTYPE"
    assert text[r.body[0].span.start:r.body[0].span.end] == "~IB(O1, 'bckgr', I)"


def test_paper_rules():
    path = ROOT / "rules" / "street" / "paper.psl"
    if not path.exists():
        pytest.skip("rules/street/paper.psl not there yet")
    program, d = parse_source(SourceFile(str(path), path.read_text(encoding="utf-8")))
    assert not [x for x in d if x.severity.value == "error"]
    assert len(program.rules) == 21


# ------------------------------------------------------------- recovery ----
def test_broken_rules_do_not_hide_later_errors():
    text = ("1: A(X) >> B(X) ^2\n"
            "2: A(X) B(X) >> C(X) ^2\n"       # line 2: missing operator
            "3: A(X) >> B(X) ^2\n"
            "4: A(X) >> ^2\n"                 # line 4: nothing after >>
            "5: A(X, >> B(X) ^2\n"            # line 5: broken atom
            "6: A(X) >> B(X) ^2\n"
            "7: A(X) >> B(X) ^3\n")           # line 7: bad exponent
    program, d = parse_source(SourceFile("t.psl", text))
    errors = sorted(d, key=lambda x: x.span.start)
    assert [x.location()[0] for x in errors] == [2, 4, 5, 7]
    assert [x.location()[:2] for x in errors][0] == (2, 8)
    assert [r.weight.value for r in program.rules] == [1.0, 3.0, 6.0]


def test_parse_raises_with_all_errors():
    with pytest.raises(ParseError) as e:
        parse("1: A(X) >> \n2: B(X) >> C(X) ;\n")
    assert len(e.value.diagnostics) >= 2


# ---------------------------------------------------------- fast paths ----
def test_shape_cache_gives_the_same_ast():
    """A shape parsed once and reused gives what a fresh parse gives."""
    gen = pytest.importorskip("gen_rules", reason="benchmarks/ not on the path")
    text = gen.generate(400, seed=7)
    P.clear_cache()
    first = parse_source(SourceFile("g", text))[0].rules
    second = parse_source(SourceFile("g", text))[0].rules  # every shape cached now
    assert first == second
    # rule by rule, each alone and without the cache
    for rule in first[:120]:
        P.clear_cache()
        alone = parse(text[rule.span.start:rule.span.end]).rules[0]
        assert _shifted(alone, rule.span.start) == rule


def _shifted(node, by: int):
    import dataclasses

    if isinstance(node, Span):
        return Span(node.start + by, node.end + by)
    if isinstance(node, tuple):
        return tuple(_shifted(x, by) for x in node)
    if dataclasses.is_dataclass(node):
        return dataclasses.replace(node, **{f.name: _shifted(getattr(node, f.name), by)
                                            for f in dataclasses.fields(node)})
    return node


# the skeleton checks the driver test makes (helpers of this test only)
def _count_atoms(node) -> int:
    n = 0
    stack = [node]
    while stack:
        node = stack.pop()
        if type(node) is int:
            continue
        if node[0] == shapes.ATOM_KIND:
            n += 1
        else:
            stack.extend(node[3:])
    return n


def _atoms_folded(node, shape: str, a: int) -> bool:
    stack = list(node) if node and type(node[0]) is tuple else [node]  # a tuple of rules, or one
    while stack:
        node = stack.pop()
        if type(node) is int:
            continue
        if node[0] == shapes.ATOM_KIND:
            if not (node[1] == node[2] and shape[a + node[1]] == "A"):
                return False
        else:
            stack.extend(node[3:])
    return True


def _shape_skeleton(tree, shape: str, a: int, b: int, ks, ke, toks):
    """The skeleton of a lark tree for shape positions ``a:b`` (relative to ``a``), or
    ``None`` when it does not fit the shape: what the driver must give."""
    S, E = toks.starts, toks.ends
    at_start = {S[ks[k]]: k - a for k in range(a, b)}
    at_end = {E[ke[k]]: k - a for k in range(a, b)}
    try:
        skel = tuple(shapes.skeleton(r, at_start, at_end) for r in tree.children)
    except shapes.Inconsistent:
        return None
    if sum(_count_atoms(r) for r in skel) != shape.count("A", a, b) or \
            not _atoms_folded(skel, shape, a):
        return None
    return skel


def test_driver_matches_lark_trees():
    """The LALR driver over lark's table builds the skeleton lark's own tree gives."""
    gen = pytest.importorskip("gen_rules", reason="benchmarks/ not on the path")
    text = gen.generate(300, seed=11)
    source = SourceFile("g", text)
    toks = lexer.lex(source, [], [])
    shape, ks, ke = shapes.fold_atoms(toks)
    cuts = shapes.chunk_bounds(shape, ks, toks)
    cache = shapes.ShapeCache()
    for a, b in zip(cuts, cuts[1:]):
        mine = P.parse_shape(shape[a:b], cache)
        tree, err, _ = diagnose.parse_chunk(source, toks.lark(ks[a], ke[b - 1] + 1))
        assert err is None
        assert mine == _shape_skeleton(tree, shape, a, b, ks, ke, toks)


def test_fast_and_slow_lexers_agree():
    gen = pytest.importorskip("gen_rules", reason="benchmarks/ not on the path")
    text = gen.generate(200, seed=3) + "\n/* c */ # x\n1: A(X) >> B(X) // y\n"
    spec = lexer.lex_spec()
    fast_comments, slow_comments = [], []
    fast = lexer.lex_fast(spec, text, fast_comments)
    slow = lexer.lex_slow(spec, SourceFile("t", text), [], slow_comments)
    assert fast is not None
    assert (fast.values, fast.starts, fast.ends, fast.code) == (
        slow.values, slow.starts, slow.ends, slow.code)
    assert fast_comments == slow_comments


# ------------------------------------------------------------- grammar ----
# The grammar's shift/reduce conflicts, all resolved as shift (ANTLR's greedy choice);
# see the notes at the top of grammar/psl.lark. A new conflict fails this test.
DOCUMENTED_CONFLICTS = {
    # a coefficient written next to an atom or a parenthesis: `2 A(X)`, `2 (A(X))`
    *((t, f"<{r}>") for t in ("IDENT", "LPAR") for r in (
        "number : NUMBER", "number : MINUS NUMBER", "cardinality : OR IDENT OR",
        "min_max : MIN_MAX LSQB expr COMMA expr RSQB", "min_max : MIN_MAX LPAR expr COMMA expr RPAR",
        "paren : LPAR expr RPAR")),
    # `- 5` after a sum continues the sum (a weight `-5:` starts a rule: the chunker cuts there)
    ("MINUS", "<rel : add>"), ("MINUS", "<rel : add RELATION add>"),
    # `|` after a formula continues the disjunction (a rule may start with `|X|`)
    ("OR", "<expr : disj>"), ("OR", "<expr : disj THEN disj>"), ("OR", "<expr : disj IMPLIEDBY disj>"),
}


def grammar_conflicts(text: str) -> set[tuple[str, str]]:
    import lark
    from lark import logger

    buf = io.StringIO()
    handler = logging.StreamHandler(buf)
    logger.addHandler(handler)
    level = logger.level
    logger.setLevel(logging.DEBUG)
    try:
        lark.Lark(text, cache=False, **OPTIONS)
    finally:
        logger.removeHandler(handler)
        logger.setLevel(level)
    lines = buf.getvalue().splitlines()
    out = set()
    for line, nxt in zip(lines, lines[1:]):
        if line.startswith("Shift/Reduce conflict for terminal "):
            out.add((line.split("terminal ")[1].split(":")[0].strip(), nxt.strip().lstrip("* ").strip()))
    return out


def test_grammar_conflicts_are_exactly_the_documented_ones():
    found = grammar_conflicts(grammar_text())
    assert found == DOCUMENTED_CONFLICTS, (
        f"new: {sorted(found - DOCUMENTED_CONFLICTS)}; gone: {sorted(DOCUMENTED_CONFLICTS - found)}")


def test_conflict_detection_works():
    """The check sees a conflict that is added to the grammar."""
    extra = grammar_text() + "\n?primary2: atom | atom atom\n"
    assert grammar_conflicts(extra.replace("?primary: atom\n", "?primary: atom\n        | atom atom\n")) \
        - DOCUMENTED_CONFLICTS


def test_strict_mode_also_rejects_the_grammar():
    """lark's own strict mode (which forbids any conflict) agrees that there are some."""
    import lark

    pytest.importorskip("interegular", reason="lark's strict mode needs interegular")
    with pytest.raises(lark.exceptions.GrammarError, match="Shift/Reduce"):
        lark.Lark(grammar_text(), strict=True, cache=False, **OPTIONS)


def test_parser_is_built_from_the_grammar_file():
    assert parser() is parser()
    assert "EXPONENT" in grammar_text()


# ----------------------------------------------------- rules without a separator ----
@pytest.mark.parametrize("text,kinds", [
    ("1: A(X) + B(X) = 2\nB(X) >> C(X) .\n", ["arithmetic", "logical"]),
    ("1: A(X) + B(X) <= (1 + 1)\nC(X) + B(X) <= 1 .\n", ["arithmetic", "arithmetic"]),
    ("1: A(X) + B(X) = 1 + C(X)\nD(X) >> E(X) .\n", ["arithmetic", "logical"]),
    ("1: A(X) = 2\n~B(X) >> C(X) .\n", ["arithmetic", "logical"]),
])
def test_weighted_rule_ending_in_a_number_then_an_unweighted_rule(text, kinds):
    # LALR(1) reads `2 B(X)` (a juxtaposed coefficient), which then fails; the reference
    # (ALL(*)) reads two rules, and so does pslc
    program = parse(text)
    got = ["arithmetic" if isinstance(r, ast.ArithmeticRule) else "logical" for r in program.rules]
    assert got == kinds
    assert program.rules[0].weight is not None and program.rules[1].weight is None


def test_coefficient_across_a_line_break_stays_one_rule():
    # a valid juxtaposition across the line break is one rule, as the reference reads it
    program = parse("1: A(X) + 2\nB(X) <= 1\n")
    assert len(program.rules) == 1
