"""A memory budget for grounding: refuse a rule before allocating what would not fit.

The ground-count limit (PSL450) counts groundings, but memory is what runs out: a
rule estimated at 25 M groundings (under the 50 M default) needs about 4 GB to ground
and solve. The budget is ``--max-memory`` (``GroundConfig.max_memory``) or, when not
given, the memory available when grounding starts (``MemAvailable``, a cgroup's
``memory.max`` and the process's address-space limit, whichever is least). Each rule's
estimate, and the exact size of every join before its arrays are allocated, is
priced in bytes against it (PSL455).

The prices are measured. Grounding alone takes about 150 B per grounding (the issue's
``L(X, K) & L(Y, K)`` rule: 3.8 GB at 25 M); the paper model peaks at about 140 B per
ground rule, solving included (docs/benchmarks.md), because screening leaves most hinges
out of the solve; the worst case is a program whose hinges are all active in one block:
``L(X, K) & L(Y, K) >> T(K)`` over 1,500 rows (2.25 M ground rules) peaked at 2.65 GB,
about 1,150 B per ground rule above start-up. :data:`BYTES_PER_GROUNDING` prices that
worst case (a refusal can be overridden with ``--max-memory``); :func:`join_bytes`
prices the transient index arrays of a join.
"""

from __future__ import annotations

import os
import re

BYTES_PER_GROUNDING = 1200
_UNITS = {"": 1, "k": 1 << 10, "m": 1 << 20, "g": 1 << 30, "t": 1 << 40}


def join_bytes(rows: int, n_vars: int) -> int:
    """Peak bytes of a join producing ``rows`` bindings of ``n_vars`` variables: five
    int64 index arrays and two int32 copies of the result."""
    return int(rows) * (40 + 8 * max(n_vars, 1))


def parse_size(text: str) -> int:
    """``"4G"``, ``"512M"``, ``"1.5g"``, ``"1000000"`` -> bytes; ValueError otherwise."""
    m = re.fullmatch(r"\s*(\d+(?:\.\d+)?)\s*([kmgt]?)i?b?\s*", str(text).lower())
    if m is None:
        raise ValueError(f"{text!r} is not a size (use e.g. 4G, 512M)")
    value = float(m.group(1)) * _UNITS[m.group(2)]
    if value < 1:
        raise ValueError(f"{text!r} is not a positive size")
    return int(value)


def format_size(n: float) -> str:
    for unit, scale in (("GB", 1 << 30), ("MB", 1 << 20), ("kB", 1 << 10)):
        if n >= scale:
            return f"{n / scale:.1f} {unit}"
    return f"{int(n)} B"


def _meminfo_available() -> int | None:
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return None


def _cgroup_available() -> int | None:
    try:
        with open("/proc/self/cgroup", encoding="ascii") as fh:
            path = next((ln.split(":", 2)[2].strip() for ln in fh if ln.startswith("0::")), None)
        if path is None:
            return None
        base = f"/sys/fs/cgroup{path}"
        with open(f"{base}/memory.max", encoding="ascii") as fh:
            limit = fh.read().strip()
        if limit == "max":
            return None
        with open(f"{base}/memory.current", encoding="ascii") as fh:
            used = int(fh.read().strip())
        return max(int(limit) - used, 0)
    except (OSError, ValueError, StopIteration):
        return None


def _rlimit_available() -> int | None:
    try:
        import resource

        soft, _ = resource.getrlimit(resource.RLIMIT_AS)
        if soft == resource.RLIM_INFINITY:
            return None
        with open("/proc/self/statm", encoding="ascii") as fh:
            vsize = int(fh.read().split()[0]) * os.sysconf("SC_PAGE_SIZE")
        return max(soft - vsize, 0)
    except (ImportError, OSError, ValueError):
        return None


def available_bytes() -> int | None:
    """The memory this process can still use, or ``None`` when nothing says."""
    known = [v for v in (_meminfo_available(), _cgroup_available(), _rlimit_available()) if v is not None]
    return min(known) if known else None
