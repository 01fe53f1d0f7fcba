"""Rendering an :class:`~pslc.audit.run.AuditReport`: text (lint-style diagnostics and a
per-rule table), JSON, and a self-contained HTML page (no external assets)."""

from __future__ import annotations

import html
import json
import math

from pslc._lazy import json_clean
from pslc.audit.run import AuditReport
from pslc.diagnostics import Severity, render, render_full, to_dict


def _plural(n: int, word: str) -> str:
    return f"{n} {word}{'' if n == 1 else 's'}"


def summary_line(report: AuditReport) -> str:
    c = {s: report.count(s) for s in Severity}
    return (f"{report.model_path}: {_plural(c[Severity.ERROR], 'error')}, "
            f"{_plural(c[Severity.WARNING], 'warning')}, {_plural(c[Severity.INFO], 'note')}")


def _f(v, fmt: str = "{:.3g}", none: str = "-") -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return none
    return fmt.format(v)


def _pct(v) -> str:
    return _f(None if v is None else 100 * v, "{:.1f}%")


def _kind(s) -> str:
    k = "hard" if s.hard else ("sq." if s.squared else "lin.")
    return f"{'logic' if s.kind == 'logical' else 'arith'} {k}"


def _count(v) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:,.0f}" if v < 1e6 else f"{v:.2e}"
    return f"{v:,}"


COLUMNS = ("line", "kind", "weight", "estimated", "ground", "active", "share", "mean dist", "violated", "tight",
           "fires")


def rule_rows(report: AuditReport) -> list[list[str]]:
    rows = []
    for s in report.rules:
        rows.append([str(s.line), _kind(s), "-" if s.weight is None else f"{s.weight:g}", _count(s.estimated),
                     _count(s.ground), _count(s.can_activate), _pct(s.share), _f(s.mean_distance, "{:.3g}"),
                     _pct(s.violated), _pct(s.tight), "-" if s.fires is None else ("yes" if s.fires else "NO")])
    return rows


def _table(header, rows) -> str:
    widths = [max(len(h), *(len(r[i]) for r in rows)) if rows else len(h) for i, h in enumerate(header)]
    lines = ["  ".join(h.rjust(w) for h, w in zip(header, widths))]
    for r in rows:
        lines.append("  ".join(c.rjust(w) for c, w in zip(r, widths)))
    return "\n".join(lines)


def feasibility_line(report: AuditReport) -> str | None:
    f = report.feasibility
    if f is None:
        return None
    if f.status == "feasible":
        if not f.n_constraints:
            return "hard constraints: none"
        return (f"hard constraints: feasible ({_plural(f.n_constraints, 'ground constraint')} over "
                f"{_plural(f.n_atoms, 'atom')}; the LP's point violates them by at most {f.max_violation:.1e})")
    if f.status == "infeasible":
        more = " (and more)" if f.more else ""
        return (f"hard constraints: INFEASIBLE: {_plural(len(f.conflicts), 'minimal conflict')}{more} "
                f"among {_plural(f.n_constraints, 'ground constraint')} ({f.lp_solves} LP solves)")
    return f"hard constraints: not decided ({f.message})"


def render_text(report: AuditReport, style: str = "full") -> str:
    """Diagnostics (``full`` with source excerpts, or ``concise`` one per line), the
    feasibility and MAP summary, the per-rule table, and a count."""
    parts = []
    if report.diagnostics:
        parts.append(render(report.diagnostics, style))
    info = []
    fl = feasibility_line(report)
    if fl:
        info.append(fl)
    if report.map_status is not None:
        obj = f", objective {report.objective:.9g}" if report.objective is not None else ""
        info.append(f"MAP state: {report.map_status}{obj}")
    if report.ground_rules is not None:
        info.append(f"grounding: {report.ground_rules:,} ground rules over {report.atoms:,} target atoms")
    if info:
        parts.append("\n".join(info))
    if report.rules and any(s.estimated is not None or s.ground is not None for s in report.rules):
        parts.append("rules:\n" + _table(COLUMNS, rule_rows(report)))
    parts.append(summary_line(report))
    return "\n\n".join(parts) + "\n"


def to_json_dict(report: AuditReport) -> dict:
    c = {s.value: report.count(s) for s in Severity}
    return {
        "model": report.model_path,
        "data": report.data_path,
        "status": report.status,
        "summary": {"errors": c["error"], "warnings": c["warning"], "notes": c["info"],
                    "rules": len(report.rules), "ground_rules": report.ground_rules, "atoms": report.atoms,
                    "map_status": report.map_status, "objective": report.objective},
        "diagnostics": [to_dict(d) for d in report.diagnostics],
        "rules": [s.to_dict() for s in report.rules],
        "feasibility": report.feasibility.to_dict() if report.feasibility is not None else None,
        "timings": report.timings,
    }


_clean = json_clean


def render_json(report: AuditReport) -> str:
    return json.dumps(_clean(to_json_dict(report)), indent=2, default=_default) + "\n"


def _default(o):
    import numpy as np

    if isinstance(o, np.generic):
        return o.item()
    raise TypeError(type(o).__name__)


_CSS = """
body{font:14px/1.45 system-ui,-apple-system,Segoe UI,sans-serif;margin:2em auto;max-width:1200px;color:#222;padding:0 1em}
h1{font-size:1.5em;margin-bottom:.2em}h2{font-size:1.15em;margin-top:1.8em;border-bottom:1px solid #ddd}
.meta{color:#666}.badge{display:inline-block;padding:.1em .6em;border-radius:1em;font-weight:600;margin-right:.4em}
.error{background:#fde2e1;color:#a4161a}.warning{background:#fff3cd;color:#7a5b00}.info{background:#e3f0ff;color:#1d4e89}
.ok{background:#dff5e1;color:#1b6b2a}
table{border-collapse:collapse;width:100%;font-size:13px}th,td{padding:.3em .5em;border-bottom:1px solid #eee;text-align:right;vertical-align:top}
th{background:#f6f6f6;position:sticky;top:0}td.text{text-align:left;font-family:ui-monospace,monospace;font-size:12px;max-width:34em}
tr.nofire td{background:#fff8f0}tr.hard td:nth-child(2){font-weight:600}
pre{background:#f8f8f8;border:1px solid #e5e5e5;padding:.8em;overflow-x:auto;font-size:12.5px;border-radius:4px}
details{margin:.6em 0}summary{cursor:pointer;font-weight:600}.bar{display:inline-block;height:.7em;background:#4a7fd4;vertical-align:middle;margin-right:.3em}
"""


def render_html(report: AuditReport) -> str:
    esc = html.escape
    c = {s: report.count(s) for s in Severity}
    badges = "".join(f'<span class="badge {s.value}">{_plural(c[s], w)}</span>'
                     for s, w in ((Severity.ERROR, "error"), (Severity.WARNING, "warning"),
                                  (Severity.INFO, "note")))
    status = f'<span class="badge {"error" if report.has_errors else "ok"}">{esc(report.status)}</span>'
    out = ["<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
           f"<title>pslc audit: {esc(report.model_path)}</title>", f"<style>{_CSS}</style></head><body>",
           f"<h1>pslc audit</h1><p class=\"meta\">model <code>{esc(report.model_path)}</code>"
           + (f", data <code>{esc(str(report.data_path))}</code>" if report.data_path else ", no data (symbolic checks only)")
           + f"</p><p>{status}{badges}</p>"]
    info = [x for x in (feasibility_line(report),) if x]
    if report.map_status is not None:
        info.append(f"MAP state: {report.map_status}"
                    + (f", objective {report.objective:.9g}" if report.objective is not None else ""))
    if report.ground_rules is not None:
        info.append(f"{report.ground_rules:,} ground rules over {report.atoms:,} target atoms")
    if info:
        out.append("<ul>" + "".join(f"<li>{esc(x)}</li>" for x in info) + "</ul>")
    if report.rules:
        out.append("<h2>Rules</h2><table><thead><tr><th>line</th><th>kind</th><th>weight</th>"
                   "<th>rule</th><th>estimated</th><th>ground</th><th>active</th><th>share of objective</th>"
                   "<th>mean distance</th><th>violated</th><th>tight</th><th>fires</th></tr></thead><tbody>")
        for s, row in zip(report.rules, rule_rows(report)):
            cls = " ".join(x for x in ("hard" if s.hard else "", "nofire" if s.fires is False else "") if x)
            share = s.share or 0.0
            bar = f'<span class="bar" style="width:{max(0.0, min(1.0, share)) * 6:.2f}em"></span>' \
                if s.share is not None else ""
            out.append(f'<tr class="{cls}"><td>{row[0]}</td><td>{esc(row[1])}</td><td>{esc(row[2])}</td>'
                       f'<td class="text">{esc(s.text)}</td><td>{row[3]}</td><td>{row[4]}</td><td>{row[5]}</td>'
                       f"<td>{bar}{row[6]}</td><td>{row[7]}</td><td>{row[8]}</td><td>{row[9]}</td>"
                       f"<td>{row[10]}</td></tr>")
        out.append("</tbody></table>")
    f = report.feasibility
    if f is not None and f.conflicts:
        out.append("<h2>Minimal conflicting subsets of hard constraints</h2>")
        for k, conf in enumerate(f.conflicts, 1):
            out.append(f"<details open><summary>conflict {k}: lines "
                       f"{esc(', '.join(str(r.line) for r in conf.rows if r.line))}</summary><table><thead><tr>"
                       "<th>line</th><th>binding</th><th>ground rule</th><th>constraint</th><th>multiplier</th>"
                       "</tr></thead><tbody>")
            for r in conf.rows:
                bind = ", ".join(f"{k2}={v!r}" for k2, v in r.binding.items())
                out.append(f"<tr><td>{r.line or 'box'}</td><td class=\"text\">{esc(bind)}</td>"
                           f"<td class=\"text\">{esc(r.ground)}</td><td class=\"text\">{esc(r.text)}</td>"
                           f"<td>{r.multiplier:.4g}</td></tr>")
            out.append("</tbody></table></details>")
    out.append("<h2>Diagnostics</h2>")
    if not report.diagnostics:
        out.append("<p>none</p>")
    for d in report.diagnostics:
        out.append(f'<details {"open" if d.severity is not Severity.INFO else ""}><summary>'
                   f'<span class="badge {d.severity.value}">{esc(d.code)}</span>{esc(d.message)}</summary>'
                   f"<pre>{esc(render_full(d))}</pre></details>")
    out.append(f'<p class="meta">{esc(summary_line(report))}; generated by pslc</p></body></html>')
    return "\n".join(out) + "\n"


def render_report(report: AuditReport, fmt: str = "text") -> str:
    if fmt == "json":
        return render_json(report)
    if fmt == "html":
        return render_html(report)
    return render_text(report, "concise" if fmt == "concise" else "full")
