"""Docs: docs/codes.md is generated from the registry and current; every code is documented;
the public docstring examples run."""

from __future__ import annotations

import doctest
import importlib
import re
from pathlib import Path

import pytest

from pslc import codes

ROOT = Path(__file__).resolve().parents[1]


def test_codes_md_is_current():
    path = ROOT / "docs" / "codes.md"
    assert path.read_text(encoding="utf-8") == codes.markdown(), \
        "docs/codes.md is stale: run `python -m pslc.codes > docs/codes.md`"


@pytest.mark.parametrize("code", sorted(codes.registry()))
def test_every_code_is_documented(code):
    c = codes.registry()[code]
    assert re.fullmatch(r"PSL\d{3}", c.code)
    assert re.fullmatch(r"[a-z0-9]+(-[a-z0-9]+)*", c.name)
    assert c.summary and not c.summary.endswith(".")
    assert c.what or c.example, f"{code} needs `what` or `example`"
    assert codes.lookup(c.name) is c and codes.lookup(c.code.lower()) is c


@pytest.mark.parametrize("module", [
    "pslc.syntax.unparse", "pslc.lint", "pslc.model.policy", "pslc.lint.registry", "pslc.config",
    "pslc.api",
])
def test_doctests(module, monkeypatch):
    monkeypatch.chdir(ROOT)
    result = doctest.testmod(importlib.import_module(module))
    assert result.failed == 0


def test_guide_mentions_every_command_and_exit_code():
    guide = (ROOT / "docs" / "guide.md").read_text(encoding="utf-8")
    for needle in ("pslc lint", "pslc fmt", "pslc rule", "--strict", "--check", "--diff",
                   "[tool.pslc.lint]", "pslc.toml", "noqa", "duplicates"):
        assert needle in guide
    language = (ROOT / "docs" / "language.md").read_text(encoding="utf-8")
    for needle in ("grammar/psl.lark", "greedy", "float32", "%", "duplicate", "Juxtaposed coefficients"):
        assert needle in language
