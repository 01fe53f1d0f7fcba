"""Declarations wherever they live (issue 18): go to definition, references and
rename over TOML inline tables and dotted keys, and over PSL 2.4 runtime configs
(YAML/JSON) that name the rule file, through a real client over stdio."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

pytest.importorskip("pygls", reason="the `lsp` extra (pygls) is not installed")
pytest_lsp = pytest.importorskip("pytest_lsp", reason="pytest-lsp is not installed")

from lsprotocol import types as lsp
from pygls.exceptions import JsonRpcException
from pytest_lsp import ClientServerConfig, LanguageClient, client_capabilities

pytestmark = pytest.mark.asyncio(loop_scope="module")

RULES = "1: Knows(A, B) & Lived(A, L) >> Lived(B, L) ^2\n2: Lived(A, L) >> Home(A, L) ^2\n"
SCHEMA = """# declarations as inline tables and dotted keys
[predicates]
Knows = { args = ["a", "b"], open = false }
Lived.arity = 2
Lived.open = true
"Home" = { arity = 2, open = true }
"""
CONFIG_YAML = """rules: ../k.psl
predicates:
  Knows/2:
    observations: [../knows_obs.tsv]
  Lived/2:
    targets: [../lived_targets.tsv]
  Home/2: {force-open: true}
"""
CONFIG_JSON = """{
  // lenient JSON, as the reference reads it
  "rules": "k.psl",
  "predicates": {"Knows/2": {"observations": ["knows_obs.tsv"]}, "Lived/2": {}, "Home/2": {},}
}
"""


@pytest_lsp.fixture(scope="module", config=ClientServerConfig(
    server_command=[sys.executable, "-m", "pslc", "lsp"]))
async def client(lsp_client: LanguageClient, request):
    root = request.getfixturevalue("tmp_path_factory").mktemp("decls")
    (root / "inline").mkdir()
    (root / "inline" / "r.psl").write_text(RULES, encoding="utf-8")
    (root / "inline" / "schema.toml").write_text(SCHEMA, encoding="utf-8")
    (root / "config" / "configs").mkdir(parents=True)
    (root / "config" / "k.psl").write_text(RULES, encoding="utf-8")
    (root / "config" / "configs" / "run.yaml").write_text(CONFIG_YAML, encoding="utf-8")
    (root / "config" / "run.json").write_text(CONFIG_JSON, encoding="utf-8")
    lsp_client.root = root
    await lsp_client.initialize_session(lsp.InitializeParams(
        capabilities=client_capabilities("visual-studio-code"), root_uri=root.as_uri(),
        initialization_options={"debounceMs": 0}))
    for path in (root / "inline" / "r.psl", root / "config" / "k.psl"):
        lsp_client.text_document_did_open(lsp.DidOpenTextDocumentParams(lsp.TextDocumentItem(
            uri=path.as_uri(), language_id="psl-rules", version=1, text=RULES)))
    yield
    await lsp_client.shutdown_session()


def _pos(text: str, needle: str, nth: int = 0) -> lsp.Position:
    at = -1
    for _ in range(nth + 1):
        at = text.index(needle, at + 1)
    return lsp.Position(text.count("\n", 0, at), at - (text.rfind("\n", 0, at) + 1))


def _texts(locations, root: Path) -> list[tuple[str, int, int]]:
    return sorted((Path(lsp_uri_path(loc.uri)).relative_to(root).as_posix(), loc.range.start.line,
                   loc.range.start.character) for loc in locations)


def lsp_uri_path(uri: str) -> str:
    from urllib.parse import unquote, urlparse

    return unquote(urlparse(uri).path)


def _apply(text: str, edits) -> str:
    lines = text.split("\n")
    starts = [0]
    for ln in lines[:-1]:
        starts.append(starts[-1] + len(ln) + 1)
    off = lambda p: starts[p.line] + p.character
    for e in sorted(edits, key=lambda e: off(e.range.start), reverse=True):
        text = text[:off(e.range.start)] + e.new_text + text[off(e.range.end):]
    return text


async def test_definition_goes_to_inline_and_dotted_declarations(client: LanguageClient):
    root = client.root
    uri = (root / "inline" / "r.psl").as_uri()
    for name, line, col in (("Knows", 2, 0), ("Lived", 3, 0), ("Home", 5, 1)):
        found = await client.text_document_definition_async(lsp.DefinitionParams(
            text_document=lsp.TextDocumentIdentifier(uri), position=_pos(RULES, name)))
        assert _texts(found, root) == [("inline/schema.toml", line, col)], name


async def test_references_and_rename_cover_every_dotted_key(client: LanguageClient):
    root = client.root
    uri = (root / "inline" / "r.psl").as_uri()
    refs = await client.text_document_references_async(lsp.ReferenceParams(
        text_document=lsp.TextDocumentIdentifier(uri), position=_pos(RULES, "Lived"),
        context=lsp.ReferenceContext(include_declaration=True)))
    assert [r for r in _texts(refs, root) if r[0].endswith(".toml")] == [
        ("inline/schema.toml", 3, 0), ("inline/schema.toml", 4, 0)]
    assert len([r for r in _texts(refs, root) if r[0].endswith(".psl")]) == 3
    edit = await client.text_document_rename_async(lsp.RenameParams(
        text_document=lsp.TextDocumentIdentifier(uri), position=_pos(RULES, "Lived"),
        new_name="Lives"))
    schema = _apply(SCHEMA, edit.changes[(root / "inline" / "schema.toml").as_uri()])
    assert "Lives.arity = 2\nLives.open = true" in schema and "Lived" not in schema
    assert _apply(RULES, edit.changes[uri]).count("Lives(") == 3
    edit = await client.text_document_rename_async(lsp.RenameParams(
        text_document=lsp.TextDocumentIdentifier(uri), position=_pos(RULES, "Home"),
        new_name="Residence"))
    assert '"Residence" = { arity = 2' in _apply(SCHEMA, edit.changes[(root / "inline" / "schema.toml").as_uri()])


async def test_rename_onto_an_inline_declaration_is_refused(client: LanguageClient):
    uri = (client.root / "inline" / "r.psl").as_uri()
    with pytest.raises(JsonRpcException, match="already exists"):
        await client.text_document_rename_async(lsp.RenameParams(
            text_document=lsp.TextDocumentIdentifier(uri), position=_pos(RULES, "Knows"),
            new_name="HOME"))


async def test_rename_from_the_schema_documents_inline_key(client: LanguageClient):
    path = client.root / "inline" / "schema.toml"
    client.text_document_did_open(lsp.DidOpenTextDocumentParams(lsp.TextDocumentItem(
        uri=path.as_uri(), language_id="toml", version=1, text=SCHEMA)))
    edit = await client.text_document_rename_async(lsp.RenameParams(
        text_document=lsp.TextDocumentIdentifier(path.as_uri()), position=_pos(SCHEMA, "Knows"),
        new_name="Friends"))
    assert "Friends = { args" in _apply(SCHEMA, edit.changes[path.as_uri()])
    rules_uri = (client.root / "inline" / "r.psl").as_uri()
    assert _apply(RULES, edit.changes[rules_uri]).startswith("1: Friends(A, B)")


async def test_runtime_config_declarations_for_definition_and_rename(client: LanguageClient):
    root = client.root
    uri = (root / "config" / "k.psl").as_uri()
    found = await client.text_document_definition_async(lsp.DefinitionParams(
        text_document=lsp.TextDocumentIdentifier(uri), position=_pos(RULES, "Knows")))
    assert _texts(found, root) == [("config/configs/run.yaml", 2, 2), ("config/run.json", 3, 18)]
    edit = await client.text_document_rename_async(lsp.RenameParams(
        text_document=lsp.TextDocumentIdentifier(uri), position=_pos(RULES, "Knows"),
        new_name="Friends"))
    yaml_text = _apply(CONFIG_YAML, edit.changes[(root / "config" / "configs" / "run.yaml").as_uri()])
    json_text = _apply(CONFIG_JSON, edit.changes[(root / "config" / "run.json").as_uri()])
    assert "  Friends/2:\n    observations" in yaml_text and '"Friends/2": {"observations"' in json_text
    assert _apply(RULES, edit.changes[uri]).startswith("1: Friends(A, B)")
    with pytest.raises(JsonRpcException, match="already exists"):
        await client.text_document_rename_async(lsp.RenameParams(
            text_document=lsp.TextDocumentIdentifier(uri), position=_pos(RULES, "Knows"),
            new_name="home"))
