"""Chunks, shapes and skeletons: the token stream cut into rules, parsed once per shape.

LALR parsing depends only on the token *types*, and an atom ``Name(arg, ...)`` always
parses the same way wherever it occurs, so a chunk's *shape* is its type sequence with
each atom folded into one symbol. The first chunk of each shape is parsed over lark's
LALR table (:class:`Driver`, resuming from the longest shape prefix parsed before); the
result is a *skeleton* (nested tuples ``(kind, first, last, *children)`` whose leaves are
positions in the shape) that every later chunk of that shape reuses with its own tokens.
:class:`ShapeCache` keeps them for one parser.
"""

from __future__ import annotations

import functools
import re

from pslc.syntax.grammar import lalr_table
from pslc.syntax.lexer import Tokens, lex_spec

# an atom with plain arguments: Name(X, 'c', +Y)
ATOM_RE = re.compile(r"i\((?:\+i|[is])(?:,(?:\+i|[is]))*\)")
_END_RE = re.compile(r"[.e}](?!\{)")      # a rule may end after these (unless a filter follows)
_START_RE = re.compile(r"-?n:")           # a weight starts a rule
ATOM_KIND = "atom"



# ----------------------------------------------------------------- chunking ----
def fold_atoms(toks: Tokens) -> tuple[str, list[int], list[int]]:
    """The shape string (each plain atom folded into ``A``) and, per shape position,
    its first and last token index."""
    code = toks.code
    ks: list[int] = []
    ke: list[int] = []
    pieces = []
    prev = 0
    for m in ATOM_RE.finditer(code):
        a, b = m.span()
        if a > prev:
            r = range(prev, a)
            ks.extend(r)
            ke.extend(r)
            pieces.append(code[prev:a])
        ks.append(a)
        ke.append(b - 1)
        pieces.append("A")
        prev = b
    n = len(code)
    if prev < n:
        r = range(prev, n)
        ks.extend(r)
        ke.extend(r)
        pieces.append(code[prev:])
    return "".join(pieces), ks, ke


def chunk_bounds(shape: str, ks: list[int], toks: Tokens) -> list[int]:
    """Shape positions where chunks begin (sorted, first 0, last ``len(shape)``)."""
    S, E = toks.starts, toks.ends
    cuts = {0, len(shape)}
    for m in _END_RE.finditer(shape):
        i = m.start()
        # `.` inside a broken number like `.1` or `1.e5` is not a terminator
        if shape[i] == "." and shape.startswith("n", i + 1) and S[ks[i + 1]] == E[ks[i]]:
            continue
        cuts.add(i + 1)
    for m in _START_RE.finditer(shape):
        i = m.start()
        if shape[i] == "n" and i > 0 and shape[i - 1] == "." and E[ks[i - 1]] == S[ks[i]]:
            continue  # `.5:` is a broken number, reported as such
        cuts.add(i)
    return sorted(cuts)



# ----------------------------------------------------------------- skeletons ----
class Inconsistent(Exception):
    """A tree that does not map onto the chunk's shape (then it is not cached)."""


def skeleton(tree, at_start: dict, at_end: dict):
    """A lark tree as nested tuples ``(kind, first, last, *children)``: ``first`` and
    ``last`` are the positions of its first and last token (lark's span), a child is a
    node or the position of a token; an atom is ``("atom", first, last)``. Iterative: a
    tree may nest as deep as a rule is long."""
    def head(t):
        if not hasattr(t, "data"):
            try:
                return at_start[t.start_pos], None
            except KeyError:
                raise Inconsistent() from None
        meta = t.meta
        try:
            lo = at_start[meta.start_pos]
            hi = at_end[meta.end_pos]
        except (KeyError, AttributeError):
            raise Inconsistent() from None
        if t.data == ATOM_KIND:
            return (ATOM_KIND, lo, hi), None
        return (t.data, lo, hi), t.children

    value, kids = head(tree)
    if kids is None:
        return value
    stack = [(value, iter(kids), [])]
    while True:
        node, rest, done = stack[-1]
        child = next(rest, _END)
        if child is _END:
            stack.pop()
            built = node + tuple(done)
            if not stack:
                return built
            stack[-1][2].append(built)
            continue
        value, kids = head(child)
        if kids is None:
            done.append(value)
        else:
            stack.append((value, iter(kids), []))


_END = object()


class Driver:
    """LALR(1) over lark's own parse table, building skeletons directly.

    It mirrors lark's tree builder (``?rule`` with one child inlined, ``_rule``
    and ``__star`` helpers spliced into their parent, anonymous tokens filtered,
    a node's span from its first to its last token) but makes tuples instead of
    trees; an ``atom`` becomes ``("atom", first, last)``. A test checks it
    against lark's trees. It only says *whether* a chunk parses; the diagnostic
    for one that does not comes from lark.
    """

    def __init__(self):
        table, Shift, rules = lalr_table()
        chars = lex_spec().code
        self.end_code = "\x00"
        self.start = table.start_states["start"]
        self.end = table.end_states["start"]
        infos: dict = {}
        rows = {}
        for state, acts in table.states.items():
            row = {}
            for term, (action, arg) in acts.items():
                term = str(term)  # lark's names are Tokens: slow to compare
                if term == "$END":
                    term = self.end_code
                elif term in chars:
                    term = chars[term]  # terminals by their one-character code
                if action is Shift:
                    row[term] = (True, arg)
                else:
                    info = infos.get(id(arg))
                    if info is None:
                        info = infos[id(arg)] = self._rule_info(arg)
                    row[term] = (False, info)
            rows[state] = row
        self.rows = rows
        codes = set(chars.values()) | {self.end_code}
        if any(str(r.origin.name) in codes for r in rules):  # pragma: no cover
            raise RuntimeError("a grammar rule is named like a token code")

    @staticmethod
    def _rule_info(rule):
        opts = rule.options
        keep = opts.keep_all_tokens
        include = tuple((i, not sym.is_term and sym.name.startswith("_"))
                        for i, sym in enumerate(rule.expansion)
                        if keep or not (sym.is_term and sym.filter_out))
        name = str(rule.alias or opts.template_source or rule.origin.name)
        expand1 = bool(opts.expand1 and not rule.alias)
        return (str(rule.origin.name), len(rule.expansion), include, expand1, name, name == ATOM_KIND)

    def run_shape(self, key: str, prefixes: dict):
        """:meth:`run` over a chunk's *shape*: each folded atom ``A`` is fed as the
        tokens of a one-argument atom, the others as their own token.

        An atom parses the same way whatever its arguments (its value is
        ``("atom", first, last)``, one shape position), so the skeleton is the one
        the chunk's own tokens give. The parser state after each shape position
        depends only on the shape up to it: ``prefixes`` keeps it for every prefix
        parsed so far (the first ``_PREFIX_MAX`` positions), and a shape resumes
        from its longest known prefix.
        """
        rows = self.rows
        end = self.end
        end_code = self.end_code
        n = len(key)
        k0 = min(n, _PREFIX_MAX)
        while k0 > 0:
            snap = prefixes.get(key[:k0])
            if snap is not None:
                states, values = list(snap[0]), list(snap[1])
                break
            k0 -= 1
        else:
            states, values = [self.start], []
        types: list[str] = []
        positions: list[int] = []
        marks: list[int] = []  # after shifting this token, shape position k is complete
        for k in range(k0, n):
            c = key[k]
            if c == "A":
                types += _ATOM_TOKENS
                positions += (k, k, k, k)
                marks += (-1, -1, -1, k)
            else:
                types.append(c)
                positions.append(k)
                marks.append(k)
        keep = len(prefixes) < ShapeCache.limit
        m = len(types)
        i = 0
        while True:
            typ = types[i] if i < m else end_code
            act = rows[states[-1]].get(typ)
            if act is None:
                return None
            shift, arg = act
            if shift:
                if i >= m:  # pragma: no cover - lark never shifts $END
                    return None
                states.append(arg)
                values.append(positions[i])
                k = marks[i]
                i += 1
                if keep and 0 <= k < _PREFIX_MAX:
                    p = key[:k + 1]
                    if p not in prefixes:
                        prefixes[p] = (tuple(states), tuple(values))
                continue
            origin, size, include, expand1, name, is_atom = arg
            s = values[-size:]
            del states[-size:]
            del values[-size:]
            first, last = s[0], s[-1]
            lo = first if type(first) is int else first[1]
            hi = last if type(last) is int else last[2]
            if is_atom:
                value = (ATOM_KIND, lo, hi)
            else:
                kids: list = []
                for j, expand in include:
                    c = s[j]
                    if expand:
                        kids.extend(c[3:])
                    else:
                        kids.append(c)
                if expand1 and len(kids) == 1:
                    value = kids[0]
                else:
                    value = (name, lo, hi, *kids)
            goto = rows[states[-1]].get(origin)
            if goto is None:  # pragma: no cover - a well-formed table always has it
                return None
            states.append(goto[1])
            values.append(value)
            if i >= m and states[-1] == end:
                return tuple(values[-1][3:])


_ATOM_TOKENS = tuple("i(i)")  # a folded atom, as the driver reads it (see Driver.run_shape)
_PREFIX_MAX = 256


@functools.cache
def driver() -> Driver | None:
    """The shared driver, or ``None`` when lark's internals changed (then every chunk is
    parsed by lark itself: slower, the same results)."""
    from pslc.syntax.grammar import LarkInternalsChanged

    try:
        return Driver()
    except LarkInternalsChanged:
        return None


class ShapeCache:
    """The skeletons of the chunk shapes one parser has parsed, and the driver's stacks
    after each shape prefix (see :meth:`Driver.run_shape`). Both are bounded."""

    limit = 100_000

    def __init__(self) -> None:
        self.skeletons: dict[str, tuple] = {}
        self.prefixes: dict[str, tuple] = {}

    def clear(self) -> None:
        self.skeletons.clear()
        self.prefixes.clear()
