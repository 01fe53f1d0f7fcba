"""Hover texts (Markdown): a predicate's declaration, what a weight means, a
variable's uses, a constant's domain, and the explanation of a diagnostic code
(the text ``pslc rule CODE`` prints)."""

from __future__ import annotations

import os

from pslc.lsp.analysis import RulesAnalysis, rule_atoms, rule_variables
from pslc.lsp.state import Document, State
from pslc.source import Span
from pslc.syntax import ast


def code_text(code: str, href: str | None = None) -> str:
    from pslc.codes import lookup

    found = lookup(code)
    if found is None:
        return f"**{code}**"
    text = found.doc().replace("# ", "### ", 1).replace("\n## ", "\n#### ")
    if href:
        text += f"\n[{code} in docs/codes.md]({href})\n"
    return text


def _where(path: str | None, line: int | None) -> str:
    if not path:
        return ""
    name = os.path.basename(path)
    return f"`{name}`" + (f" line {line}" if line else "")


def predicate_text(an: RulesAnalysis | None, name: str, state: State | None = None,
                   schema_path: str | None = None) -> str:
    pred = an.predicate_info(name) if an is not None else None
    decl = None
    if an is not None and an.schema is not None:
        decl = an.schema.get(name)
    if pred is None and decl is None:
        return f"**{name}**: not used or declared"
    args = tuple(decl.args) if decl is not None else pred.arg_names
    lines = [f"```psl\n{name}({', '.join(args)})\n```"]
    is_open = decl.open if decl is not None else (pred.open if pred.closed is not None else None)
    if is_open is True:
        lines.append("**open**: a target, its atoms are inferred")
    elif is_open is False:
        lines.append("**closed**: observed, its atoms are data")
    else:
        lines.append("open or closed: not declared")
    domains = decl.domain_list() if decl is not None else pred.domains
    for arg, dom in zip(args, domains):
        if dom is not None:
            lines.append(f"- `{arg}` ∈ {{{', '.join(repr(c) for c in sorted(dom))}}}")
    path = schema_path or (an.schema_path if an is not None else None)
    if decl is not None and path:
        line = None
        if state is not None:
            st = state.schema_text(path)
            span = st.section_span(name) if st is not None else None
            if span is not None:
                line = st.text.count("\n", 0, span.start) + 1
        lines.append(f"declared in {_where(path, line)}")
    elif pred is not None and not pred.declared:
        lines.append(f"arity {pred.arity}, inferred from its use (no declaration)")
    if an is not None:
        uses = len(an.predicates.get(name, ()))
        lines.append(f"{uses} use{'s' if uses != 1 else ''} in this file")
    return "\n\n".join(lines)


def _kind_phrase(rule: ast.Rule) -> str:
    if isinstance(rule, ast.LogicalRule):
        return ("a squared hinge" if rule.squared else "a hinge") + " on the rule's distance to " \
               "satisfaction d = max(0, 1 - body + head) (Łukasiewicz)"
    rel = {"<=": "lhs - rhs", ">=": "rhs - lhs", "=": "|lhs - rhs|"}.get(rule.relation, "the violation")
    return ("a squared" if rule.squared else "a linear") + f" penalty on max(0, {rel})"


def weight_text(an: RulesAnalysis, rule: ast.Rule) -> str:
    w = rule.weight
    term = "w · d²" if rule.squared else "w · d"
    weights = [r.weight.value for r in an.program.rules if r.weight is not None]
    top = max(weights) if weights else 0.0
    lines = [f"**weight {w.text}** (= {w.value:g}) of {_kind_phrase(rule)}",
             (f"Each ground rule adds `{term}` to the MAP objective: the larger the weight, "
              "the more the solver gives up elsewhere to satisfy this rule.")]
    if top > 0 and len(weights) > 1:
        rank = 1 + sum(x > w.value for x in weights)
        lines.append(f"{w.value / top:.3g} × the file's largest weight ({top:g}); "
                     f"rank {rank} of {len(weights)} weighted rules")
    if w.value <= 0:
        lines.append("A zero weight turns the rule off; a negative one makes the problem non-convex.")
    return "\n\n".join(lines)


def _hard_text(rule: ast.Rule) -> str:
    return ("**hard rule** (no weight, ends in `.`): every ground rule must hold exactly; "
            "the solver treats it as a constraint, and inference fails when the constraints "
            "cannot all hold")


def _constant_at(an: RulesAnalysis, rule: ast.Rule, offset: int):
    for atom in rule_atoms(rule):
        args = (atom.left, atom.right) if isinstance(atom, ast.SpecialAtom) else atom.args
        for i, t in enumerate(args):
            if isinstance(t, ast.Constant) and t.span.start <= offset <= t.span.end:
                return atom, i, t
    return None


def _constant_text(an: RulesAnalysis, atom, i: int, const: ast.Constant) -> str:
    lines = [f"constant `{const.value!r}`"]
    if isinstance(atom, ast.Atom):
        pred = an.predicate_info(atom.predicate)
        if pred is not None and i < len(pred.domains) and pred.domains[i] is not None:
            dom = pred.domains[i]
            where = f"`{pred.name}.{pred.arg_names[i]}`"
            lines.append(f"in the declared domain of {where}" if const.value in dom else
                         f"**not** in the declared domain of {where}: "
                         f"{{{', '.join(repr(c) for c in sorted(dom))}}}")
    return "\n\n".join(lines)


def _variable_text(an: RulesAnalysis, rule: ast.Rule, name: str, kind: str) -> str:
    occs = [o for o in rule_variables(rule, an.text) if o.name == name]
    line = an.source.line_col(rule.span.start)[0]
    if kind == "sum":
        return (f"summation variable `+{name}`: the atom is summed over every constant found in "
                f"its position; {len(occs)} occurrence{'s' if len(occs) != 1 else ''} in the rule "
                f"on line {line}")
    return (f"variable `{name}`: {len(occs)} occurrence{'s' if len(occs) != 1 else ''} in the rule "
            f"on line {line}; the rule is grounded once per binding of its variables")


def diagnostics_at(an: RulesAnalysis, offset: int) -> list:
    out = []
    for d in an.diagnostics:
        if d.source is not None and d.span is not None and d.source.name == an.name and \
                d.span.start <= offset <= max(d.span.end, d.span.start + 1):
            out.append(d)
    return out


def hover(state: State, doc: Document, offset: int, href_base: str) -> tuple[str, Span | None] | None:
    """Markdown for the position and the span it is about, or ``None``."""
    from pslc.lsp.convert import code_href

    if doc.kind == "schema":
        from pslc.lsp.navigate import target_at

        t = target_at(state, doc, offset)
        if t is None:
            return None
        an = None
        for dep in state.dependents(doc.path) if doc.path else []:
            an = state.analysis(dep.uri)
            break
        return predicate_text(an, t.name, state, doc.path), t.span
    an = state.analysis(doc.uri)
    if an is None:
        return None
    parts: list[str] = []
    span: Span | None = None
    rule = an.rule_at(offset)
    if rule is not None:
        found = an.predicate_at(offset)
        var = an.variable_at(offset)
        const = _constant_at(an, rule, offset)
        if found is not None:
            parts.append(predicate_text(an, found[0], state))
            span = found[1]
        elif var is not None:
            parts.append(_variable_text(an, rule, var[1].name, var[1].kind))
            span = var[1].span
        elif const is not None:
            parts.append(_constant_text(an, *const))
            span = const[2].span
        elif rule.weight is not None and rule.weight.span.start <= offset <= rule.weight.span.end:
            parts.append(weight_text(an, rule))
            span = rule.weight.span
        elif rule.exponent_span is not None and \
                rule.exponent_span.start <= offset <= rule.exponent_span.end:
            parts.append("`^2`: the rule's penalty is squared (a squared hinge), which favours many "
                         "small violations over a few large ones" if rule.squared else
                         "`^1`: the rule's penalty is linear")
            span = rule.exponent_span
        elif rule.weight is None and an.text[rule.span.end - 1:rule.span.end] == "." and \
                offset >= rule.span.end - 1:
            parts.append(_hard_text(rule))
            span = Span(rule.span.end - 1, rule.span.end)
    seen = set()
    for d in diagnostics_at(an, offset):
        if d.code in seen:
            continue
        seen.add(d.code)
        parts.append(code_text(d.code, code_href(d.code, href_base)))
        span = span or d.span
    if not parts:
        return None
    return "\n\n---\n\n".join(parts), span
