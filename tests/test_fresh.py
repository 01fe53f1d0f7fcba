"""What a fresh interpreter, a fresh venv or an installed wheel sees: nothing may lean on what a
test runner (or ``python -m``) happened to import first, nor on the source tree."""

from __future__ import annotations

import ast
import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _bare(code: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    """Run ``code`` in an isolated interpreter without site (``-I -S``): only the modules the
    interpreter itself needs are imported, unlike under pytest or ``python -m``."""
    path = [str(ROOT)] + [p for p in sys.path if p and Path(p).is_dir() and p != str(ROOT)]
    prelude = f"import sys; sys.path[:0] = {json.dumps(path)}\n"
    return subprocess.run([sys.executable, "-I", "-S", "-c", prelude + code], capture_output=True,
                          text=True, cwd=cwd or ROOT, timeout=120)


def test_a_bare_interpreter_has_not_imported_importlib_util():
    r = _bare("print('importlib.util' in sys.modules)")
    assert r.stdout.strip() == "False", r.stderr


@pytest.mark.parametrize("argv", [["--version"], ["--help"], ["lint", "rules/street/paper.psl"],
                                  ["rules"], ["rule", "PSL201"], ["fmt", "--check", "rules"]])
def test_the_cli_entry_point_runs_in_a_bare_interpreter(argv):
    # what the `pslc` console script does: `from pslc.cli import main; sys.exit(main())`
    r = _bare(f"from pslc.cli import main; sys.exit(main({argv!r}))")
    assert "internal error" not in r.stderr and "Traceback" not in r.stderr, r.stderr
    assert r.returncode == 0, r.stdout + r.stderr


def test_every_subcommand_loads_in_a_bare_interpreter():
    from pslc.cli import COMMANDS

    r = _bare("from pslc.cli import COMMANDS, cli, main\n"
              "for name in COMMANDS:\n"
              "    code = main([name, '--help'])\n"
              "    print('@@', name, code)\n")
    assert r.returncode == 0, r.stderr
    lines = dict(line.split()[1:] for line in r.stdout.splitlines() if line.startswith("@@ "))
    assert lines == {name: "0" for name in COMMANDS}, r.stdout + r.stderr


def _implicit_submodule_uses() -> dict[str, set[tuple[str, str]]]:
    """``top.sub`` attribute uses, in pslc's modules, of a bare ``import top`` whose ``sub`` is a
    submodule that the module does not import itself: {top: {(sub, file)}}."""
    found: dict[str, set[tuple[str, str]]] = {}
    for p in sorted((ROOT / "pslc").rglob("*.py")):
        tree = ast.parse(p.read_text(encoding="utf-8"))
        bare, explicit = set(), set()
        for n in ast.walk(tree):
            if isinstance(n, ast.Import):
                for a in n.names:
                    if a.asname is None:
                        bare.add(a.name.split(".")[0])
                        parts = a.name.split(".")
                        explicit.update(".".join(parts[:i]) for i in range(2, len(parts) + 1))
            elif isinstance(n, ast.ImportFrom) and n.module and n.level == 0:
                explicit.add(n.module)
                explicit.update(f"{n.module}.{a.name}" for a in n.names)
        for n in ast.walk(tree):
            if (isinstance(n, ast.Attribute) and isinstance(n.value, ast.Name)
                    and n.value.id in bare and f"{n.value.id}.{n.attr}" not in explicit):
                try:
                    spec = importlib.util.find_spec(f"{n.value.id}.{n.attr}")
                except (ImportError, ValueError):
                    spec = None
                if spec is not None:
                    found.setdefault(n.value.id, set()).add((n.attr, p.relative_to(ROOT).as_posix()))
    return found


def test_no_module_uses_a_submodule_it_did_not_import():
    """`import importlib` then `importlib.util.find_spec(...)` works only where something else
    imported importlib.util first (pytest does): every such use must import the submodule."""
    uses = _implicit_submodule_uses()
    missing = []
    for top, pairs in sorted(uses.items()):
        subs = sorted({s for s, _ in pairs})
        r = _bare(f"import json, {top}\n"
                  f"print(json.dumps([s for s in {subs!r} if not hasattr({top}, s)]))")
        assert r.returncode == 0, r.stderr
        gone = set(json.loads(r.stdout.strip()))
        missing += [f"{f}: {top}.{s}" for s, f in sorted(pairs) if s in gone]
    assert not missing, "import the submodule explicitly: " + ", ".join(missing)


def test_the_detector_finds_the_bug_it_is_for(tmp_path, monkeypatch):
    bad = tmp_path / "pslc"
    bad.mkdir()
    (bad / "m.py").write_text("import importlib\nimportlib.util.find_spec('x')\n")
    monkeypatch.setattr(sys.modules[__name__], "ROOT", tmp_path)
    assert _implicit_submodule_uses() == {"importlib": {("util", "pslc/m.py")}}


def test_shipped_rules_are_found_without_the_source_tree(tmp_path):
    """From another folder the shipped rule files are still listed and copied."""
    r = _bare("from pslc.cli import main; sys.exit(main(['rules', 'copy', 'paper', '-o', 'r']))",
              cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "r" / "paper.psl").read_bytes() == (ROOT / "rules/street/paper.psl").read_bytes()
    assert (tmp_path / "r" / "paper.schema.toml").is_file()


def test_docs_are_listed_and_printed(tmp_path):
    """`pslc docs` lists the pages the wheel ships, `pslc docs NAME` prints one (issue 14:
    messages point at `pslc docs NAME`, which a wheel user has, not at docs/*.md paths)."""
    r = _bare("from pslc.cli import main; sys.exit(main(['docs']))", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    listed = {line.split()[0] for line in r.stdout.splitlines() if line.strip()}
    assert listed == {p.stem for p in (ROOT / "docs").glob("*.md")}
    r = _bare("from pslc.cli import main; sys.exit(main(['docs', 'experiment']))", cwd=tmp_path)
    assert r.returncode == 0 and r.stdout == (ROOT / "docs/experiment.md").read_text(encoding="utf-8")
    r = _bare("from pslc.cli import main; sys.exit(main(['docs', 'nope']))", cwd=tmp_path)
    assert r.returncode == 1 and "`pslc docs` lists them" in r.stderr


def test_messages_name_docs_a_wheel_user_has():
    """No help text or message points at a docs/*.md path (absent from an installed wheel);
    every `pslc docs NAME` they name exists."""
    import ast
    import re

    pages = {p.stem for p in (ROOT / "docs").glob("*.md")}
    bad, named = [], set()
    for path in sorted((ROOT / "pslc").rglob("*.py")):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        docstrings = {id(n.body[0].value) for n in ast.walk(tree)
                      if isinstance(n, (ast.Module, ast.FunctionDef, ast.ClassDef, ast.AsyncFunctionDef))
                      and n.body and isinstance(n.body[0], ast.Expr) and isinstance(n.body[0].value, ast.Constant)}
        commands = {id(n.body[0].value) for n in ast.walk(tree)
                    if isinstance(n, ast.FunctionDef) and any("command" in ast.unparse(d) for d in n.decorator_list)
                    and n.body and isinstance(n.body[0], ast.Expr)}
        # the headers of configs/*.yaml: files of the checkout, which has docs/ beside them
        in_checkout = {id(c) for n in ast.walk(tree) if isinstance(n, ast.Assign)
                       and any(isinstance(x, ast.Name) and x.id == "_PRESET_HEADERS" for x in n.targets)
                       for c in ast.walk(n.value)}
        for node in ast.walk(tree):
            if isinstance(node, ast.Constant) and isinstance(node.value, str):
                if id(node) in in_checkout or (id(node) in docstrings and id(node) not in commands):
                    continue  # a docstring for developers (a command's docstring is its --help)
                named.update(re.findall(r"`pslc docs ([a-z]\w*)`", node.value))
                if re.search(r"docs/\w+\.md", node.value) and "/lsp/" not in path.as_posix():
                    bad.append(f"{path.relative_to(ROOT)}:{node.lineno}")
    assert bad == []
    assert named and named <= pages
