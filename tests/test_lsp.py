"""`pslc lsp` end to end: a real LSP client (pytest-lsp, on pygls) drives the server
process over stdio: initialize, open, change, every request, shutdown.

The rule files are copies of rules/street/ in a temporary folder (rename and the
quick fixes are applied there, never to the repository).
"""

from __future__ import annotations

import asyncio
import re
import shutil
import sys
from pathlib import Path

import pytest

pytest.importorskip("pygls", reason="the `lsp` extra (pygls) is not installed")
pytest_lsp = pytest.importorskip("pytest_lsp", reason="pytest-lsp is not installed")

from lsprotocol import types as lsp
from pytest_lsp import ClientServerConfig, LanguageClient, client_capabilities
from pytest_lsp.client import DEFAULT_CLIENT_FEATURES, register_lsp_features

from pslc.syntax.unparse import format_text

ROOT = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.asyncio(loop_scope="module")


def _client() -> LanguageClient:
    client = LanguageClient()
    client.versions = {}

    def publish(c: LanguageClient, params: lsp.PublishDiagnosticsParams):
        c.diagnostics[params.uri] = params.diagnostics
        c.versions[params.uri] = params.version
    features = dict(DEFAULT_CLIENT_FEATURES)
    features[lsp.TEXT_DOCUMENT_PUBLISH_DIAGNOSTICS] = publish
    register_lsp_features(client, features)
    return client


@pytest_lsp.fixture(scope="module", config=ClientServerConfig(
    server_command=[sys.executable, "-m", "pslc", "lsp"], client_factory=_client))
async def client(lsp_client: LanguageClient, request):
    folder = request.getfixturevalue("tmp_path_factory").mktemp("street")
    for name in ("paper.psl", "paper.schema.toml"):
        shutil.copy(ROOT / "rules" / "street" / name, folder / name)
    lsp_client.folder = folder
    result = await lsp_client.initialize_session(lsp.InitializeParams(
        capabilities=client_capabilities("visual-studio-code"),
        root_uri=folder.as_uri(), initialization_options={"debounceMs": 0}))
    lsp_client.init_result = result
    # the shipped rules are open from the start, as in an editor: every test can run on its own
    await open_doc(lsp_client, folder / "paper.psl")
    yield
    await lsp_client.shutdown_session()


# ---------------------------------------------------------------- helpers ----
async def diagnostics(client: LanguageClient, uri: str, version: int | None, timeout: float = 60):
    """The diagnostics published for ``uri`` at ``version``."""
    loop = asyncio.get_running_loop()
    end = loop.time() + timeout
    while loop.time() < end:
        if uri in client.versions and client.versions[uri] == version:
            return client.diagnostics[uri]
        await asyncio.sleep(0.02)
    raise AssertionError(f"no diagnostics for {uri} at version {version}")


_VERSION = {"n": 1}


async def open_doc(client: LanguageClient, path: Path, text: str | None = None,
                   language: str = "psl-rules"):
    text = path.read_text(encoding="utf-8") if text is None else text
    uri = path.as_uri()
    client.text_document_did_open(lsp.DidOpenTextDocumentParams(
        lsp.TextDocumentItem(uri=uri, language_id=language, version=1, text=text)))
    _VERSION[uri] = 1
    return uri, await diagnostics(client, uri, 1)


async def replace_all(client: LanguageClient, uri: str, text: str):
    _VERSION[uri] = _VERSION.get(uri, 1) + 1
    client.text_document_did_change(lsp.DidChangeTextDocumentParams(
        lsp.VersionedTextDocumentIdentifier(uri=uri, version=_VERSION[uri]),
        [lsp.TextDocumentContentChangeWholeDocument(text=text)]))
    return await diagnostics(client, uri, _VERSION[uri])


def pos_of(text: str, needle: str, nth: int = 0, delta: int = 0) -> lsp.Position:
    at = -1
    for _ in range(nth + 1):
        at = text.index(needle, at + 1)
    at += delta
    line = text.count("\n", 0, at)
    return lsp.Position(line, at - (text.rfind("\n", 0, at) + 1))


def apply(text: str, edits: list[lsp.TextEdit]) -> str:
    lines = text.split("\n")
    starts = [0]
    for ln in lines[:-1]:
        starts.append(starts[-1] + len(ln) + 1)

    def off(p: lsp.Position) -> int:
        return starts[p.line] + p.character if p.line < len(starts) else len(text)
    for e in sorted(edits, key=lambda e: off(e.range.start), reverse=True):
        text = text[:off(e.range.start)] + e.new_text + text[off(e.range.end):]
    return text


def paper(client) -> Path:
    return client.folder / "paper.psl"


def tdoc(uri: str) -> lsp.TextDocumentIdentifier:
    return lsp.TextDocumentIdentifier(uri=uri)


# ------------------------------------------------------------------ tests ----
async def test_initialize_announces_every_feature(client: LanguageClient):
    caps = client.init_result.capabilities
    assert client.init_result.server_info.name == "pslc"
    assert caps.hover_provider and caps.definition_provider and caps.references_provider
    assert caps.rename_provider.prepare_provider is True
    assert caps.document_formatting_provider and caps.document_range_formatting_provider
    assert lsp.CodeActionKind.QuickFix in caps.code_action_provider.code_action_kinds
    assert "(" in caps.completion_provider.trigger_characters
    assert caps.document_symbol_provider and caps.folding_range_provider
    legend = caps.semantic_tokens_provider.legend
    assert "function" in legend.token_types and "variable" in legend.token_types


async def test_open_publishes_the_linters_diagnostics_with_links(client: LanguageClient):
    _, diags = await open_doc(client, paper(client))
    codes = sorted({d.code for d in diags})
    assert codes == ["PSL202", "PSL203", "PSL204", "PSL205"]
    dup = next(d for d in diags if d.code == "PSL202")
    assert dup.range.start.line == 41 and dup.severity == lsp.DiagnosticSeverity.Warning
    assert dup.code_description.href.endswith("codes.md#psl202")
    assert lsp.DiagnosticTag.Unnecessary in dup.tags
    assert dup.related_information and dup.related_information[0].location.range.start.line == 37
    assert "help:" in dup.message


async def test_change_updates_diagnostics_incrementally(client: LanguageClient):
    path = paper(client)
    uri = path.as_uri()
    text = path.read_text()
    _VERSION[uri] += 1
    # break the first rule: `>>` becomes `>> >>` (an incremental edit)
    at = pos_of(text, ">>")
    client.text_document_did_change(lsp.DidChangeTextDocumentParams(
        lsp.VersionedTextDocumentIdentifier(uri=uri, version=_VERSION[uri]),
        [lsp.TextDocumentContentChangePartial(range=lsp.Range(at, at), text=">> ")]))
    diags = await diagnostics(client, uri, _VERSION[uri])
    errors = [d for d in diags if d.severity == lsp.DiagnosticSeverity.Error]
    assert errors and errors[0].range.start.line == 0 and errors[0].code.startswith("PSL0")
    diags = await replace_all(client, uri, text)
    assert not [d for d in diags if d.severity == lsp.DiagnosticSeverity.Error]


async def test_hover_declaration_weight_and_code(client: LanguageClient):
    path = paper(client)
    uri, text = path.as_uri(), path.read_text()
    h = await client.text_document_hover_async(lsp.HoverParams(tdoc(uri), pos_of(text, "ISTYPE", 0, 2)))
    assert "ISTYPE(object, class, image)" in h.contents.value and "open" in h.contents.value
    assert "paper.schema.toml" in h.contents.value and "'tr_sign'" in h.contents.value
    h = await client.text_document_hover_async(lsp.HoverParams(tdoc(uri), pos_of(text, "0.957", 0, 1)))
    assert "weight 0.957" in h.contents.value and "squared hinge" in h.contents.value
    # the duplicate rule's weight: the hover also explains PSL202
    h = await client.text_document_hover_async(lsp.HoverParams(tdoc(uri), pos_of(text, "0.841", 0, 1)))
    assert "PSL202" in h.contents.value and "duplicate-rule" in h.contents.value


async def test_definition_and_references(client: LanguageClient):
    path = paper(client)
    uri, text = path.as_uri(), path.read_text()
    schema = (client.folder / "paper.schema.toml")
    locs = await client.text_document_definition_async(lsp.DefinitionParams(
        tdoc(uri), pos_of(text, "HASCOLOR", 0, 1)))
    assert len(locs) == 1 and locs[0].uri == schema.as_uri()
    header_line = schema.read_text().split("\n").index("[predicates.HASCOLOR]")
    assert locs[0].range.start.line == header_line
    refs = await client.text_document_references_async(lsp.ReferenceParams(
        text_document=tdoc(uri), position=pos_of(text, "HASCOLOR", 0, 1),
        context=lsp.ReferenceContext(include_declaration=True)))
    assert sum(r.uri == uri for r in refs) == text.count("HASCOLOR(")
    assert sum(r.uri == schema.as_uri() for r in refs) == 1
    # a variable: its occurrences in its own rule only
    refs = await client.text_document_references_async(lsp.ReferenceParams(
        text_document=tdoc(uri), position=pos_of(text, "O4"),
        context=lsp.ReferenceContext(include_declaration=True)))
    rule_line = pos_of(text, "O4").line
    assert len(refs) == 2 and {r.range.start.line for r in refs} <= {rule_line, rule_line + 1}


async def test_rename_predicate_variable_and_refusals(client: LanguageClient):
    path = paper(client)
    uri, text = path.as_uri(), path.read_text()
    edit = await client.text_document_rename_async(lsp.RenameParams(
        tdoc(uri), pos_of(text, "DISTANCE", 0, 1), "Near"))
    schema_uri = (client.folder / "paper.schema.toml").as_uri()
    assert set(edit.changes) == {uri, schema_uri}
    renamed = apply(text, edit.changes[uri])
    assert "DISTANCE" not in renamed and renamed.count("Near(") == text.count("DISTANCE(")
    assert "[predicates.Near]" in apply((client.folder / "paper.schema.toml").read_text(),
                                        edit.changes[schema_uri])
    with pytest.raises(Exception, match="already exists"):
        await client.text_document_rename_async(lsp.RenameParams(
            tdoc(uri), pos_of(text, "DISTANCE", 0, 1), "hascolor"))
    with pytest.raises(Exception, match="already has a variable"):
        await client.text_document_rename_async(lsp.RenameParams(tdoc(uri), pos_of(text, "O1"), "I"))
    edit = await client.text_document_rename_async(lsp.RenameParams(tdoc(uri), pos_of(text, "O1"), "Obj"))
    assert [e.range.start.line for e in edit.changes[uri]] == [0, 0]
    prep = await client.text_document_prepare_rename_async(lsp.PrepareRenameParams(
        tdoc(uri), pos_of(text, "ISTYPE", 0, 3)))
    assert prep.placeholder == "ISTYPE"


async def test_formatting_is_pslc_fmt(client: LanguageClient):
    path = paper(client)
    uri, text = path.as_uri(), path.read_text()
    edits = await client.text_document_formatting_async(lsp.DocumentFormattingParams(
        tdoc(uri), lsp.FormattingOptions(tab_size=4, insert_spaces=True)))
    assert apply(text, edits or []) == format_text(text, str(path))
    messy = "1.0:A(X)&&B(X)->C(X)\n\n2 :  C(Y) -> D(Y) ^2\n"
    scratch = client.folder / "scratch.psl"
    scratch.write_text(messy)
    suri, _ = await open_doc(client, scratch)
    edits = await client.text_document_range_formatting_async(lsp.DocumentRangeFormattingParams(
        tdoc(suri), lsp.Range(lsp.Position(2, 0), lsp.Position(2, 3)),
        lsp.FormattingOptions(tab_size=4, insert_spaces=True)))
    assert apply(messy, edits) == "1.0:A(X)&&B(X)->C(X)\n\n2: C(Y) >> D(Y) ^2\n"


async def test_code_actions_fix_what_the_linter_found(client: LanguageClient):
    path = paper(client)
    uri, text = path.as_uri(), path.read_text()
    diags = client.diagnostics[uri]

    async def actions(line: int, diags_here):
        return await client.text_document_code_action_async(lsp.CodeActionParams(
            tdoc(uri), lsp.Range(lsp.Position(line, 0), lsp.Position(line, 3)),
            lsp.CodeActionContext(diagnostics=diags_here)))
    dup = next(d for d in diags if d.code == "PSL202")
    found = await actions(dup.range.start.line, [dup])
    delete = next(a for a in found if a.title.startswith("Delete the duplicate"))
    assert delete.is_preferred and delete.diagnostics[0].code == "PSL202"
    fixed = apply(text, delete.edit.changes[uri])
    assert "0.841" not in fixed and fixed.count("\n\n") == text.count("\n\n") - 1
    pct = next(d for d in diags if d.code == "PSL203")
    found = await actions(pct.range.start.line, [pct])
    use_ne = next(a for a in found if "!=" in a.title)
    assert "(O1 != O2)" in apply(text, use_ne.edit.changes[uri]).split("\n")[pct.range.start.line]
    assert any(a.title.startswith("Suppress PSL203") for a in found)
    assert any(a.title.startswith("Make the penalty linear") for a in found)
    # an undeclared predicate: declare it in the schema
    extra = text + "\n1: SEEN(O, I) & ISTYPE(O, 'ped', I) >> SEEN(O, I) ^2\n"
    diags = await replace_all(client, uri, extra)
    undeclared = next(d for d in diags if d.code == "PSL101")
    found = await actions(undeclared.range.start.line, [undeclared])
    declare = next(a for a in found if a.title.startswith("Declare `SEEN`"))
    schema = client.folder / "paper.schema.toml"
    new_schema = apply(schema.read_text(), declare.edit.changes[schema.as_uri()])
    assert '[predicates.SEEN]\nargs = ["arg0", "arg1"]\nopen = true\n' in new_schema
    await replace_all(client, uri, text)


SPACED = ("1: A(X) & & B(X, Y) & (X ! = Y) >> C(Y) ^2\n"
          "2: A(X) & B(X, Y) & (X = = Y) >> C(X) | | D(Y) ^2\n"
          "3: A(X) & /* and */ & B(X, X) >> C(X) ^2\n"
          "1 + 2 * C(Z) = 3 .\n")


async def test_quick_fixes_write_spaced_operators_and_greedy_coefficients(client: LanguageClient):
    # PSL213: `& &` -> `&&` etc., one fix per diagnostic, the exact replacement; the fixed
    # text lints without PSL213 (except where a comment stands inside: no fix offered)
    folder = client.folder / "spaced"
    folder.mkdir()
    path = folder / "spaced.psl"
    path.write_text(SPACED, encoding="utf-8")
    uri, diags = await open_doc(client, path)
    spaced = [d for d in diags if d.code == "PSL213"]
    assert len(spaced) == 5
    whole = lsp.Range(lsp.Position(0, 0), lsp.Position(4, 0))
    found = await client.text_document_code_action_async(lsp.CodeActionParams(
        tdoc(uri), whole, lsp.CodeActionContext(diagnostics=list(diags))))
    writes = [a for a in found if a.title.startswith("Write `") and a.diagnostics
              and a.diagnostics[0].code == "PSL213"]
    assert sorted(a.title for a in writes) == ["Write `!=` for `! =`", "Write `&&` for `& &`",
                                               "Write `==` for `= =`", "Write `||` for `| |`"]
    for a in writes:
        (edit,) = a.edit.changes[uri]
        assert a.kind == lsp.CodeActionKind.QuickFix and a.is_preferred
        assert edit.new_text == a.title[7:9] and edit.range.start.line == edit.range.end.line
        line = SPACED.split("\n")[edit.range.start.line]
        assert line[edit.range.start.character:edit.range.end.character] == a.title.split("`")[3]
    fixed = apply(SPACED, [e for a in writes for e in a.edit.changes[uri]])
    assert fixed.split("\n")[:2] == ["1: A(X) && B(X, Y) & (X != Y) >> C(Y) ^2",
                                     "2: A(X) & B(X, Y) & (X == Y) >> C(X) || D(Y) ^2"]
    after = await replace_all(client, uri, fixed)
    left = [d for d in after if d.code == "PSL213"]
    assert len(left) == 1 and left[0].range.start.line == 2  # the one with a comment inside
    # PSL211: both spellings of the help, replacing the summand; neither lints PSL211
    greedy = next(d for d in after if d.code == "PSL211")
    found = await client.text_document_code_action_async(lsp.CodeActionParams(
        tdoc(uri), greedy.range, lsp.CodeActionContext(diagnostics=[greedy])))
    titles = [a.title for a in found]
    assert "Write `2 * C(Z) + 1` (add the constant)" in titles
    assert "Write `(1 + 2) * C(Z)` (keep the reading)" in titles
    for a in found:
        if a.title.startswith("Write `"):
            text = apply(fixed, a.edit.changes[uri])
            assert text.split("\n")[3] == a.title.split("`")[1] + " = 3 ."
            assert "PSL211" not in {d.code for d in await replace_all(client, uri, text)}
    client.text_document_did_close(lsp.DidCloseTextDocumentParams(tdoc(uri)))


async def test_completion_predicates_constants_variables(client: LanguageClient):
    path = paper(client)
    uri, text = path.as_uri(), path.read_text()
    at = pos_of(text, "'ped'", 0, 0)  # inside ISTYPE(O1, |'ped', I) of the first rule
    items = (await client.text_document_completion_async(lsp.CompletionParams(tdoc(uri), at))).items
    labels = [i.label for i in items]
    assert {"'ped'", "'tr_sign'", "'tr_signal'"} <= set(labels) and "O1" in labels
    items = (await client.text_document_completion_async(lsp.CompletionParams(
        tdoc(uri), lsp.Position(1, 0)))).items
    istype = next(i for i in items if i.label == "ISTYPE")
    assert istype.insert_text == "ISTYPE(${1:object}, ${2:class}, ${3:image})"
    assert istype.insert_text_format == lsp.InsertTextFormat.Snippet


async def test_symbols_tokens_folding(client: LanguageClient):
    path = paper(client)
    uri, text = path.as_uri(), path.read_text()
    symbols = await client.text_document_document_symbol_async(lsp.DocumentSymbolParams(tdoc(uri)))
    assert len(symbols) == 21
    assert symbols[0].detail == "logical, weight 0.768, squared hinge"
    assert symbols[-1].detail == "hard arithmetic = constraint"
    tokens = await client.text_document_semantic_tokens_full_async(lsp.SemanticTokensParams(tdoc(uri)))
    legend = client.init_result.capabilities.semantic_tokens_provider.legend
    line = col = 0
    first_line = []
    data = tokens.data
    for i in range(0, len(data), 5):
        dl, dc, length, typ, mods = data[i:i + 5]
        line += dl
        col = col + dc if dl == 0 else dc
        if line == 0:
            first_line.append((text[col:col + length], legend.token_types[typ], mods))
    assert first_line[:4] == [("0.768", "number", 0), ("INTERSECTIONUNDER", "function", 2),
                              ("O1", "variable", 0), ("'r'", "string", 0)]
    folds = await client.text_document_folding_range_async(lsp.FoldingRangeParams(tdoc(uri)))
    assert (8, 10) in {(f.start_line, f.end_line) for f in folds}


async def test_schema_document(client: LanguageClient):
    schema = client.folder / "paper.schema.toml"
    text = schema.read_text()
    uri, diags = await open_doc(client, schema, language="toml")
    assert list(diags) == []
    bad = text.replace('args = ["object1", "object2", "image"]', "args = 3")
    diags = await replace_all(client, uri, bad)
    assert [d.code for d in diags] == ["PSL401"]
    assert diags[0].range.start.line == bad.split("\n").index("[predicates.DISTANCE]")
    diags = await replace_all(client, uri, text + "\n[predicates.UNUSED]\nargs = [\"a\"]\n")
    # the rule file's lint reports the unused declaration on the schema, where it is
    loop = asyncio.get_running_loop()
    end = loop.time() + 30
    while loop.time() < end and not any(d.code == "PSL207" for d in client.diagnostics[uri]):
        await asyncio.sleep(0.05)
    unused = next(d for d in client.diagnostics[uri] if d.code == "PSL207")
    assert unused.range.start.line == (text + "\n[predicates.UNUSED]").split("\n").index(
        "[predicates.UNUSED]")
    actions = await client.text_document_code_action_async(lsp.CodeActionParams(
        tdoc(uri), unused.range, lsp.CodeActionContext(diagnostics=[unused])))
    assert apply(text + "\n[predicates.UNUSED]\nargs = [\"a\"]\n",
                 actions[0].edit.changes[uri]).rstrip() == text.rstrip()
    symbols = await client.text_document_document_symbol_async(lsp.DocumentSymbolParams(tdoc(uri)))
    assert [s.name for s in symbols][:5] == ["INTERSECTIONUNDER", "INTERSECTIONBEHIND", "DISTANCE",
                                              "HASCOLOR", "ISTYPE"]
    await replace_all(client, uri, text)


async def test_schema_changed_on_disk_rechecks_open_rules(client: LanguageClient):
    folder = client.folder / "watched"
    folder.mkdir()
    schema = folder / "x.schema.toml"
    schema.write_text('[predicates.A]\nargs = ["a", "b"]\nopen = false\n', encoding="utf-8")
    rules = folder / "x.psl"
    uri, diags = await open_doc(client, rules, "1: A(X) >> B(X) ^2\n")
    assert "PSL102" in {d.code for d in diags}  # A is declared with two arguments
    schema.write_text('[predicates.A]\nargs = ["a"]\nopen = false\n\n'
                      '[predicates.B]\nargs = ["a"]\nopen = true\n', encoding="utf-8")
    client.workspace_did_change_watched_files(lsp.DidChangeWatchedFilesParams(
        changes=[lsp.FileEvent(uri=schema.as_uri(), type=lsp.FileChangeType.Changed)]))
    loop = asyncio.get_running_loop()
    end = loop.time() + 30
    while loop.time() < end and any(d.code in ("PSL102", "PSL101") for d in client.diagnostics[uri]):
        await asyncio.sleep(0.05)
    assert not [d for d in client.diagnostics[uri] if d.severity == lsp.DiagnosticSeverity.Error]
    client.text_document_did_close(lsp.DidCloseTextDocumentParams(tdoc(uri)))


async def test_garbage_never_crashes_the_server(client: LanguageClient):
    path = client.folder / "garbage.psl"
    texts = ["", "\x00", "((((", "1: A(X) >> ", "/* never closed", "'open string", "~" * 500,
             "1: " + "A(X) & " * 300 + "B(X) ^2", "é\u2028💥(X) >> Y.\r\n\rZ(", "1:\n" * 50]
    uri, _ = await open_doc(client, path, texts[0])
    for text in texts:
        await replace_all(client, uri, text)
        end = len(text.split("\n")) + 1
        for line in (0, end // 2, end):
            p = lsp.Position(line, 3)
            await client.text_document_hover_async(lsp.HoverParams(tdoc(uri), p))
            await client.text_document_completion_async(lsp.CompletionParams(tdoc(uri), p))
            await client.text_document_definition_async(lsp.DefinitionParams(tdoc(uri), p))
        await client.text_document_semantic_tokens_full_async(lsp.SemanticTokensParams(tdoc(uri)))
        await client.text_document_document_symbol_async(lsp.DocumentSymbolParams(tdoc(uri)))
        await client.text_document_formatting_async(lsp.DocumentFormattingParams(
            tdoc(uri), lsp.FormattingOptions(tab_size=4, insert_spaces=True)))
    assert not [m for m in client.log_messages if m.type == lsp.MessageType.Error]
    client.text_document_did_close(lsp.DidCloseTextDocumentParams(tdoc(uri)))


def test_pslc_lsp_is_not_imported_by_other_commands():
    import subprocess

    code = ("import sys, pslc.cli, pslc.api\n"
            "print(sorted(m for m in ('pygls', 'lsprotocol', 'pslc.lsp') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code],
                         capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
    assert re.search(r"\blsp\b", subprocess.run([sys.executable, "-m", "pslc", "--help"],
                                                capture_output=True, text=True, check=True).stdout)


def test_pslc_lsp_without_the_extra_says_how_to_install_it():
    import subprocess

    code = ("import importlib.util, sys; sys.modules['pygls'] = None\n"
            "from pslc.cli import main; sys.exit(main(['lsp']))")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False)
    assert done.returncode == 2
    assert 'pip install "pslc[lsp]"' in done.stderr and "pygls" in done.stderr
