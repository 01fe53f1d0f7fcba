"""The spill's file format: records of raw numpy arrays, appended one after another.

A record is ``PSLCREC1``, the length of a JSON header (8 bytes, little endian), the
header — ``[[name, dtype, length], ...]`` — and the arrays' bytes in that order. Only
plain dtypes are written and read (bytes ``S``, integers, floats): nothing is
unpickled, whatever the file holds. Appending a record is one ``write`` of an open
file; numpy's ``.npz`` (a zip archive per flush) cost the spill most of its time.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

MAGIC = b"PSLCREC1"
_KINDS = frozenset("Siuf")


class RecordError(ValueError):
    """A spill file that is not a sequence of whole records (cut or edited)."""


def record_bytes(arrays: dict[str, np.ndarray]) -> bytes:
    """One record holding ``arrays`` (each one-dimensional, of a plain dtype)."""
    parts, head = [], []
    for name, a in arrays.items():
        a = np.ascontiguousarray(a)
        if a.ndim != 1 or a.dtype.kind not in _KINDS:
            raise ValueError(f"{name}: only 1-d arrays of bytes, integers or floats are spilled, not {a.dtype}")
        head.append([name, a.dtype.str, int(a.shape[0])])
        parts.append(a.tobytes())
    h = json.dumps(head, separators=(",", ":")).encode()
    return b"".join([MAGIC, len(h).to_bytes(8, "little"), h, *parts])


def append_record(path: Path, arrays: dict[str, np.ndarray]) -> None:
    with open(path, "ab") as f:
        f.write(record_bytes(arrays))


def read_records(path: Path) -> list[dict[str, np.ndarray]]:
    """Every record of ``path``, in order (:class:`RecordError` if the file is damaged)."""
    buf = bytearray(Path(path).read_bytes())
    out, pos, n = [], 0, len(buf)
    while pos < n:
        if buf[pos:pos + 8] != MAGIC or pos + 16 > n:
            raise RecordError(f"{path}: not a spill record at byte {pos}")
        size = int.from_bytes(buf[pos + 8:pos + 16], "little")
        try:
            head = [(str(name), np.dtype(dt), int(length))
                    for name, dt, length in json.loads(bytes(buf[pos + 16:pos + 16 + size]))]
        except (ValueError, TypeError):  # not JSON, not [[name, dtype, length], ...], not a dtype
            raise RecordError(f"{path}: damaged record header at byte {pos}") from None
        pos += 16 + size
        rec = {}
        for name, dtype, length in head:
            if dtype.kind not in _KINDS or length < 0:
                raise RecordError(f"{path}: a {dtype} array of {length} is not spilled")
            nbytes = dtype.itemsize * length
            if pos + nbytes > n:
                raise RecordError(f"{path}: record cut at byte {n}")
            rec[name] = np.frombuffer(buf, dtype=dtype, count=length, offset=pos)
            pos += nbytes
        out.append(rec)
    return out
