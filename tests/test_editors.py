"""The editor snippets of docs/editors.md, tried in the editors that are installed.

Neovim: the Lua snippet for the installed version, run headless, opens a rule file
with an undeclared predicate; the diagnostic `pslc lsp` publishes must arrive in
Neovim's diagnostic list. Emacs: editors/emacs/psl-rules.el (the snippet of the docs)
in batch mode, with eglot; the diagnostic must arrive in flymake's list. Each skips,
saying why, where the editor (or eglot) is not installed.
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


EMACS_EL = ROOT / "editors" / "emacs" / "psl-rules.el"

EMACS_CHECK = r"""
(require 'package)
(package-initialize)  ; ELPA packages (Debian's elpa-eglot: its site-start file activates it)
(load (getenv "PSL_EL") nil t)
(require 'eglot)
(find-file (getenv "PSL_FILE"))
(let ((tries 0))
  (while (and (< tries 600) (null (flymake-diagnostics)))
    (setq tries (1+ tries))
    (run-hooks 'post-command-hook)  ; batch mode runs no commands: eglot-ensure and
    (when (bound-and-true-p flymake-mode) (flymake-start))  ; flymake wait for one
    (accept-process-output nil 0.1)))
(princ (format "mode=%s eglot=%s\n" major-mode (and (bound-and-true-p eglot--managed-mode) t)))
(dolist (d (flymake-diagnostics))
  (let ((beg (flymake-diagnostic-beg d)))
    (princ (format "%d:%d %s\n" (line-number-at-pos beg)
                   (save-excursion (goto-char beg) (1+ (current-column)))
                   (car (split-string (flymake-diagnostic-text d) "\n"))))))
(kill-emacs 0)
"""


def _elisp_blocks() -> list[str]:
    section = DOC.read_text(encoding="utf-8").split("## Emacs", 1)[1].split("\n## ", 1)[0]
    return re.findall(r"```elisp\n(.*?)```", section, re.DOTALL)


def test_the_docs_show_the_emacs_file():
    assert _elisp_blocks()[0] == EMACS_EL.read_text(encoding="utf-8")


def _emacs_with_eglot(emacs: str, env: dict) -> str | None:
    """Why Emacs cannot run the check (``None``: it can)."""
    code = "(progn (require 'package) (package-initialize) (princ (if (require 'eglot nil t) 'eglot 'none)))"
    probe = subprocess.run([emacs, "--batch", "--eval", code],
                           capture_output=True, text=True, timeout=120, env=env, check=False)
    if "eglot" not in probe.stdout:
        return f"eglot is not installed for {emacs} (apt-get install elpa-eglot, or Emacs 29+)"
    return None


def test_emacs_eglot_gets_diagnostics_from_pslc_lsp(tmp_path):
    emacs = shutil.which("emacs")
    if emacs is None:
        pytest.skip("emacs is not installed (apt-get install emacs-nox elpa-eglot)")
    shutil.copy(ROOT / "rules" / "street" / "paper.schema.toml", tmp_path / "paper.schema.toml")
    rules = tmp_path / "bad.psl"
    rules.write_text("1: Foo(X) >> IsType(X, 'car') ^2\n", encoding="utf-8")
    (tmp_path / "check.el").write_text(EMACS_CHECK, encoding="utf-8")
    bindir = str(Path(sys.executable).parent)  # `pslc` of this environment first on PATH
    env = dict(os.environ, PATH=bindir + os.pathsep + os.environ.get("PATH", ""), PSL_FILE=str(rules),
               PSL_EL=str(EMACS_EL), HOME=str(tmp_path))
    if shutil.which("pslc", path=env["PATH"]) is None:
        pytest.skip("no `pslc` command on PATH")
    why = _emacs_with_eglot(emacs, env)
    if why is not None:
        pytest.skip(why)
    done = subprocess.run([emacs, "--batch", "-l", str(tmp_path / "check.el")], cwd=tmp_path,
                          env=env, capture_output=True, text=True, timeout=180, check=False)
    out = done.stdout + done.stderr
    assert "mode=psl-mode eglot=t" in out, out
    # (eglot writes the source and the code before the message)
    assert re.search(r"^1:4 pslc \[PSL101\]: undeclared predicate `Foo`", out, re.MULTILINE), out
