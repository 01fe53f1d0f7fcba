"""The shape of the tree: the import contract, no cycles, size limits (docs/design.md, "Layers")."""

import ast
import shutil
import subprocess
import sys
from collections import defaultdict
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PKG = ROOT / "pslc"

MODULE_LINES = 800          # any module of pslc/
SYNTAX_MODULE_LINES = 500   # a module of pslc/syntax/
FUNCTION_LINES = 120

# Known excesses, each to be removed when its function is split (a test below fails when an
# entry is no longer needed, so the list only shrinks).
KNOWN_LONG_MODULES: set[str] = set()
KNOWN_LONG_FUNCTIONS = {
    "pslc.experiment.report.write_report",  # being split on the camvid branch
}


def _modules() -> dict[str, Path]:
    out = {}
    for p in sorted(PKG.rglob("*.py")):
        parts = list(p.relative_to(ROOT).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = p
    return out


def _package(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "pslc"


def _imports(path: Path):
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            for a in node.names:
                yield a.name
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            yield node.module
            for a in node.names:
                yield f"{node.module}.{a.name}"


def package_graph() -> dict[str, set[str]]:
    """Package -> the packages of pslc it imports (every import statement, lazy ones too)."""
    mods = _modules()
    graph: dict[str, set[str]] = defaultdict(set)
    for m, p in mods.items():
        for name in _imports(p):
            if name in mods and _package(name) != _package(m):
                graph[_package(m)].add(_package(name))
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one node (iterative Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    on_stack: set[str] = set()
    stack: list[str] = []
    out: list[list[str]] = []
    nodes = sorted(set(graph) | {b for bs in graph.values() for b in bs})
    for root in nodes:
        if root in index:
            continue
        work = [(root, iter(sorted(graph.get(root, ()))))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on_stack.add(root)
        while work:
            v, it = work[-1]
            w = next(it, None)
            if w is not None:
                if w not in index:
                    index[w] = low[w] = len(index)
                    stack.append(w)
                    on_stack.add(w)
                    work.append((w, iter(sorted(graph.get(w, ())))))
                elif w in on_stack:
                    low[v] = min(low[v], index[w])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[v])
            if low[v] == index[v]:
                comp = []
                while True:
                    x = stack.pop()
                    on_stack.discard(x)
                    comp.append(x)
                    if x == v:
                        break
                if len(comp) > 1:
                    out.append(sorted(comp))
    return out


def test_cycle_finder_finds_a_cycle():
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert cycles({"a": {"b"}, "b": set()}) == []


def test_no_cycles_between_packages():
    assert cycles(package_graph()) == []


def test_no_private_names_imported_across_packages():
    mods = _modules()
    bad = []
    for m, p in mods.items():
        for node in ast.walk(ast.parse(p.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("pslc."):
                if _package(node.module) == _package(m):
                    continue
                private_module = any(part.startswith("_") for part in node.module.split(".")[2:])
                private_names = [a.name for a in node.names if a.name.startswith("_")]
                if private_module or private_names:
                    bad.append(f"{m}: from {node.module} import {', '.join(a.name for a in node.names)}")
    assert bad == []


def _long_modules() -> dict[str, int]:
    out = {}
    for m, p in _modules().items():
        n = p.read_text(encoding="utf-8").count("\n")
        limit = SYNTAX_MODULE_LINES if m.startswith("pslc.syntax.") else MODULE_LINES
        if n > limit:
            out[m] = n
    return out


def _long_functions() -> dict[str, int]:
    out = {}
    for m, p in _modules().items():
        for node in ast.walk(ast.parse(p.read_text(encoding="utf-8"))):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                n = node.end_lineno - node.lineno + 1
                if n > FUNCTION_LINES:
                    out[f"{m}.{node.name}"] = n
    return out


def test_module_sizes():
    long = _long_modules()
    new = {m: n for m, n in long.items() if m not in KNOWN_LONG_MODULES}
    assert new == {}, f"modules over {MODULE_LINES} lines ({SYNTAX_MODULE_LINES} in pslc/syntax): split them"
    assert set(KNOWN_LONG_MODULES) <= set(long), "a known long module got short: remove it from the list"


def test_function_sizes():
    long = _long_functions()
    new = {f: n for f, n in long.items() if f not in KNOWN_LONG_FUNCTIONS}
    assert new == {}, f"functions over {FUNCTION_LINES} lines: split them"
    assert set(KNOWN_LONG_FUNCTIONS) <= set(long), "a known long function got short: remove it from the list"


# What the contract may ignore: plugin registration only (the lint checks register themselves
# with the registry, which imports them to run the registrations).
ALLOWED_IGNORES = {"pslc.lint.registry -> pslc.lint.checks"}


def _contracts() -> list[dict]:
    import tomllib

    return tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["tool"]["importlinter"]["contracts"]


def test_contract_ignores_only_plugin_registration():
    ignored = {c["name"]: set(c.get("ignore_imports", ())) for c in _contracts()}
    layers = [n for n in ignored if n.startswith("The layers")]
    assert layers and ignored[layers[0]] == set(), "the layers contract ignores no import"
    every = set().union(*ignored.values())
    assert every == ALLOWED_IGNORES, f"exceptions in the import contract: {sorted(every ^ ALLOWED_IGNORES)}"


def test_import_contract():
    """The layers, no cycles and private modules, as `lint-imports` checks them (pyproject.toml)."""
    pytest.importorskip("importlinter", reason="import-linter is in the [dev] extra")
    exe = shutil.which("lint-imports") or str(Path(sys.executable).with_name("lint-imports"))
    run = subprocess.run([exe, "--config", str(ROOT / "pyproject.toml"), "--no-cache"], cwd=ROOT,
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stdout[-4000:] + run.stderr[-2000:]
    assert "3 kept, 0 broken" in run.stdout
