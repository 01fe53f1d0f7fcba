"""Text and JSON for explanations: one atom in full, or several side by side."""

from __future__ import annotations

import json

from pslc._lazy import json_clean
from pslc.ground.text import binding_text, num
from pslc.explain.core import Contribution, Explanation

TINY = 1e-9  # pulls and multipliers below this are solver noise: shown as 0


def _m(v: float | None) -> str:
    return num(0.0 if v is not None and abs(v) < TINY else v) if v is not None else "-"


def _signed(v: float, width: int = 0) -> str:
    if abs(v) < TINY:
        s = "0"
    else:
        s = f"{v:+.4g}"
    return s.rjust(width) if width else s


def _value(v: float) -> str:
    return f"{v:.6f}".rstrip("0").rstrip(".") if v not in (0.0, 1.0) else f"{v:g}"


def _other(o) -> str:
    kind = {"target": "", "observed": " (observed)", "missing": " (not in the data: 0)"}[o.kind]
    coef = "" if o.coefficient in (None, 1.0) else f"{num(o.coefficient)} × "
    return f"{coef}{o.atom} = {_value(o.value)}{kind}"


def _head(c: Contribution) -> str:
    if c.source == "rule":
        return (f"line {c.rule_line}, weight {num(c.weight)}, {c.lowering}, distance {_m(c.distance)}, "
                f"multiplier {_m(c.multiplier)}")
    if c.source == "constraint":
        return f"line {c.rule_line}, {c.lowering}, multiplier {_m(c.multiplier)}"
    return f"{c.source} ({c.lowering}), multiplier {_m(c.multiplier)}"


def render_text(e: Explanation, top: int | None = None) -> str:
    truth = f"   (truth {num(e.truth)})" if e.truth is not None else ""
    out = [f"{e.atom} = {_value(e.value)}{truth}", ""]
    shown = [c for c in e.contributions if c.source in ("rule", "constraint") or abs(c.pull) >= TINY]
    hidden_bounds = [c for c in e.contributions if c not in shown]
    if top is not None:
        shown = shown[:top]
    nr = sum(c.source == "rule" for c in e.contributions)
    nc = sum(c.source == "constraint" for c in e.contributions)
    out.append(f"{nr} ground rule{'s' if nr != 1 else ''} and {nc} hard constraint{'s' if nc != 1 else ''} "
               f"touch it; pulls at the optimum (+ raises the atom), largest first"
               + (f", top {top}" if top is not None else "") + ":")
    out.append("")
    width = max((len(_signed(c.pull)) for c in shown), default=1)
    for c in shown:
        out.append(f"{_signed(c.pull, width)}  {_head(c)}")
        pad = " " * (width + 2)
        if c.source == "rule" or c.source == "constraint":
            out.append(f"{pad}{c.ground_rule}")
        if c.binding:
            out.append(f"{pad}{binding_text(c.binding)}")
        if c.other_atoms:
            others = c.other_atoms[:6]
            more = f", … ({len(c.other_atoms) - 6} more)" if len(c.other_atoms) > 6 else ""
            out.append(f"{pad}{'; '.join(_other(o) for o in others)}{more}")
    if hidden_bounds:
        names = " and ".join(c.lowering for c in hidden_bounds)
        out.append(f"{' ' * width}  bounds {names}: not binding (multiplier 0)")
    out.append("")
    out.append(f"sum of pulls: rules {_signed(e.rule_pull)}, constraints {_signed(e.constraint_pull)}, "
               f"bounds {_signed(e.bound_pull)}; stationarity residual {e.residual:.1e}")
    return "\n".join(out) + "\n"


def _label(e: Explanation, varying: list[int]) -> str:
    if varying:
        return ", ".join(e.args[i] for i in varying)
    return e.atom


def render_side_by_side(es: list[Explanation]) -> str:
    """One column per atom: the value, each rule's total pull (summed over its groundings),
    the constraints' and the bounds'."""
    if not es:
        return ""
    n = len(es[0].args)
    same_pred = all(e.predicate == es[0].predicate and len(e.args) == n for e in es)
    varying = [i for i in range(n) if len({e.args[i] for e in es}) > 1] if same_pred else []
    if same_pred and varying:
        pattern = ", ".join("*" if i in varying else repr(es[0].args[i]) for i in range(n))
        title = f"{es[0].predicate}({pattern})"
    else:
        title = "atoms"
    keys: dict[tuple, str] = {}
    for e in es:
        for c in e.contributions:
            if c.source == "rule":
                keys.setdefault(("r", c.rule_line), f"line {c.rule_line} (w {num(c.weight)})")
            elif c.source == "constraint":
                keys.setdefault(("c", c.rule_line), f"line {c.rule_line} (hard)")
    order = sorted(keys, key=lambda k: (k[0] == "c", k[1]))
    rows = [("value", [_value(e.value) for e in es])]
    if any(e.truth is not None for e in es):
        rows.append(("truth", ["-" if e.truth is None else num(e.truth) for e in es]))
    for k in order:
        vals = []
        for e in es:
            cs = [c for c in e.contributions if c.rule_line == k[1] and (c.source == "rule") == (k[0] == "r")
                  and c.source in ("rule", "constraint")]
            vals.append(_signed(sum(c.pull for c in cs)) if cs else ".")
        rows.append((keys[k], vals))
    rows.append(("bounds", [_signed(e.bound_pull) for e in es]))
    rows.append(("residual", [f"{e.residual:.1e}" for e in es]))
    header = [title] + [_label(e, varying) for e in es]
    w0 = max(len(header[0]), *(len(r[0]) for r in rows))
    ws = [max(len(header[j + 1]), *(len(r[1][j]) for r in rows)) for j in range(len(es))]
    lines = ["  ".join([header[0].ljust(w0)] + [h.rjust(w) for h, w in zip(header[1:], ws)])]
    for name, vals in rows:
        lines.append("  ".join([name.ljust(w0)] + [v.rjust(w) for v, w in zip(vals, ws)]))
    lines.append("")
    lines.append("each cell: the rule's pull on that atom, summed over its groundings (+ raises it)")
    return "\n".join(lines) + "\n"


_clean = json_clean


def render_json(es: list[Explanation] | Explanation, top: int | None = None) -> str:
    if isinstance(es, Explanation):
        doc = es.to_dict(top)
    else:
        doc = {"atoms": [e.to_dict(top) for e in es]}
    return json.dumps(_clean(doc), indent=2) + "\n"
