"""ast.Program -> canonical rule text: what ``pslc fmt`` writes.

The canonical form is the one the reference prints, minus its redundant
parentheses, so that it pastes into reference PSL unchanged (see
docs/language.md, "Canonical form"):

* ``w: A(X) & B(X) >> C(X) | D(X) ^2`` and ``A(X) >> B(X) .``: one space around
  operators, ``&``/``|``/``>>``/``~`` spellings, ``<<`` rules turned body first;
* weights exactly as written (``3.2E-5`` stays ``3.2E-5``); ``^1`` dropped, except
  before a hard rule, where it marks where the soft rule ends;
* predicate names and variables as written; constants single-quoted;
* comparisons as ``(A != B)`` (``~=`` and ``-`` become ``!=``, ``^`` becomes ``%``);
* arithmetic with explicit ``*``: ``2 * A(X) - B(X) / 2 <= 1``; a coefficient
  made of a sum gets parentheses, so the greedy reading is written out;
* rules longer than ``width`` (100) wrap before ``&``, ``|``, ``>>``, ``+``, ``-``
  and the relation, continuation lines indented by four spaces.

Comments are kept by :mod:`pslc.syntax.layout`.
"""

from __future__ import annotations

from pslc.syntax import ast

WIDTH = 100
INDENT = "    "
_ESC = {"\\": "\\\\", "'": "\\'", "\n": "\\n", "\t": "\\t", "\r": "\\r"}


# ---------------------------------------------------------------- atoms ----
def constant_text(value: str) -> str:
    """A constant in single quotes, with ``\\``, ``'`` and control characters escaped."""
    return "'" + "".join(_ESC.get(ch, ch) for ch in value) + "'"


def term_text(t: ast.Term) -> str:
    if isinstance(t, ast.Constant):
        return constant_text(t.value)
    if isinstance(t, ast.SumVariable):
        return "+" + t.name
    return t.name


def atom_text(a: ast.AnyAtom) -> str:
    """``NAME(X, 'c')`` or ``(X != Y)``."""
    if isinstance(a, ast.SpecialAtom):
        return f"({term_text(a.left)} {a.op} {term_text(a.right)})"
    return f"{a.predicate}({', '.join(term_text(t) for t in a.args)})"


def literal_text(lit: ast.Literal) -> str:
    return "~" * lit.negations + atom_text(lit.atom)


# --------------------------------------------------------- coefficients ----
_PREC = {"+": 1, "-": 1, "*": 2, "/": 2}


def _implicit(c: ast.Coefficient) -> bool:
    """The ``1`` the parser puts in front of an atom written without a coefficient."""
    return isinstance(c, ast.Number) and c.span.start == c.span.end and abs(c.value) == 1.0


def _synthetic_negation(c: ast.Coefficient) -> ast.Coefficient | None:
    """``x`` when ``c`` is the parser's ``-1 * x`` for a subtracted term, else ``None``."""
    if isinstance(c, ast.BinaryCoefficient) and c.op == "*" and isinstance(c.left, ast.Number) \
            and c.left.text == "-1" and c.left.span == c.span:
        return c.right
    return None


def _exact(c: ast.Coefficient) -> bool:
    """Whether ``c`` needs ``|X|``: it cannot be folded, so its structure is its identity
    (the reference compares such coefficients as trees) and must be printed as it is."""
    if isinstance(c, ast.Cardinality):
        return True
    if isinstance(c, (ast.BinaryCoefficient, ast.MinMax)):
        return _exact(c.left) or _exact(c.right)
    return False


def split_sign(c: ast.Coefficient) -> tuple[str, ast.Coefficient]:
    """``("-", |c|)`` for a negative number, a subtracted term or a product starting with one.

    A coefficient that needs ``|X|`` is only split where the parser would build the
    same tree back (a subtracted term), so that printing it keeps its structure.
    """
    if isinstance(c, ast.Number) and c.text.startswith("-"):
        return "-", ast.Number(-c.value, c.text[1:].lstrip(), c.span)
    inner = _synthetic_negation(c)
    if inner is not None:
        return "-", inner
    if isinstance(c, ast.BinaryCoefficient) and c.op in "*/" and not _exact(c):
        sign, left = split_sign(c.left)
        if sign == "-":
            return "-", ast.BinaryCoefficient(c.op, left, c.right, c.span)
    return "+", c


def coefficient_text(c: ast.Coefficient, prec: int = 0, exact: bool | None = None) -> str:
    """A coefficient with the parentheses its structure needs at precedence ``prec``.

    ``exact`` (by default: when ``c`` needs ``|X|``) keeps ``a + -b`` as it is
    instead of writing ``a - b``, so the parser builds the same tree back.
    """
    if exact is None:
        exact = _exact(c)
    if isinstance(c, ast.Number):
        return c.text
    if isinstance(c, ast.Cardinality):
        return f"|{c.variable}|"
    if isinstance(c, ast.MinMax):
        return (f"{c.function}[{coefficient_text(c.left, 0, exact)}, "
                f"{coefficient_text(c.right, 0, exact)}]")
    inner = _synthetic_negation(c)
    if inner is not None:
        text = "-1 * " + coefficient_text(inner, 3, exact)
        return f"({text})" if prec > 2 else text
    op, p = c.op, _PREC[c.op]
    right = c.right
    if op == "+" and not exact:
        sign, mag = split_sign(right)
        if sign == "-":
            op, right = "-", mag
    text = f"{coefficient_text(c.left, p, exact)} {op} {coefficient_text(right, p + 1, exact)}"
    return f"({text})" if p < prec else text


# ------------------------------------------------------------ summands ----
def _postfix_division(s: ast.Summand, c: ast.Coefficient) -> bool:
    """``A(X) / 2`` (the coefficient's span covers the atom) rather than ``(1 / 2) * A(X)``."""
    return isinstance(c, ast.BinaryCoefficient) and c.op == "/" and s.atom is not None \
        and c.span.end >= s.atom.span.end


def _summand_body(s: ast.Summand, c: ast.Coefficient, prefix_form: bool) -> str:
    if s.atom is None:
        return coefficient_text(c, 2)
    atom = atom_text(s.atom)
    if _implicit(c):
        return atom
    if _postfix_division(s, c) and not prefix_form:
        lead = "" if _implicit(c.left) else coefficient_text(c.left, 2) + " * "
        return f"{lead}{atom} / {coefficient_text(c.right, 3)}"
    if isinstance(c, ast.BinaryCoefficient) and c.op == "/":
        return f"({coefficient_text(c)}) * {atom}"
    return f"{coefficient_text(c, 2)} * {atom}"


def _order(side: tuple[ast.Summand, ...]) -> list[tuple[ast.Summand, bool]]:
    """Summands in source order, made safe where the reference reads a divisor greedily.

    ``A(X) / 2 + 3`` is ``A(X) / 5`` for the reference: constants right after a
    division move in front of it, or the division is written ``(2 / 3) * A(X)``.
    """
    items = [[s, False] for s in side]
    i = 0
    while i < len(items) - 1:
        s = items[i][0]
        c = split_sign(s.coefficient)[1]
        if _postfix_division(s, c) and items[i + 1][0].atom is None and not items[i][1]:
            if _implicit(c.left):
                j = i + 1
                while j < len(items) and items[j][0].atom is None:
                    j += 1
                items[i:j] = items[i + 1:j] + [items[i]]
                i = max(i - 1, 0)
                continue
            items[i][1] = True
        i += 1
    return [(s, f) for s, f in items]


def side_pieces(side: tuple[ast.Summand, ...]) -> list[str]:
    """The summands of one side as ``["2 * A(X)", "- B(X)", "+ 1"]``."""
    out = []
    prev_constant = False
    for k, (s, prefix_form) in enumerate(_order(side)):
        sign, c = split_sign(s.coefficient)
        body = _summand_body(s, c, prefix_form)
        if prev_constant and s.atom is not None and not body.startswith(atom_text(s.atom)):
            body = f"({body})"  # else the constant would join the coefficient (greedy)
        prev_constant = s.atom is None
        if k > 0:
            out.append(f"{sign} {body}")
        elif sign == "+":
            out.append(body)
        else:  # a leading `-` must be part of a number token
            out.append("-" + body if body[:1].isdigit() else "-1 * " + body)
    return out


# -------------------------------------------------------------- filters ----
def filter_formula_text(f: ast.FilterFormula, prec: int = 0) -> str:
    if isinstance(f, ast.FilterNot):
        inner = f.operand
        text = filter_formula_text(inner, 3)
        return "~" + text
    if isinstance(f, (ast.FilterAnd, ast.FilterOr)):
        op, p = ("&", 2) if isinstance(f, ast.FilterAnd) else ("|", 1)
        text = f" {op} ".join(filter_formula_text(o, p + 1) for o in f.operands)
        return f"({text})" if p < prec else text
    return atom_text(f)


def filter_text(f: ast.Filter) -> str:
    return f"{{{f.variable}: {filter_formula_text(f.formula)}}}"


# ---------------------------------------------------------------- rules ----
def rule_pieces(rule: ast.Rule, separate: bool = False) -> list[str]:
    """A rule cut where it may wrap; joined with spaces it is the one-line form.

    ``separate`` writes ``^1`` after a linear soft rule: a hard rule that follows
    could otherwise be read as the continuation of this one.
    """
    prefix = f"{rule.weight.text}: " if rule.weight is not None else ""
    if isinstance(rule, ast.LogicalRule):
        pieces = [literal_text(lit) if k == 0 else "& " + literal_text(lit)
                  for k, lit in enumerate(rule.body)]
        head = [literal_text(lit) if k == 0 else "| " + literal_text(lit)
                for k, lit in enumerate(rule.head)]
        if pieces:
            head[0] = ">> " + head[0]
        pieces += head
    else:
        pieces = side_pieces(rule.lhs)
        rhs = side_pieces(rule.rhs)
        rhs[0] = f"{rule.relation} {rhs[0]}"
        pieces += rhs
    pieces[0] = prefix + pieces[0]
    if rule.weight is None:
        pieces[-1] += " ."
    elif rule.squared:
        pieces[-1] += " ^2"
    elif separate and not getattr(rule, "filters", ()):
        pieces[-1] += " ^1"
    if isinstance(rule, ast.ArithmeticRule):
        pieces += [filter_text(f) for f in rule.filters]
    return pieces


def rule_lines(rule: ast.Rule, width: int = WIDTH, separate: bool = False) -> list[str]:
    """The rule on one line, or wrapped greedily at ``width`` columns."""
    pieces = rule_pieces(rule, separate)
    one = " ".join(pieces)
    if len(one) <= width:
        return [one]
    lines = [pieces[0]]
    for p in pieces[1:]:
        if len(lines[-1]) + 1 + len(p) <= width:
            lines[-1] += " " + p
        else:
            lines.append(INDENT + p)
    return lines


def rule_text(rule: ast.Rule) -> str:
    """The canonical one-line form of a rule.

    Example:
        >>> from pslc.syntax.parse import parse
        >>> rule_text(parse("1: Knows(B, A) << Knows(A, B) ^2").rules[0])
        '1: Knows(A, B) >> Knows(B, A) ^2'
    """
    return " ".join(rule_pieces(rule))


def unparse(program: ast.Program, width: int = WIDTH) -> str:
    """The canonical text of a program, comments included.

    Example:
        >>> from pslc.syntax.parse import parse
        >>> print(unparse(parse("5:Lived(P,L)->Home(P,L)^2 // why")), end="")
        5: Lived(P, L) >> Home(P, L) ^2  // why
    """
    from pslc.syntax.layout import layout

    return layout(program, lambda r, following: rule_lines(
        r, width, separate=following is not None and following.weight is None))


def format_text(text: str, path: str | None = None, width: int = WIDTH) -> str:
    """Format rule text; what ``pslc fmt`` writes.

    Raises:
        ParseError: the text has syntax errors (nothing is formatted then).

    Example:
        >>> format_text("1.0:A(X)&&B(X)->C(X)")
        '1.0: A(X) & B(X) >> C(X)\\n'
    """
    from pslc.syntax.parse import parse

    return unparse(parse(text.replace("\r\n", "\n"), path), width)
