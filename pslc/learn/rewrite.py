"""Write learned weights back into the rule file, changing only the weight tokens.

Every weighted rule keeps the span of its weight (``ast.Number.span``), so the new
text is the old text with those spans replaced: comments, rule order, line breaks and
spacing stay exactly as the author wrote them. Offsets refer to the text the parser
saw (a UTF-8 byte-order mark dropped, ``\\r\\n`` read as ``\\n``); :func:`rewrite_file_text`
maps them back onto the file's own text, so a CRLF file stays CRLF.
"""

from __future__ import annotations

import math

import numpy as np

from pslc.model import ir


def format_weight(w: float) -> str:
    """A weight as a PSL number token: up to 6 significant digits, no ``+`` in an
    exponent (the grammar has none), and never ending in ``.`` (the hard-rule mark)."""
    w = float(w)
    if not math.isfinite(w) or w < 0:
        raise ValueError(f"not a PSL weight: {w!r}")
    if w == 0:
        return "0.0"
    if 1e-4 <= w < 1e6:
        s = f"{w:.6g}"
        if "e" in s:  # .6g switches to exponent form near 1e6
            s = f"{w:.6f}".rstrip("0").rstrip(".")
    else:
        mant, exp = f"{w:.5e}".split("e")
        mant = mant.rstrip("0").rstrip(".")
        s = f"{mant}e{int(exp)}"
    if "." not in s and "e" not in s:
        s += ".0"
    return s


def weight_edits(model: ir.Model, weights) -> list[tuple[int, int, str]]:
    """``(start, end, new text)`` for the weight token of every weighted rule; rules
    split from one written rule share a token (they must share the weight)."""
    w = np.asarray(weights, dtype=np.float64)
    edits: dict[int, tuple[int, int, str]] = {}
    for i, r in enumerate(model.rules):
        if np.isnan(w[i]):
            continue
        node = r.node.weight
        if node is None:
            continue
        text = format_weight(w[i])
        prev = edits.get(node.span.start)
        if prev is not None and prev[2] != text:
            raise ValueError(f"rules split from the rule at line {model.rule_line(r)} got different weights")
        edits[node.span.start] = (node.span.start, node.span.end, text)
    return sorted(edits.values())


def apply_edits(text: str, edits: list[tuple[int, int, str]]) -> str:
    out, pos = [], 0
    for s, e, new in edits:
        if s < pos:
            raise ValueError("overlapping edits")
        out.append(text[pos:s])
        out.append(new)
        pos = e
    out.append(text[pos:])
    return "".join(out)


def rewrite_text(model: ir.Model, weights) -> str:
    """The model's source text with the weight tokens replaced."""
    return apply_edits(model.source.text, weight_edits(model, weights))


def rewrite_file_text(raw: str, model: ir.Model, weights) -> str:
    """Like :func:`rewrite_text`, on the file's own text ``raw`` (which may start with
    a byte-order mark and use ``\\r\\n`` line ends)."""
    edits = weight_edits(model, weights)
    bom = raw.startswith("\ufeff")
    body = raw[1:] if bom else raw
    if "\r" in body:
        # normalised offset -> raw offset: the raw position of the k-th normalised character
        norm_pos = []
        i = 0
        while i < len(body):
            if body[i] == "\r" and i + 1 < len(body) and body[i + 1] == "\n":
                i += 1
                continue
            norm_pos.append(i)
            i += 1
        norm_pos.append(len(body))
        edits = [(norm_pos[s], norm_pos[e], t) for s, e, t in edits]
    new = apply_edits(body, edits)
    return ("\ufeff" + new) if bom else new
