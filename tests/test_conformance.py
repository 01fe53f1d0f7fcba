"""pslc's verdicts on the conformance corpus agree with the reference PSL 2.4.0.

The reference's verdicts were recorded with ``tests/fixtures/conformance/record.py``
(``../shared/tools/refpsl/refpsl.py check-batch --ground``) into
``reference_verdicts.jsonl``; this test only reads them, so it needs no Java.

The verdict compared is the reference's verdict on the *program*: a rule text is
rejected when the reference's parser rejects it, and also when the reference loads
it but then cannot ground it on toy data for a reason that is the rule's own (an
open predicate in a filter, ``|X|`` of a non-summation variable, a divisor that is
always zero, a repeated atom): pslc reports those when it reads the rule. A
grounding failure caused by the toy data (a target atom that the data does not
list) does not count.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import pytest

from pslc.model import ir
from pslc.model.resolve import resolve
from pslc.model.schema import PredicateDecl, Schema
from pslc.source import SourceFile
from pslc.syntax.parse import parse_source

HERE = Path(__file__).parent / "fixtures" / "conformance"
VERDICTS = HERE / "reference_verdicts.jsonl"
CASES = HERE / "cases.jsonl"

_DATA_ERRORS = ("not explicitly specified in the targets",)


def _records() -> list[dict]:
    if not VERDICTS.exists():  # pragma: no cover - the fixture is committed
        pytest.skip("reference_verdicts.jsonl has not been recorded")
    with VERDICTS.open(encoding="utf-8") as f:
        return [json.loads(line) for line in f if line.strip()]


RECORDS = _records() if VERDICTS.exists() else []


def schema_of(predicates: dict[str, str]) -> Schema:
    decls = {}
    for key, kind in predicates.items():
        name, arity = key.rsplit("/", 1)
        decls[name.upper()] = PredicateDecl(name=name, arity=int(arity), open=(kind == "open"))
    return Schema(predicates=decls, origin="case")


def reference_accepts(rec: dict) -> bool:
    """The reference's verdict on the program (see the module docstring)."""
    if not rec["accepted"]:
        return False
    ground = rec.get("ground")
    if not ground or ground.get("ok"):
        return True
    message = str((ground.get("error") or {}).get("message"))
    return any(s in message for s in _DATA_ERRORS)


def run(rec: dict):
    source = SourceFile("case.psl", rec["rule"])
    program, parse_diags = parse_source(source)
    model, resolve_diags = resolve(program, schema_of(rec.get("predicates", {})))
    return source, model, parse_diags + resolve_diags


def test_corpus_is_complete():
    """Every case has a recorded verdict, in the same order, and the corpus is big enough."""
    cases = [json.loads(line) for line in CASES.open(encoding="utf-8") if line.strip()]
    assert [c["id"] for c in cases] == [r["id"] for r in RECORDS]
    assert [c["rule"] for c in cases] == [r["rule"] for r in RECORDS]
    assert len(RECORDS) >= 150
    assert sum(not reference_accepts(r) for r in RECORDS) >= 50


@pytest.mark.parametrize("rec", RECORDS, ids=[r["id"] for r in RECORDS])
def test_verdict(rec):
    source, model, diags = run(rec)
    errors = [d for d in diags if d.severity.value == "error"]
    expected = reference_accepts(rec)
    assert (not errors) == expected, (
        f"reference {'accepts' if expected else 'rejects'}: "
        f"{rec['reference_form'] if expected else rec['error']}\n"
        f"pslc: {[d.one_line() for d in errors]}")
    for d in errors:  # every rejection points into the text
        assert d.source is source and d.span is not None, d.one_line()
        assert 0 <= d.span.start <= d.span.end <= len(source.text), d.one_line()
    if expected:
        assert len(model.rules) == rec["rules_kept"], rec["reference_rules"]
        if rec.get("duplicates_dropped") is not None:
            assert len(model.duplicates) == rec["duplicates_dropped"]
        _compare_arithmetic(rec, model)


# ------------------------------------------------------- ground-rule counts ----
TOY_CONSTANTS = ("a", "b", "c")  # refpsl check-batch --ground's toy data (refpsl.py, toy_rows)
TOY_VALUES = (0.9, 0.4, 1.0, 0.7, 0.0, 0.6)


def toy_database(predicates: dict[str, str]):
    """Every arity-tuple over a, b, c: closed predicates observed with the values cycling, open
    ones as targets (the data the reference grounded each case on)."""
    import itertools

    from pslc.data.database import ObjectDatabase

    db = ObjectDatabase()
    for key, kind in sorted(predicates.items()):
        name, arity = key.rsplit("/", 1)
        rows = list(itertools.product(TOY_CONSTANTS, repeat=int(arity)))
        if kind == "open":
            db.add_targets(name, rows)
        else:
            db.add_observations(name, rows, [TOY_VALUES[i % len(TOY_VALUES)] for i in range(len(rows))])
    return db


GROUNDED = [r for r in RECORDS if r["accepted"] and (r.get("ground") or {}).get("ok")]


@pytest.mark.parametrize("rec", GROUNDED, ids=[r["id"] for r in GROUNDED])
def test_ground_count(rec):
    """pslc counts the ground rules of the toy data as the reference does (issue 12 §5)."""
    from pslc.ground.grounder import GroundConfig, ground

    _, model, diags = run(rec)
    if any(d.severity.value == "error" for d in diags):
        pytest.skip("rejected (test_verdict checks why)")
    prog = ground(model, toy_database(rec.get("predicates", {})), GroundConfig(missing_targets="drop"))
    assert int(prog.ground_counts().sum()) == rec["ground"]["ground_rules"]


def test_ground_counts_cover_the_kinds():
    ids = {r["id"] for r in GROUNDED}
    for kind in ("const-", "count-taut", "count-w-", "weight-"):
        assert sum(i.startswith(kind) for i in ids) >= 2, kind


# ------------------------------------------------ the reference's printed form ----
def _split_top(text: str, sep: str) -> list[str]:
    """Split at ``sep`` outside brackets and quotes."""
    out, depth, i, start, quote = [], 0, 0, 0, None
    while i < len(text):
        ch = text[i]
        if quote:
            if ch == "\\":
                i += 2
                continue
            if ch == quote:
                quote = None
        elif ch in "'\"":
            quote = ch
        elif ch in "([":
            depth += 1
        elif ch in ")]":
            depth -= 1
        elif depth == 0 and text.startswith(sep, i):
            out.append(text[start:i])
            i += len(sep)
            start = i
            continue
        i += 1
    out.append(text[start:])
    return out


_WEIGHT = re.compile(r"^-?[0-9.]+(?:E-?[0-9]+)?: ")


def parse_reference_arithmetic(form: str):
    """``([(coefficient, atom text)], comparator, constant)`` of a printed arithmetic rule."""
    form = _WEIGHT.sub("", form)
    form = _split_top(form, "   {")[0].strip()
    for tail in (" ^2", " ."):
        if form.endswith(tail):
            form = form[: -len(tail)]
    for op in (" <= ", " >= ", " = "):
        parts = _split_top(form, op)
        if len(parts) == 2:
            lhs, rhs = parts
            break
    else:  # pragma: no cover - the reference always prints one comparator
        raise AssertionError(form)
    terms = []
    for term in _split_top(lhs, " + "):
        coef, atom = _split_top(term, " * ", )[0], " * ".join(_split_top(term, " * ")[1:])
        terms.append((coef.strip(), atom.strip()))
    return terms, op.strip(), rhs.strip()


def _number(text: str) -> float | None:
    try:
        return float(text)
    except ValueError:
        return None


def _close(a: float, b: float) -> bool:  # the reference computes in float32
    return math.isclose(a, b, rel_tol=1e-6, abs_tol=1e-6)


def _predicate_of(atom_text: str) -> str:
    if atom_text.startswith("("):
        m = re.search(r" (==|!=|%) ", atom_text)
        return m.group(1) if m else atom_text
    return atom_text.split("(", 1)[0]


def _compare_arithmetic(rec: dict, model: ir.Model) -> None:
    ours = [r for r in model.rules if isinstance(r, ir.ArithmeticRule)]
    theirs = [f for f, cls in zip(rec["reference_rules"], rec.get("rule_classes", []))
              if "Arithmetic" in cls]
    assert len(ours) == len(theirs)
    names = {p.id: p.name for p in model.predicates}
    for rule, form in zip(ours, theirs):
        terms, comparator, constant = parse_reference_arithmetic(form)
        assert rule.comparator == comparator, form
        assert len(rule.terms) == len(terms), form
        for term, (coef, atom) in zip(rule.terms, terms):
            pred = term.atom.special if term.atom.is_special else names[term.atom.predicate]
            assert pred == _predicate_of(atom), form
            value = _number(coef)
            if value is not None:
                assert term.value is not None and _close(term.value, value), (form, term.value)
            else:
                assert term.value is None, (form, term.value)
        value = _number(constant)
        if value is not None:
            assert rule.constant_value is not None and _close(rule.constant_value, value), (
                form, rule.constant_value)
        else:
            assert rule.constant_value is None, form


def test_reference_form_parser():
    terms, op, const = parse_reference_arithmetic(
        "2.5: 1.0 * DOUBLE(+A, B) + -1.0 * SINGLE(B) <= (1.0 + (2.0 * |A|)) ^2   {A : ( SINGLE(A) & NICE(A) )}")
    assert terms == [("1.0", "DOUBLE(+A, B)"), ("-1.0", "SINGLE(B)")]
    assert op == "<=" and const == "(1.0 + (2.0 * |A|))"
    terms, op, const = parse_reference_arithmetic("1.0 * (A != B) + @Max[|A|, 0.0] * S(+A) = 1.0 .")
    assert terms == [("1.0", "(A != B)"), ("@Max[|A|, 0.0]", "S(+A)")] and const == "1.0"
