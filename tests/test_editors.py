"""The editor snippets of docs/editors.md, tried in the editors that are installed.

Neovim: the Lua snippet for the installed version, run headless, opens a rule file
with an undeclared predicate; the diagnostic `pslc lsp` publishes must arrive in
Neovim's diagnostic list. Skips, saying why, where `nvim` is not installed.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("pygls", reason="the `lsp` extra (pygls) is not installed")

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "editors.md"

CHECK = r'''
vim.cmd("edit " .. os.getenv("PSL_FILE"))
local ok = vim.wait(60000, function() return #vim.diagnostic.get(0) > 0 end, 100)
local out = { "filetype=" .. vim.bo.filetype .. " ok=" .. tostring(ok) }
for _, d in ipairs(vim.diagnostic.get(0)) do
  table.insert(out, string.format("%d:%d %s", d.lnum + 1, d.col + 1, (d.message:gsub("\n.*", ""))))
end
io.stdout:write(table.concat(out, "\n") .. "\n")
vim.cmd("qa!")
'''


def _nvim_version(nvim: str) -> tuple[int, int]:
    out = subprocess.run([nvim, "--version"], capture_output=True, text=True, timeout=30,
                         check=False).stdout
    m = re.search(r"NVIM v(\d+)\.(\d+)", out)
    return (int(m.group(1)), int(m.group(2))) if m else (0, 0)


def _lua_blocks() -> list[str]:
    section = DOC.read_text(encoding="utf-8").split("## Neovim", 1)[1].split("\n## ", 1)[0]
    return re.findall(r"```lua\n(.*?)```", section, re.DOTALL)


def test_the_docs_have_both_neovim_snippets():
    blocks = _lua_blocks()
    assert len(blocks) == 2 and "vim.lsp.enable" in blocks[0] and "start_client" in blocks[1]


def test_neovim_snippet_gets_diagnostics_from_pslc_lsp(tmp_path):
    nvim = shutil.which("nvim")
    if nvim is None:
        pytest.skip("nvim is not installed (apt-get install neovim)")
    version = _nvim_version(nvim)
    if version < (0, 7):
        pytest.skip(f"Neovim {version} is older than the snippets (0.7+)")
    snippet = _lua_blocks()[0 if version >= (0, 11) else 1]
    (tmp_path / "init.lua").write_text(snippet, encoding="utf-8")
    (tmp_path / "check.lua").write_text(CHECK, encoding="utf-8")
    shutil.copy(ROOT / "rules" / "street" / "paper.schema.toml", tmp_path / "paper.schema.toml")
    rules = tmp_path / "bad.psl"
    rules.write_text("1: Foo(X) >> IsType(X, 'car') ^2\n", encoding="utf-8")
    bindir = str(Path(sys.executable).parent)  # `pslc` of this environment first on PATH
    env = dict(os.environ, PATH=bindir + os.pathsep + os.environ.get("PATH", ""), PSL_FILE=str(rules),
               HOME=str(tmp_path), XDG_CONFIG_HOME=str(tmp_path), XDG_STATE_HOME=str(tmp_path),
               XDG_DATA_HOME=str(tmp_path))
    if shutil.which("pslc", path=env["PATH"]) is None:
        pytest.skip("no `pslc` command on PATH")
    done = subprocess.run([nvim, "--headless", "-u", str(tmp_path / "init.lua"), "-c",
                           f"luafile {tmp_path / 'check.lua'}"], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=120, check=False)
    out = done.stdout + done.stderr
    assert "filetype=psl ok=true" in out, out
    assert re.search(r"^1:4 undeclared predicate `Foo`", out, re.MULTILINE), out
