"""The registry of every diagnostic code, one module per band.

Bands: PSL0xx syntax, PSL1xx resolution, PSL2xx lint, PSL3xx audit,
PSL4xx data and grounding, PSL5xx solver, PSL6xx scenes and images,
PSL7xx learning and experiments. Each code has a kebab-case name that is accepted
wherever a code is. ``docs/codes.md`` is generated from this registry
(``python -m pslc.codes > docs/codes.md``) and a test checks it is current.
"""

from __future__ import annotations

import enum
import functools
import importlib
from dataclasses import dataclass


class Severity(str, enum.Enum):
    """How bad a diagnostic is (every code has one)."""

    ERROR = "error"
    WARNING = "warning"
    INFO = "info"

    @property
    def rank(self) -> int:
        return {"error": 2, "warning": 1, "info": 0}[self.value]


BANDS = ("syntax", "resolve", "lint", "audit", "data", "scale", "solver", "scene", "learn")


@dataclass(frozen=True)
class Code:
    """A registered diagnostic code and its documentation (ruff's sections)."""

    code: str
    name: str
    severity: Severity
    summary: str
    what: str = ""
    why: str = ""
    example: str = ""
    instead: str = ""

    def doc(self) -> str:
        parts = [f"# {self.code} `{self.name}` ({self.severity.value})", "", self.summary, ""]
        if self.what:
            parts += ["## What it does", self.what, ""]
        if self.why:
            parts += ["## Why is this bad?", self.why, ""]
        if self.example:
            parts += ["## Example", "```", self.example.strip("\n"), "```", ""]
        if self.instead:
            parts += ["## Use instead", "```", self.instead.strip("\n"), "```", ""]
        return "\n".join(parts).rstrip() + "\n"


@functools.cache
def registry() -> dict[str, Code]:
    out: dict[str, Code] = {}
    for band in BANDS:
        try:
            mod = importlib.import_module(f"pslc.codes.{band}")
        except ModuleNotFoundError:
            continue
        for c in mod.CODES:
            if c.code in out:
                raise RuntimeError(f"duplicate diagnostic code {c.code}")
            out[c.code] = c
    return dict(sorted(out.items()))


@functools.cache
def _by_name() -> dict[str, Code]:
    return {c.name: c for c in registry().values()}


@functools.lru_cache(maxsize=4096)
def lookup(code_or_name: str) -> Code | None:
    """Find a code by its code (``PSL201``) or its name (``singleton-variable``).

    Memoised: every diagnostic looks up its code (the registry never changes).
    """
    key = code_or_name.strip()
    return registry().get(key.upper()) or _by_name().get(key.lower())


def markdown() -> str:
    """The text of ``docs/codes.md``."""
    lines = ["# Diagnostic codes", "",
             "Generated from `pslc/codes/` by `python -m pslc.codes`; do not edit by hand.", "",
             "| code | name | severity | summary |", "| --- | --- | --- | --- |"]
    for c in registry().values():
        lines.append(f"| [{c.code}](#{c.code.lower()}) | `{c.name}` | {c.severity.value} | {c.summary} |")
    lines.append("")
    for c in registry().values():
        lines.append(f'<a id="{c.code.lower()}"></a>')
        lines.append(c.doc().replace("# ", "## ", 1).replace("\n## ", "\n### "))
    return "\n".join(lines)
