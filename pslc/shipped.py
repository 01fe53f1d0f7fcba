"""The rule files shipped with pslc (``rules/`` in the source tree, ``pslc/_rules`` in the wheel).

Each is named by its path under ``rules/`` without the suffix: ``street/paper``,
``examples/social``. A rule file's schema (``<stem>.schema.toml``, or the folder's shared
schema) travels with it.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path


def rules_root() -> Path:
    """The folder holding the shipped rule files: the installed package's copy, else the repo's."""
    from importlib import resources

    try:
        packaged = resources.files("pslc").joinpath("_rules")
        if packaged.is_dir():
            return Path(str(packaged))
    except (ModuleNotFoundError, TypeError):
        pass
    return Path(__file__).resolve().parents[1] / "rules"


@dataclass(frozen=True)
class ShippedRules:
    name: str            # "street/paper"
    path: Path           # the .psl file
    schema: Path | None  # the schema file used with it, if any
    summary: str         # the file's first comment line, or ""


# Files that carry no comment of their own (paper.psl is the appendix verbatim, on purpose).
_DESCRIBED = {"street/paper": "The paper's rule set, verbatim from its appendix (Adilova et al. 2021)."}


def _summary(path: Path) -> str:
    for line in path.read_text(encoding="utf-8").splitlines():
        s = line.strip()
        if s.startswith(("//", "#")):
            return s.lstrip("/#").strip()
        if s:
            return ""
    return ""


def shipped_rules() -> list[ShippedRules]:
    """Every shipped rule file, sorted by name."""
    from pslc.model.schema import find_schema

    root = rules_root()
    out = []
    for p in sorted(root.rglob("*.psl")):
        name = p.relative_to(root).with_suffix("").as_posix()
        out.append(ShippedRules(name, p, find_schema(p), _DESCRIBED.get(name) or _summary(p)))
    return out


def find_shipped(name: str) -> ShippedRules | None:
    """The shipped rule file called ``name`` (``street/paper``; a unique stem such as ``paper``
    also works)."""
    name = name.removesuffix(".psl")
    every = shipped_rules()
    exact = [r for r in every if r.name == name]
    if exact:
        return exact[0]
    by_stem = [r for r in every if r.name.rsplit("/", 1)[-1] == name]
    return by_stem[0] if len(by_stem) == 1 else None


# -- the documentation ---------------------------------------------------------------------
def docs_root() -> Path:
    """The folder holding the documentation: the installed package's copy (``pslc/_docs``,
    the wheel ships ``docs/``), else the repo's ``docs/``."""
    from importlib import resources

    try:
        packaged = resources.files("pslc").joinpath("_docs")
        if packaged.is_dir():
            return Path(str(packaged))
    except (ModuleNotFoundError, TypeError):
        pass
    return Path(__file__).resolve().parents[1] / "docs"


@dataclass(frozen=True)
class ShippedDoc:
    name: str   # "experiment" (docs/experiment.md)
    path: Path
    title: str  # the first heading


def shipped_docs() -> list[ShippedDoc]:
    """Every page of the documentation, sorted by name."""
    out = []
    for p in sorted(docs_root().glob("*.md")):
        first = p.read_text(encoding="utf-8").split("\n", 1)[0]
        out.append(ShippedDoc(p.stem, p, first.lstrip("#").strip()))
    return out


def find_doc(name: str) -> ShippedDoc | None:
    """The page called ``name`` (``experiment``, ``experiment.md`` or ``docs/experiment.md``)."""
    stem = name.removeprefix("docs/").removesuffix(".md")
    return next((d for d in shipped_docs() if d.name == stem), None)
