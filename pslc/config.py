"""Configuration: one pydantic ``PslcConfig``, read once at the edge and passed down.

Sources, nearest first, searching upwards from the rule file's folder:

* ``pslc.toml`` (sections without the ``tool.pslc`` prefix: ``[lint]``), then
* ``pyproject.toml`` that has a ``[tool.pslc]`` table (``[tool.pslc.lint]``).

Lint keys may also sit directly in ``[tool.pslc]`` (or at the top of
``pslc.toml``). Keys are written with dashes or underscores. Only the ``lint`` and ``fmt``
settings are read from a configuration file; the grounding, solver and learning
settings are command-line options (and arguments of the library calls). Other
sections are accepted and ignored.

Example:
    >>> cfg = PslcConfig.model_validate({"lint": {"ignore": ["PSL201"], "duplicates": "sum"}})
    >>> cfg.lint.duplicates, cfg.lint.ignore
    ('sum', ['PSL201'])
"""

from __future__ import annotations

import functools
import os
import re
import tomllib
from pathlib import Path
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

from pslc.diagnostics import Diagnostic
from pslc.errors import ConfigError

CONFIG_FILES = ("pslc.toml", "pyproject.toml")


def _kebab(name: str) -> str:
    return name.replace("_", "-")


def check_code_patterns(patterns: list[str], where: str) -> list[str]:
    """Validate codes, names, prefixes (``PSL2``) or ``ALL``; raises ``ValueError``."""
    from pslc.codes import lookup, registry

    out = []
    for raw in patterns:
        pat = raw.strip()
        if pat.upper() == "ALL" or lookup(pat) is not None:
            out.append(pat)
            continue
        if re.fullmatch(r"PSL\d{0,2}", pat.upper()) and any(c.startswith(pat.upper()) for c in registry()):
            out.append(pat.upper())
            continue
        raise ValueError(f"unknown code `{pat}` in `{where}`")
    return out


class LintConfig(BaseModel):
    """``[tool.pslc.lint]``: which diagnostics are reported and how duplicates are handled."""

    model_config = ConfigDict(extra="forbid", alias_generator=_kebab, populate_by_name=True)

    select: list[str] = Field(default_factory=lambda: ["ALL"])
    ignore: list[str] = Field(default_factory=list)
    strict: bool = False
    duplicates: Literal["first", "sum"] = "first"
    weight_ratio: float = Field(default=0.01, gt=0.0, lt=1.0)
    per_file_ignores: dict[str, list[str]] = Field(default_factory=dict)

    @field_validator("select", "ignore")
    @classmethod
    def _codes(cls, v: list[str], info) -> list[str]:
        return check_code_patterns(v, f"lint.{_kebab(info.field_name)}")

    @field_validator("per_file_ignores")
    @classmethod
    def _per_file(cls, v: dict[str, list[str]]) -> dict[str, list[str]]:
        return {k: check_code_patterns(codes, f"lint.per-file-ignores.{k}") for k, codes in v.items()}


class FmtConfig(BaseModel):
    """``[tool.pslc.fmt]``: which files ``pslc fmt`` leaves as they are."""

    model_config = ConfigDict(extra="forbid", alias_generator=_kebab, populate_by_name=True)

    exclude: list[str] = Field(
        default_factory=list,
        description="glob patterns, relative to the config file's folder, of rule files kept "
                    "verbatim (e.g. a rule set copied from a paper); fmt skips them with a note")


class PslcConfig(BaseModel):
    """pslc's configuration file: the ``lint`` and ``fmt`` sections (others are accepted and ignored)."""

    model_config = ConfigDict(extra="allow")

    lint: LintConfig = Field(default_factory=LintConfig)
    fmt: FmtConfig = Field(default_factory=FmtConfig)
    path: str | None = Field(default=None, exclude=True)

    @property
    def root(self) -> Path | None:
        """The folder of the config file (per-file-ignores patterns are relative to it)."""
        return Path(self.path).parent if self.path else None


_LINT_KEYS = {f for name in LintConfig.model_fields for f in (name, _kebab(name))}


def _display(path: Path) -> str:
    """``path`` relative to the working directory when it lies below it."""
    try:
        return Path(path).resolve().relative_to(Path.cwd().resolve()).as_posix()
    except (ValueError, OSError, RuntimeError):  # RuntimeError: a symlink loop (Python 3.11)
        return str(path)


def _error(path: Path, text: str, message: str, key: str | None = None) -> ConfigError:
    line = None
    if key:
        m = re.search(rf"^\s*{re.escape(key)}\s*=", text, re.MULTILINE)
        if m:
            line = text.count("\n", 0, m.start()) + 1
    return ConfigError(Diagnostic("PSL290", message, path=_display(path), line=line,
                                  column=1 if line else None,
                                  help="see `pslc rule invalid-settings`, and `pslc docs guide` (\"Configuration\")"))


def _section(path: Path, raw: dict) -> dict | None:
    """The pslc table of a parsed file, or ``None`` when it has none."""
    if path.name == "pyproject.toml":
        tool = raw.get("tool")
        table = tool.get("pslc") if isinstance(tool, dict) else None
        return dict(table) if isinstance(table, dict) else None
    return dict(raw)


def config_from_file(path: Path | str) -> PslcConfig:
    """Read and validate one ``pslc.toml`` or ``pyproject.toml``.

    Raises:
        ConfigError: a PSL290 diagnostic for unreadable TOML or invalid values.
    """
    path = Path(path)
    from pslc.textio import not_a_regular_file

    kind = not_a_regular_file(path)
    if kind not in (None, "missing"):  # a FIFO would block, /dev/zero never end
        raise _error(path, "", f"cannot read config file: `{path}` is {kind}, not a file")
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise _error(path, "", f"cannot read config file: {e}")
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        m = re.search(r"line (\d+)", str(e))
        raise ConfigError(Diagnostic("PSL290", f"invalid TOML: {e}", path=_display(path),
                                     line=int(m.group(1)) if m else None))
    table = _section(path, raw)
    if table is None:
        return PslcConfig(path=str(path))
    lint = table.get("lint", {})
    if not isinstance(lint, dict):
        raise _error(path, text, "`lint` must be a table", "lint")
    lint = dict(lint)
    for key in [k for k in table if k in _LINT_KEYS]:
        lint.setdefault(key, table.pop(key))
    table["lint"] = lint
    try:
        return PslcConfig.model_validate({**table, "path": str(path)})
    except ValidationError as e:
        first = e.errors()[0]
        loc = [str(x) for x in first["loc"]]
        msg = str(first["msg"]).removeprefix("Value error, ")
        if first["type"] == "extra_forbidden":
            msg = f"unknown key `{loc[-1]}`"
        elif not msg.startswith("unknown code"):
            msg = f"`{'.'.join(loc[:2])}`: {msg[:1].lower() + msg[1:]}"
        raise _error(path, text, msg, loc[1] if len(loc) > 1 else None)


def find_config(start: Path | str) -> Path | None:
    """The nearest ``pslc.toml``, or ``pyproject.toml`` with ``[tool.pslc]``, at or above ``start``."""
    here = Path(os.path.realpath(start))  # (Path.resolve raises on a symlink loop in Python 3.11)
    if here.is_file() or not here.exists():
        here = here.parent
    for folder in (here, *here.parents):
        for name in CONFIG_FILES:
            cand = folder / name
            if not cand.is_file():
                continue
            if name == "pyproject.toml" and not _has_pslc_table(cand):
                continue
            return cand
    return None


def _has_pslc_table(path: Path) -> bool:
    try:
        return "[tool.pslc" in path.read_text(encoding="utf-8", errors="replace")
    except OSError:
        return False


@functools.lru_cache(maxsize=64)
def _cached(path: str, mtime: float) -> PslcConfig:
    return config_from_file(path)


def load_config(path: Path | str | None = None, start: Path | str | None = None) -> PslcConfig:
    """An explicit config file, else the nearest one above ``start``, else the defaults."""
    if path is None and start is not None:
        path = find_config(start)
    if path is None:
        return PslcConfig()
    p = Path(path)
    try:
        mtime = p.stat().st_mtime
    except OSError:
        return config_from_file(p)  # raises the readable error
    return _cached(str(p), mtime)
