"""Property-based hostile input through the command line (reliability round 3).

Generated schema files (TOML, JSON, YAML: names, arities, argument lists, `open`,
domains, `partition_by`, of every type), rule files (atoms over those predicates, weights
from `nan` to `1e400`, every operator) and data folders (fields with unicode, quotes, CR,
NUL; values from `nan` to `-0`; rows too short and too long), cut and with junk added, are
run through `pslc lint`, `pslc fmt --check`, `pslc infer` (in memory and `--stream`) and
`pslc audit`, in-process. Each run ends in a result or a diagnostic with a code: exit 0 or 1,
never "internal error" (exit 2), never a traceback, never an exception out of `main`.

Fixed seeds (`derandomize=True`), step budgets (`--max-ground-rules`), no timing asserts;
about 20 s in all. The wide pass (every command and option, bad paths, damaged files) is
tests/hostile_cli.py, run by hand.
"""

from __future__ import annotations

import contextlib
import io
import json
import shutil
import tempfile
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pslc.cli import main

SETTINGS = settings(deadline=None, database=None, derandomize=True,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                           HealthCheck.filter_too_much])

NAMES = ["Knows", "LIVES", "t", "Type", "A", "B_2", "Ünï", "", "1x", "a b", "Knows"]
ARGS = ["p", "q", "image", "obj", "", "é", "0", "1", "p"]
ODD = [None, True, 0, -1, 2000, 1.5, "x", "", [], {}, ["a"], {"a": 1}, "nan", [1, 2], {"p": ["c"]}]


@st.composite
def schemas(draw):
    """A schema as a mapping, values of every type."""
    preds = {}
    for name in draw(st.lists(st.sampled_from(NAMES), max_size=4)):
        body = {}
        if draw(st.booleans()):
            body["args"] = draw(st.one_of(st.lists(st.sampled_from(ARGS), max_size=4), st.sampled_from(ODD)))
        if draw(st.booleans()):
            body["arity"] = draw(st.one_of(st.integers(-2, 4), st.sampled_from(ODD)))
        if draw(st.booleans()):
            body["open"] = draw(st.one_of(st.booleans(), st.sampled_from(ODD)))
        if draw(st.integers(0, 3)) == 0:
            body["domains"] = draw(st.one_of(
                st.dictionaries(st.sampled_from(ARGS), st.lists(st.sampled_from(["c", "d", "é", ""]), max_size=3),
                                max_size=2), st.sampled_from(ODD)))
        if draw(st.integers(0, 5)) == 0:
            body = draw(st.sampled_from(ODD))
        preds[name] = body
    doc = {"predicates": preds}
    if draw(st.integers(0, 6)) == 0:
        doc["predicates"] = draw(st.sampled_from(ODD))
    if draw(st.booleans()):
        doc["partition_by"] = draw(st.one_of(st.sampled_from(ARGS), st.sampled_from(ODD)))
    return doc


def _toml_value(v) -> str:
    if v is None:
        return '""'
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    return "{ " + ", ".join(f"{json.dumps(str(k))} = {_toml_value(x)}" for k, x in v.items()) + " }"


def to_toml(doc: dict) -> str:
    lines = []
    if "partition_by" in doc:
        lines.append(f"partition_by = {_toml_value(doc['partition_by'])}")
    preds = doc["predicates"]
    if not isinstance(preds, dict):
        lines.append(f"predicates = {_toml_value(preds)}")
        return "\n".join(lines) + "\n"
    for name, body in preds.items():
        if isinstance(body, dict):
            lines.append(f"\n[predicates.{json.dumps(name)}]")
            lines += [f"{k} = {_toml_value(v)}" for k, v in body.items()]
        else:
            lines.append(f"\n[predicates]\n{json.dumps(name)} = {_toml_value(body)}")
    return "\n".join(lines) + "\n"


VARS = ["X", "Y", "I", "_", "Ä"]
CONSTS = ["'c'", "'d'", '"e"', "'é'", "''", "'a\\'b'"]
WEIGHTS = ["1", "0.5", "0", "-1", "nan", "inf", "1e400", "1e-400", "3.2E-5", "1e300", ".5", "١"]


@st.composite
def atoms(draw):
    name = draw(st.sampled_from(NAMES[:7]))
    n = draw(st.integers(0, 3))
    args = [draw(st.one_of(st.sampled_from(VARS), st.sampled_from(CONSTS), st.just("+X"))) for _ in range(n)]
    neg = draw(st.sampled_from(["", "", "~", "!"]))
    return f"{neg}{name}({', '.join(args)})"


@st.composite
def rule_texts(draw):
    rules = []
    for _ in range(draw(st.integers(1, 4))):
        kind = draw(st.integers(0, 3))
        body = draw(st.lists(atoms(), min_size=1, max_size=3))
        w = draw(st.sampled_from(WEIGHTS))
        if kind == 0:
            rules.append(f"{w}: {' & '.join(body)} >> {draw(atoms())}" + draw(st.sampled_from(["", " ^2", " ^3"])))
        elif kind == 1:
            rules.append(f"{' & '.join(body)} >> {draw(atoms())} .")
        elif kind == 2:
            op = draw(st.sampled_from(["=", "<=", ">="]))
            rules.append(f"{w}: {' + '.join(body)} {op} {draw(st.sampled_from(['1', '0.5', '-1', 'nan']))}"
                         + draw(st.sampled_from([" .", " ^2", "", " . {X: A(X)}"])))
        else:
            rules.append(f"{w}: {draw(atoms())}" + draw(st.sampled_from(["", " ^2"])))
    sep = draw(st.sampled_from(["\n", "\r\n", "\r", "\n\n"]))
    return sep.join(rules) + draw(st.sampled_from(["", "\n", "// c", "\x00", "\ufeff"]))


FIELDS = ["c", "d", "é", "a b", '"q"', "x\r", "", "𝔸", "'", "\\", "y" * 50]
VALUES = ["", "1", "0", "0.5", "nan", "inf", "-0", "1e400", "2", "-1", "x", "0x1"]


@st.composite
def data_folders(draw):
    """{file name: text} of a TSV data folder."""
    files = {}
    for _ in range(draw(st.integers(0, 4))):
        name = draw(st.sampled_from(NAMES[:7])).lower()
        kind = draw(st.sampled_from(["obs", "targets", "truth", "obs"]))
        n_args = draw(st.integers(1, 3))
        rows = []
        for _ in range(draw(st.integers(0, 5))):
            row = [draw(st.sampled_from(FIELDS)) for _ in range(n_args + draw(st.integers(-1, 1)))]
            if kind != "targets" or draw(st.integers(0, 4)) == 0:
                row.append(draw(st.sampled_from(VALUES)))
            rows.append("\t".join(row))
        end = draw(st.sampled_from(["\n", "\r\n", "\r"]))
        files[f"{name}_{kind}.tsv"] = end.join(rows) + draw(st.sampled_from(["", end, "\x00", "\t"]))
    return files


@st.composite
def damaged(draw, text_strategy):
    text = draw(text_strategy)
    how = draw(st.integers(0, 5))
    if how == 0 and text:
        text = text[:draw(st.integers(0, len(text) - 1))]
    elif how == 1:
        at = draw(st.integers(0, len(text)))
        text = text[:at] + draw(st.sampled_from(["\x00", "\ufeff", "[", "{", "]]", "\"", "\\", "\r", "\u2028"])) \
            + text[at:]
    return text


def _run(argv: list[str]) -> tuple[object, str]:
    out, err = io.StringIO(), io.StringIO()
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            rc = main(argv)
    except BaseException as e:  # noqa: BLE001 - anything out of main fails the test below
        rc = f"raised {type(e).__name__}: {e}"
    return rc, out.getvalue() + err.getvalue()


def assert_handled(argv: list[str], *, allow_usage: bool = False) -> int:
    rc, text = _run(argv)
    assert isinstance(rc, int), (argv, rc)
    assert "internal error" not in text and "Traceback" not in text, (argv, text[-2000:])
    assert rc in ((0, 1, 2) if allow_usage else (0, 1)), (argv, rc, text[-2000:])
    return rc


@contextlib.contextmanager
def folder():
    d = Path(tempfile.mkdtemp(prefix="pslc-fuzz-cli-"))
    try:
        yield d
    finally:
        shutil.rmtree(d, ignore_errors=True)


def _write_schema(d: Path, doc: dict, fmt: str, text: str | None = None) -> Path:
    if fmt == "toml":
        p, body = d / "m.schema.toml", to_toml(doc)
    elif fmt == "json":
        p, body = d / "schema.json", json.dumps(doc)
    else:
        import yaml

        p, body = d / "schema.yaml", yaml.safe_dump(doc, allow_unicode=True)
    p.write_text(text if text is not None else body, encoding="utf-8")
    return p


@settings(SETTINGS, max_examples=150)
@given(schemas(), st.sampled_from(["toml", "json", "yaml"]), st.integers(0, 4), st.data())
def test_generated_schemas_through_lint(doc, fmt, cut, data):
    """Every shape of schema (`predicates` a list, a declaration an integer, `args` of
    numbers, `partition_by` a table...) is a result or PSL401, in each format."""
    with folder() as d:
        p = _write_schema(d, doc, fmt)
        if cut == 0:  # and the same text cut, or with junk in it
            text = p.read_text(encoding="utf-8")
            p.write_text(text[:data.draw(st.integers(0, max(0, len(text) - 1)))] + "\x00[", encoding="utf-8")
        (d / "m.psl").write_text("1: Knows(X, Y) & Type(Y, I) >> Knows(Y, X) ^2\n", encoding="utf-8")
        args = ["lint", str(d / "m.psl"), "--format", "concise"]
        assert_handled(args + ([] if fmt == "toml" else ["--schema", str(p)]))


@settings(SETTINGS, max_examples=200)
@given(damaged(rule_texts()), st.booleans())
def test_generated_rule_files_through_lint_and_fmt(text, with_schema):
    with folder() as d:
        (d / "m.psl").write_text(text, encoding="utf-8", newline="")
        if with_schema:
            (d / "m.schema.toml").write_text(
                'partition_by = "image"\n[predicates.KNOWS]\nargs = ["p", "image"]\nopen = true\n'
                '[predicates.TYPE]\nargs = ["p", "image"]\nopen = false\n', encoding="utf-8")
        assert_handled(["lint", str(d / "m.psl"), "--format", "concise"])
        assert_handled(["fmt", "--check", str(d / "m.psl")])


@settings(SETTINGS, max_examples=40)
@given(damaged(rule_texts()), data_folders(), st.booleans())
def test_generated_models_and_data_through_infer(text, files, stream):
    """A rule file and a data folder, both generated: infer (in memory or streamed) and
    audit give a result or a diagnostic."""
    with folder() as d:
        (d / "m.psl").write_text(text, encoding="utf-8", newline="")
        data = d / "data"
        data.mkdir()
        for name, body in files.items():
            (data / name).write_text(body, encoding="utf-8", newline="")
        common = ["--data", str(data), "--max-ground-rules", "5000"]
        argv = ["infer", str(d / "m.psl"), *common, "-o", str(d / "out"), "-q", "--time-limit", "20"]
        if stream:
            argv += ["--stream", "--batch-mb", "0.01"]
        assert_handled(argv)
        if not stream:
            assert_handled(["audit", str(d / "m.psl"), *common, "--format", "concise", "--no-solve"])


@settings(SETTINGS, max_examples=50)
@given(schemas(), st.sampled_from(["json", "yaml"]))
def test_generated_schemas_as_runtime_configs(doc, fmt):
    """The same shapes inside a PSL 2.4 runtime config (`"Name/2"` keys): infer reads its
    declarations and its data lists; a result or a diagnostic."""
    preds = doc["predicates"] if isinstance(doc["predicates"], dict) else {"Knows/2": doc["predicates"]}
    cfg = {"rules": ["1: Knows(X, Y) >> Knows(Y, X) ^2"],
           "predicates": {(k + "/2" if i % 2 else k): v for i, (k, v) in enumerate(preds.items())}}
    with folder() as d:
        p = d / f"config.{fmt}"
        if fmt == "json":
            p.write_text(json.dumps(cfg), encoding="utf-8")
        else:
            import yaml

            p.write_text(yaml.safe_dump(cfg, allow_unicode=True), encoding="utf-8")
        assert_handled(["infer", str(p), "-o", str(d / "out"), "-q", "--max-ground-rules", "5000"])
        assert_handled(["lint", str(p), "--format", "concise"])
