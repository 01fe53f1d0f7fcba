"""Incremental diagnostics (issue 18): for any edit sequence, what the server
publishes from its incremental parse equals a from-scratch analysis of the text.

In process (the server's own conversion to protocol diagnostics), over random
edits of a generated rule file and of the shipped rule files, and end to end:
a real client sending incremental changes (``TextDocumentSyncKind.Incremental``).
"""

from __future__ import annotations

import random
import sys
from pathlib import Path

import pytest

pytest.importorskip("pygls", reason="the `lsp` extra (pygls) is not installed")

from pslc.lsp.incremental import IncrementalParser
from pslc.lsp.server import PslServer
from pslc.lsp.text import LineIndex

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))

SNIPPETS = ["1", ":", " ", "\n", "'", '"', "/*", "*/", "//", "#", "-", ".", "^2", "A(X)", ">>", "&",
            "5: ", "\n2: B(Y) >> C(Y) .\n", "{", "}", "X", "(", ")", ",", "%", "=", "+", "|", "\r", "é"]


def _key(out: dict) -> list:
    return sorted((uri, d.range.start.line, d.range.start.character, d.range.end.line,
                   d.range.end.character, d.code, d.message,
                   tuple((r.location.uri, r.location.range.start.line, r.location.range.start.character,
                          r.location.range.end.line, r.location.range.end.character, r.message)
                         for r in d.related_information or ()))
                  for uri, ds in out.items() for d in ds)


def _server() -> PslServer:
    server = PslServer()
    server.options.max_diagnostics = 10**6
    server.state.incremental_min = 0
    return server


def _edit(rng: random.Random, text: str) -> str:
    a = rng.randrange(len(text) + 1)
    b = min(len(text), a + rng.choice([0, 0, 1, 2, 5, 30]))
    ins = "" if rng.random() < 0.3 else "".join(rng.choice(SNIPPETS) for _ in range(rng.choice([1, 1, 2, 3])))
    return text[:a] + ins + text[b:]


def _run(text: str, seed: int, steps: int, uri: str = "untitled:edits.psl"):
    server, rng = _server(), random.Random(seed)
    state = server.state
    for step in range(steps):
        text = _edit(rng, text)
        doc = state.open(uri, text, step, "psl-rules")
        got = _key(server._rules_diagnostics(doc, state.diagnose(doc)))
        want = _key(server._rules_diagnostics(doc, state.analyse(doc)))
        assert got == want, f"seed {seed}, step {step}: incremental != from scratch"
    return state.incremental[uri]


@pytest.mark.parametrize("seed", range(3))
def test_random_edits_of_a_generated_file_give_the_from_scratch_diagnostics(seed):
    from gen_rules import generate

    parser = _run(generate(80, seed=seed), seed, 60)
    assert parser.full_parses < 30  # most edits were patches, not layouts from scratch


@pytest.mark.parametrize("path", sorted(str(p.relative_to(ROOT)) for p in (ROOT / "rules").rglob("*.psl")))
def test_random_edits_of_the_shipped_rules(path):
    _run((ROOT / path).read_text(encoding="utf-8"), 7, 15)


def test_an_edit_parses_only_the_rules_it_touches():
    from gen_rules import generate

    text = generate(2000)
    parser = IncrementalParser("big.psl")
    parser.update(text)
    at = text.index("\n", len(text) // 2) + 1
    parser.update(text[:at] + "1: A(X) >> B(X) ^2\n" + text[at:])
    assert parser.full_parses == 1 and parser.parsed_chars < 2000 < len(text)


def _gen_schema():
    from gen_rules import schema_dict

    from pslc.model.schema import PredicateDecl, Schema

    return Schema(predicates={n.upper(): PredicateDecl(name=n, arity=a, open=o)
                              for n, (a, o) in schema_dict().items()}, origin="gen.schema.toml")


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("declared", [False, True])
def test_resolution_with_the_cache_is_resolution_from_scratch(seed, declared):
    # the cached rules of unchanged nodes, the predicates' ids (by first use), the
    # duplicates and the errors equal a resolution without the cache, edit after edit
    from gen_rules import generate

    from pslc.model.resolve import ResolveCache, resolve

    schema = _gen_schema() if declared else None
    rng, parser, cache = random.Random(seed), IncrementalParser("gen.psl"), ResolveCache()
    text = generate(60, seed=seed)
    hits = 0
    for step in range(40):
        text = _edit(rng, text) if step % 4 else text + rng.choice(
            ["1: Zed(X) >> Zed(X) ^2\n", "\n2: B(Y) >> C(Y) .\n", "3: A(X, Y) >> A(X) ^2\n"])
        _, program, _ = parser.update(text)
        got_model, got_diags = resolve(program, schema, cache)
        want_model, want_diags = resolve(program, schema)
        assert got_model.rules == want_model.rules, f"seed {seed}, step {step}"
        assert got_model.predicates == want_model.predicates
        assert got_model.duplicates == want_model.duplicates
        assert got_diags == want_diags
        hits += cache.hits
    assert hits > 0  # (random edits often lay the text out again: new nodes, no hits)


def test_the_resolve_cache_renumbers_predicates_used_earlier():
    # a new first use of a predicate before the others gives every later rule new ids:
    # the cached rules are resolved again
    from pslc.model.resolve import ResolveCache, resolve

    parser, cache = IncrementalParser("x.psl"), ResolveCache()
    text = "1: A(X) >> B(X) ^2\n2: B(X) >> C(X) ^2\n"
    resolve(parser.update(text)[1], None, cache)
    program = parser.update("1: C(X) >> A(X) ^2\n" + text)[1]
    model, _ = resolve(program, None, cache)
    assert model == resolve(program)[0]
    assert [p.name for p in model.predicates] == ["C", "A", "B"]


def test_a_local_edit_resolves_only_the_rule_it_touches():
    from gen_rules import generate

    from pslc.model.resolve import ResolveCache, resolve

    parser, cache, schema = IncrementalParser("big.psl"), ResolveCache(), _gen_schema()
    text = generate(2000)
    resolve(parser.update(text)[1], schema, cache)
    at = text.index(":", len(text) // 2) + 1
    program = parser.update(text[:at] + " " + text[at:])[1]
    model, diags = resolve(program, schema, cache)
    assert (model, diags) == resolve(program, schema)
    assert len(program.rules) - 3 <= cache.hits < len(program.rules)


def test_a_local_edit_lints_only_the_rule_it_touches():
    # the per-rule checks run on the changed rule only; a rule that joins two argument
    # positions for the first time changes the argument types: PSL204 runs on every rule
    from gen_rules import generate

    from pslc.lint import lint_model
    from pslc.lint.incremental import LintCache
    from pslc.model.resolve import ResolveCache, resolve

    parser, rcache, lcache, schema = IncrementalParser("big.psl"), ResolveCache(), LintCache(), _gen_schema()

    def lint(text):
        _, program, diags = parser.update(text)
        model, more = resolve(program, schema, rcache)
        diags = diags + more
        got = lint_model(model, diags, schema=schema, cache=lcache)
        want = lint_model(resolve(program, schema)[0], diags, schema=schema)
        assert [(d.code, d.message, d.span, d.labels, d.source is program.source) for d in got] == \
            [(d.code, d.message, d.span, d.labels, True) for d in want]
        return got

    text = generate(1500)
    lint(text)
    at = text.index(":", len(text) // 2) + 1
    text = text[:at] + " " + text[at:]
    assert any(d.code == "PSL201" for d in lint(text))
    assert 1 <= lcache.checked_rules <= 3
    from gen_rules import schema_dict

    line = text.index("\n", at) + 1
    for name, (arity, _) in schema_dict().items():
        if arity == 2:  # a join of its two positions: new argument types
            lint(text[:line] + f"1: {name}(A, B) & {name}(B, A) >> {name}(A, A) ^2\n" + text[line:])
            assert 1 <= lcache.checked_rules <= 5 and lcache.keys["PSL204"] is not None
            break
    # an error skips the whole-model checks (PSL204, PSL205); fixed, they run on every rule
    # again and the other per-rule checks keep their diagnostics
    assert not any(d.code in ("PSL204", "PSL205") for d in lint(text[:line] + "1: Q(X >> \n" + text[line:]))
    assert 1 <= lcache.checked_rules <= 5 and "PSL204" not in lcache.keys
    lint(text)
    assert lcache.checked_rules <= 5 and "PSL204" in lcache.keys


RULE_EDITS = ["1: Smokes(X) >> Cancer(X) ^2\n", "2: Cancer(X) >> ~Smokes(X) ^2\n",
              "3: Knows(X, Y) & Rich(X) >> Trusts(X, Y) ^2\n", "4: ~Votes(X, Y) ^2\n",
              "Target4(A, B, C, D) <= 1 .\n", "5: Friends(X, Y) >> Likes(X, Y)\n",
              "0.5: Rated(A, B, C) + Category(A, B, C) >= 1 ^2\n", "6: Old(X) >> Young(X)\n",
              # Goal and Aim: targets declared for this test only (the generator does not use them)
              "7: Old(X) >> ~Goal(X) ^2\n", "8: Goal(X) >> Old(X)\n", "9: Young(X) >> Goal(X) ^2\n",
              "Goal(X) <= 0.5 .\n", "2: Aim(X, Y) & Knows(X, Y) >> Smokes(X)\n", "Aim(A, B) >= 0.2 .\n",
              "Aim(A, B) <= 0.7 .\n", "3: Knows(X, Y) >> ~Aim(X, Y) ^2\n"]


def _rule_edit(rng: random.Random, text: str) -> str:
    """Add a rule (naming targets in heads, bodies, bounds) at a rule's start, or drop one
    that an earlier edit added."""
    starts = [0] + [i + 1 for i, ch in enumerate(text) if ch == "\n" and text[i + 1:i + 2].isdigit()]
    added = [a for a in starts if any(text.startswith(r, a) for r in RULE_EDITS)]
    if added and rng.random() < 0.4:
        at = rng.choice(added)
        return text[:at] + text[text.index("\n", at) + 1:]
    at = rng.choice(starts)
    return text[:at] + rng.choice(RULE_EDITS) + text[at:]


def _with_schema(tmp_path, text: str) -> tuple[PslServer, str]:
    from gen_rules import schema_dict

    (tmp_path / "gen.schema.toml").write_text("".join(
        f"[predicates.{n}]\narity = {a}\nopen = {'true' if o else 'false'}\n\n"
        for n, (a, o) in {**schema_dict(), "Goal": (1, True), "Aim": (2, True)}.items()),
        encoding="utf-8")
    path = tmp_path / "gen.psl"
    path.write_text(text, encoding="utf-8")
    return _server(), path.as_uri()


@pytest.mark.parametrize("seed", range(4))
def test_cross_rule_checks_from_kept_summaries_give_the_from_scratch_diagnostics(seed, tmp_path):
    # PSL207/208/210 (declared but unused, open but never inferred, never raised) from the
    # roles kept per rule, over edits that add and drop the rules that raise or infer the
    # targets, and random keystrokes (errors skip the cross-rule checks, fixed they run again)
    from gen_rules import generate

    text = generate(25, seed=seed)
    server, uri = _with_schema(tmp_path, text)
    state, rng = server.state, random.Random(seed)
    seen: dict[str, set] = {"PSL207": set(), "PSL208": set(), "PSL210": set()}
    kept = 0
    for step in range(80):
        if rng.random() < 0.6:
            text = base = _rule_edit(rng, text)
        else:  # a keystroke, then undone: errors come and go
            base, text = text, _edit(rng, text)
        doc = state.open(uri, text, step, "psl-rules")
        got = _key(server._rules_diagnostics(doc, state.diagnose(doc)))
        want = _key(server._rules_diagnostics(doc, state.analyse(doc)))
        assert got == want, f"seed {seed}, step {step}: incremental != from scratch"
        for code, found in seen.items():
            found.add(tuple(sorted(k[6] for k in got if k[5] == code)))
        roles = state.incremental[uri].lint_cache.roles
        kept += 0 < roles.changed_rules < len(roles.entries) // 2
        text = base
    # each came and went (with different predicates for PSL207, PSL208)
    assert all(() in found and len(found) >= 2 for found in seen.values()), seen
    assert len(seen["PSL207"]) >= 3 and len(seen["PSL208"]) >= 3, seen
    assert kept > 10  # lints whose roles came from the cache, most rules' kept


def test_a_local_edit_updates_the_roles_of_the_rules_it_touches(tmp_path):
    from gen_rules import generate

    text = generate(2000)
    server, uri = _with_schema(tmp_path, text)
    state = server.state
    state.diagnose(state.open(uri, text, 1, "psl-rules"))
    roles = state.incremental[uri].lint_cache.roles
    assert roles.changed_rules == len(roles.entries) > 1900
    at = text.index(":", len(text) // 2) + 1
    for version, new in enumerate((text[:at] + " " + text[at:],  # a weight: the same roles
                                   text[:at] + " ~Young(X) >> Cancer(X) ^2\n0.1:" + text[at:]), 2):
        doc = state.open(uri, new, version, "psl-rules")
        got = _key(server._rules_diagnostics(doc, state.diagnose(doc)))
        assert got == _key(server._rules_diagnostics(doc, state.analyse(doc)))
        roles = state.incremental[uri].lint_cache.roles
        assert 1 <= roles.changed_rules <= 6 and len(roles.entries) >= 1990


def _answers(server: PslServer, uri: str, text: str, rng: random.Random) -> list:
    """The requests' answers (as the handlers convert them) at some positions of ``text``."""
    from pslc.lsp import complete, edits, hover, navigate, outline
    from pslc.lsp.convert import to_range

    state = server.state
    doc = state.open(uri, text, 1, "psl-rules")

    def rng_of(where, span):
        r = to_range(state.span_index(where), span)
        return (navigate.uri_for(where), r.start.line, r.start.character, r.end.line, r.end.character)

    an = state.analysis(uri)
    index = state.span_index(uri)
    out = [("tokens", outline.semantic_tokens(an, index)), ("folds", outline.folding_ranges(an, index)),
           ("symbols", [(s.name, s.detail, rng_of(uri, s.span), rng_of(uri, s.selection))
                        for s in outline.rule_symbols(an)])]
    lines = text.split("\n")
    for _ in range(12):
        line = rng.randrange(len(lines))
        col = rng.randrange(len(lines[line]) + 1)
        at = state.span_index(uri).offset(line, col)
        found = hover.hover(state, doc, at, "codes.md")
        out.append(("hover", (found[0], rng_of(uri, found[1]) if found[1] else None) if found else None))
        out.append(("definition", [rng_of(w, s) for w, s in navigate.definition(state, doc, at)]))
        out.append(("references", sorted(rng_of(w, s) for w, s in navigate.references(state, doc, at))))
        an = state.analysis(uri)
        out.append(("completion", [(i.label, i.insert) for i in complete.complete(an, an.text, at)]))
        fixes = edits.code_actions(state, doc, at, state.span_index(uri).offset(line + 1, 0))
        out.append(("actions", [(f.title, sorted((rng_of(w, s), t) for w, e in f.edits.items() for s, t in e))
                                for f in fixes]))
        try:
            renamed = navigate.rename(state, doc, at, "Zq")
        except navigate.RenameRefused as e:
            renamed = str(e)
        out.append(("rename", renamed if isinstance(renamed, str) else
                    sorted((rng_of(w, s), t) for w, e in renamed.items() for s, t in e)))
    return out


@pytest.mark.parametrize("seed", range(3))
def test_requests_on_the_incremental_analysis_answer_as_from_scratch(seed, tmp_path):
    # hover, definition, references, completion, code actions, rename, tokens, folding and
    # symbols from the analysis of the virtual text (no analysis from scratch) equal the
    # answers of a server that analyses the same text from scratch, edit after edit
    from gen_rules import generate

    text = generate(40, seed=seed)
    server, uri = _with_schema(tmp_path, text)
    scratch = PslServer()
    scratch.state.incremental_min = 10**9
    rng, answered = random.Random(seed), set()
    for step in range(25):
        text = _rule_edit(rng, text) if rng.random() < 0.5 else _edit(rng, text)
        server.state.diagnose(server.state.open(uri, text, step, "psl-rules"))
        got = _answers(server, uri, text, random.Random(step))
        want = _answers(scratch, uri, text, random.Random(step))
        assert server.state.analyses[uri].layout is not None  # (the virtual text's analysis)
        for g, w in zip(got, want):
            assert g == w, f"seed {seed}, step {step}: {g[0]}"
        answered.update(g[0] for g in got if g[1])
    assert answered == {"tokens", "folds", "symbols", "hover", "definition", "references", "completion",
                        "actions", "rename"}


def test_the_worker_publishes_the_analysis_a_request_made(tmp_path):
    # a request after a change (before its diagnostics) analyses the new text; the worker
    # then publishes that analysis instead of making it again, unless the schema or the
    # settings changed meanwhile
    from gen_rules import generate

    text = generate(100)
    server, uri = _with_schema(tmp_path, text)
    state = server.state
    server._compute(state.open(uri, text, 1, "psl-rules"))
    text = text.replace(":", ": ", 1)
    doc = state.open(uri, text, 2, "psl-rules")
    made = state.analysis(uri)  # (a hover, say)
    assert made.document_text == text and made.layout is not None
    published = server._compute(doc)
    assert state.analyses[uri] is made
    assert _key(published) == _key(server._rules_diagnostics(doc, state.analyse(doc)))
    state.analysis(uri)  # the same text: nothing to make
    assert uri not in state.requested
    doc = state.open(uri, text + "\n1: Old(X) >> Young(X) ^2\n", 3, "psl-rules")
    made = state.analysis(uri)
    state.inputs_changed(uri)  # (the schema changed on disk)
    server._compute(doc)
    assert state.analyses[uri] is not made


def test_a_minus_before_a_weight_line_is_not_a_cut():
    # `-` then `0.5: ...` on the next line is one weight, `-0.5` (even after a comment)
    server = _server()
    base = "1: A(X) >> B(X) ^2\n2: B(X) >> C(X) ^2\n0.5: C(X) >> D(X) ^2\n"
    doc = server.state.open("untitled:m.psl", base, 1, "psl-rules")
    server.state.diagnose(doc)
    for text in (base.replace("^2\n0.5", "^2 -\n0.5"), base.replace("^2\n0.5", "^2 - // x\n0.5")):
        doc = server.state.open("untitled:m.psl", text, 2, "psl-rules")
        got = _key(server._rules_diagnostics(doc, server.state.diagnose(doc)))
        assert got == _key(server._rules_diagnostics(doc, server.state.analyse(doc)))
        assert any(d[5] == "PSL206" for d in got)  # the negative weight is reported


def test_virtual_offsets_map_to_document_positions():
    parser = IncrementalParser("x.psl")
    text = "1: A(X) >> B(X) ^2\n2: B(Y) >> C(Y) ^2\n"
    source, program, _ = parser.update(text)
    index = parser.index(LineIndex(text))
    second = program.rules[1]
    assert source.text != text  # the slack
    assert index.position(second.span.start) == (1, 0)
    assert text[index.doc_offset(second.span.start):index.doc_offset(second.span.end)] == "2: B(Y) >> C(Y) ^2"
    # and back, as the requests convert the client's positions
    assert index.offset(1, 3) == second.span.start + 3 and index.line_text(1) == "2: B(Y) >> C(Y) ^2"
    assert all(index.doc_offset(index.virtual_offset(i)) == i for i in range(len(text) + 1))


# ------------------------------------------------------------- end to end ----
pytest_lsp = pytest.importorskip("pytest_lsp", reason="pytest-lsp is not installed")

from lsprotocol import types as lsp
from pytest_lsp import ClientServerConfig, LanguageClient, client_capabilities


@pytest_lsp.fixture(scope="module", config=ClientServerConfig(
    server_command=[sys.executable, "-m", "pslc", "lsp"]))
async def client(lsp_client: LanguageClient):
    await lsp_client.initialize_session(lsp.InitializeParams(
        capabilities=client_capabilities("visual-studio-code"),
        initialization_options={"debounceMs": 0, "incrementalMinChars": 0, "maxDiagnostics": 100000}))
    yield
    await lsp_client.shutdown_session()


def _position(text: str, at: int) -> lsp.Position:
    return lsp.Position(text.count("\n", 0, at), at - (text.rfind("\n", 0, at) + 1))


@pytest.mark.asyncio(loop_scope="module")
async def test_incremental_sync_over_stdio_gives_the_from_scratch_diagnostics(client, tmp_path):
    import asyncio

    from gen_rules import generate

    path = tmp_path / "edits.psl"
    text = generate(150).replace("\r", "")
    path.write_text(text, encoding="utf-8")
    uri = path.as_uri()
    client.text_document_did_open(lsp.DidOpenTextDocumentParams(
        lsp.TextDocumentItem(uri=uri, language_id="psl-rules", version=1, text=text)))
    rng = random.Random(3)
    version = 1
    for _ in range(15):
        a = rng.randrange(len(text) + 1)
        b = min(len(text), a + rng.choice([0, 1, 4]))
        ins = rng.choice(["", " ", "\n", "x", ">> ", "5: A(X) >> B(X) ^2\n", "'"])
        version += 1
        client.text_document_did_change(lsp.DidChangeTextDocumentParams(
            lsp.VersionedTextDocumentIdentifier(uri=uri, version=version),
            [lsp.TextDocumentContentChangePartial(range=lsp.Range(_position(text, a), _position(text, b)),
                                                  text=ins)]))
        text = text[:a] + ins + text[b:]
    server = PslServer()
    server.options.max_diagnostics = 100000
    doc = server.state.open(uri, text, version, "psl-rules")
    want = sorted(k[1:] for k in _key(server._rules_diagnostics(doc, server.state.analyse(doc))))
    got = None
    for _ in range(3000):  # the last version's diagnostics arrive last
        await asyncio.sleep(0.02)
        got = sorted(k[1:] for k in _key({uri: client.diagnostics.get(uri, [])}))
        if got == want:
            break
    assert got == want
    # the requests, answered from the virtual text's analysis, as from scratch
    from pslc.lsp import hover, outline
    from pslc.lsp.convert import to_range

    state, tdoc = server.state, lsp.TextDocumentIdentifier(uri=uri)
    tokens = await client.text_document_semantic_tokens_full_async(lsp.SemanticTokensParams(tdoc))
    assert list(tokens.data) == list(outline.semantic_tokens(state.analysis(uri), state.span_index(uri)))
    symbols = await client.text_document_document_symbol_async(lsp.DocumentSymbolParams(tdoc))
    assert [(s.name, s.range) for s in symbols] == [
        (s.name or "rule", to_range(doc.index, s.span)) for s in outline.rule_symbols(state.analysis(uri))]
    lines = text.split("\n")
    for line in range(0, len(lines), 7):
        pos = lsp.Position(line, min(len(lines[line]), 4))
        got_hover = await client.text_document_hover_async(lsp.HoverParams(tdoc, pos))
        found = hover.hover(state, doc, doc.index.offset(pos.line, pos.character), server.options.codes_url)
        assert (got_hover.contents.value if got_hover else None) == (found[0] if found else None)
