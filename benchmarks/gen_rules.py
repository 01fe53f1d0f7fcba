"""Deterministic generator of a large, realistic PSL rule file for the front-end benchmark.

    python benchmarks/gen_rules.py [N] [-o FILE] [--seed S]

Writes ``N`` (default 10,000) rules that all parse and resolve: weighted and hard
logical rules (both arrow spellings, `&`/`&&`, `|` heads, bare negative priors,
stacked negation, parentheses, `==`/`!=`/`%` atoms), arithmetic rules
(coefficients, `*` and `/`, `+X` sums, `|X|`, `@Max`/`@Min`, filters after `^2`
or `.`), with line, `#` and block comments and rules broken over several lines,
in the layout of the paper's appendix. The predicates are declared by
:func:`schema_dict` (observed ones closed, targets open).
"""

from __future__ import annotations

import argparse
import random
import re
import sys

# name -> arity; the first few are the paper's
_PREDICATES = {
    "INTERSECTIONUNDER": 3, "INTERSECTIONBEHIND": 3, "DISTANCE": 3, "HASCOLOR": 3, "ISTYPE": 3,
    "Knows": 2, "Lived": 2, "Friends": 2, "Likes": 2, "Trusts": 2, "Similar": 2, "Near": 2,
    "WorksFor": 2, "Cites": 2, "SameTopic": 2, "Votes": 2, "Located": 2, "Owns": 2,
    "Single": 1, "Rich": 1, "Smokes": 1, "Cancer": 1, "Person": 1, "Old": 1, "Young": 1,
    "Category": 3, "Score": 3, "Link": 3, "Rated": 3, "Edge": 3,
    "Observed4": 4, "Target4": 4,
}
_TARGETS = {"ISTYPE", "Knows", "Friends", "Likes", "Trusts", "Smokes", "Cancer", "Category",
            "Rated", "Target4", "Votes"}
_CONSTANTS = ["ped", "tr_sign", "tr_signal", "r", "pw", "gr", "bckgr", "white", "blue",
              "yellow", "red", "a", "b", "Alice", "Bob", "x 1", "it's", "c\\d", "12", "n/a"]
_VARS = ["A", "B", "C", "D", "E", "O1", "O2", "O3", "O4", "P1", "P2", "P3", "I", "L", "X",
         "Y", "Z", "T", "Doc", "Topic", "U_1", "v2"]


def schema_dict() -> dict[str, tuple[int, bool]]:
    """``name -> (arity, open)`` for every generated predicate."""
    return {n: (a, n in _TARGETS) for n, a in _PREDICATES.items()}


def _quote(rng: random.Random, value: str) -> str:
    if rng.random() < 0.85 or '"' in value:
        return "'" + value.replace("\\", "\\\\").replace("'", "\\'") + "'"
    return '"' + value.replace("\\", "\\\\") + '"'


def _weight(rng: random.Random) -> str:
    r = rng.random()
    if r < 0.6:
        return f"{rng.uniform(0, 1):.3f}"
    if r < 0.75:
        return str(rng.randint(1, 20))
    if r < 0.9:
        return f"{rng.uniform(1, 9):.1f}E-{rng.randint(1, 6)}"
    return f"{rng.uniform(1, 100):.2f}"


class _Gen:
    def __init__(self, seed: int):
        self.rng = random.Random(seed)
        self.names = list(_PREDICATES)
        self.closed = [n for n in self.names if n not in _TARGETS]

    # -- atoms ----------------------------------------------------------------
    def pred(self, arity: int | None = None, closed: bool = False) -> str:
        pool = self.closed if closed else self.names
        if arity is not None:
            pool = [n for n in pool if _PREDICATES[n] == arity] or pool
        name = self.rng.choice(pool)
        r = self.rng.random()
        if r < 0.05:
            name = name.lower()
        elif r < 0.1:
            name = name.upper()
        return name

    def args(self, name: str, vars_: list[str], const_p: float = 0.25) -> list[str]:
        out = []
        for _ in range(_PREDICATES[name.upper()] if name.upper() in _PREDICATES else
                       _PREDICATES[next(k for k in _PREDICATES if k.upper() == name.upper())]):
            if self.rng.random() < const_p:
                out.append(_quote(self.rng, self.rng.choice(_CONSTANTS)))
            else:
                out.append(self.rng.choice(vars_))
        return out

    def atom(self, vars_: list[str], name: str | None = None, args: list[str] | None = None) -> str:
        name = name or self.pred()
        args = args if args is not None else self.args(name, vars_)
        sep = ", " if self.rng.random() < 0.9 else ","
        return f"{name}({sep.join(args)})"

    @staticmethod
    def arity(name: str) -> int:
        return next(a for k, a in _PREDICATES.items() if k.upper() == name.upper())

    # -- logical ----------------------------------------------------------------
    def logical(self) -> str:
        rng = self.rng
        pool = rng.sample(_VARS, rng.randint(2, 5))
        n_pos = rng.choice([1, 1, 2, 2, 2, 3, 3, 4, 5])
        body: list[str] = []
        bound: list[str] = []
        for k in range(n_pos):
            name = self.pred()
            args = self.args(name, pool, 0.2)
            if k == n_pos - 1:  # make sure some variable is bound
                unb = [v for v in pool if v not in bound and v not in args]
                for j in range(len(args)):
                    if unb and rng.random() < 0.7:
                        args[j] = unb.pop()
                if not any(a in pool for a in args):
                    args[0] = pool[0]
            bound.extend(a for a in args if a in pool and a not in bound)
            body.append(self.atom(pool, name, args))
        for _ in range(rng.choice([0, 0, 0, 1, 1, 2])):
            name = self.pred()
            lit = self.atom(bound, name, self.args(name, bound, 0.3))
            body.append(("~" if rng.random() < 0.7 else "!") + lit)
        if rng.random() < 0.2 and len(bound) >= 2:
            a, b = rng.sample(bound, 2)
            op = rng.choice(["!=", "%", "==", "~=", "-", "^"])
            special = f"({a} {op} {b})" if op in ("-", "^") or rng.random() < 0.5 else f"{a} {op} {b}"
            body.insert(rng.randrange(len(body) + 1), special)
        if rng.random() < 0.1 and len(body) >= 2:
            body[0] = f"({body[0]} & {body[1]})"
            del body[1]
        body = list({b.upper().replace(" ", ""): b for b in reversed(body)}.values())[::-1]
        and_ = " && " if rng.random() < 0.1 else " & "
        head = self.atom(bound)
        if rng.random() < 0.15:
            head = ("~" if rng.random() < 0.5 else "!") + head
        elif rng.random() < 0.08:
            head = "~~" + head
        if rng.random() < 0.12:
            head = f"{head} | {self.atom(bound)}"
        weighted = rng.random() < 0.85
        squared = weighted and rng.random() < 0.7
        arrow = rng.choices([">>", "->", "<<", "<-"], [70, 15, 10, 5])[0]
        if len(body) > 3 and rng.random() < 0.5:
            cut = rng.randint(1, len(body) - 1)
            body_text = and_.join(body[:cut]) + " \n" + and_.lstrip() + and_.join(body[cut:])
        else:
            body_text = and_.join(body)
        if arrow in (">>", "->"):
            sep = " \n" if rng.random() < 0.3 else " "
            text = f"{body_text}{sep}{arrow} {head}"
        else:
            text = f"{head} {arrow} {body_text}"
        if weighted:
            return f"{_weight(rng)}: {text}" + (" ^2" if squared else (" ^1" if rng.random() < 0.05 else ""))
        return f"{text} ."

    def prior(self) -> str:
        rng = self.rng
        name = self.pred()
        pool = rng.sample(_VARS, 3)
        neg = "~" if rng.random() < 0.7 else "!"
        args = self.args(name, pool, 0.1)
        if not any(a in pool for a in args):
            args[0] = pool[0]
        return f"{_weight(rng)}: {neg}{self.atom(pool, name, args)}" + (
            " ^2" if rng.random() < 0.6 else "")

    # -- arithmetic ------------------------------------------------------------------
    def coefficient(self) -> str:
        rng = self.rng
        r = rng.random()
        if r < 0.5:
            return rng.choice(["1", "1.0", "2", "0.5", "3", "-1", "1.5", "2.5E-1"])
        if r < 0.7:
            return f"({rng.randint(1, 9)} * {rng.choice(['1', '2', '0.5'])})"
        return f"({rng.randint(1, 9)} / {rng.randint(1, 9)})"

    def arithmetic(self) -> str:
        rng = self.rng
        pool = rng.sample(_VARS, 4)
        kind = rng.random()
        weighted = rng.random() < 0.6
        squared = weighted and rng.random() < 0.5
        filters = ""
        if kind < 0.4:  # a sum constraint, like the paper's
            name = self.pred(3)
            s = pool[1]
            args = [pool[0], "+" + s, pool[2]]
            lhs = f"{self.atom(pool, name, args)}"
            if rng.random() < 0.5:
                lhs = f"{self.coefficient()} * {lhs}"
            rel = rng.choice(["=", "<=", ">="])
            rhs = rng.choice(["1", "1.0", "0.5", "2"])
            if rng.random() < 0.3:
                fname = self.pred(closed=True)
                k = self.arity(fname)
                fargs = [s] + [rng.choice([pool[0], pool[2]]) for _ in range(k - 1)]
                body = self.atom(pool, fname, fargs)
                if rng.random() < 0.3:
                    body = f"{body} & !{self.atom(pool, fname, fargs[::-1] if k == 2 else fargs[:1] + fargs[1:][::-1])}"
                filters = f" {{{s}: {body}}}"
            if rng.random() < 0.3:
                atom = self.atom(pool, name, args)
                lhs = f"|{s}| * {atom}" if rng.random() < 0.5 else f"@Max[1, |{s}|] {atom}"
                if "|" in lhs and rng.random() < 0.5:
                    rhs = f"@Min[{rng.randint(1, 4)}, |{s}|]"
            text = f"{lhs} {rel} {rhs}"
        elif kind < 0.8:  # a weighted difference of two atoms
            n1, n2 = self.pred(2), self.pred(2)
            a1 = [pool[0], pool[1]]
            a2 = [pool[1], pool[0]] if rng.random() < 0.5 else [pool[0], pool[1]]
            if n1.upper() == n2.upper() and a1 == a2:
                a2 = [pool[0], pool[2]]
                a1 = [pool[0], pool[1]]
            rel = rng.choice(["=", "<=", ">="])
            text = f"{self.coefficient()} * {self.atom(pool, n1, a1)} - {self.atom(pool, n2, a2)} {rel} 0"
            if rng.random() < 0.3:
                text = f"{self.atom(pool, n1, a1)} / {rng.randint(2, 9)} + {rng.randint(1, 3)} {rel} {self.atom(pool, n2, a2)}"
        else:  # several atoms, multi-line
            atoms = []
            seen = set()
            for _ in range(rng.randint(2, 4)):
                name = self.pred()
                a = self.atom(pool, name, [rng.choice(pool[:2]) for _ in range(self.arity(name))])
                if a.upper() in seen:
                    continue
                seen.add(a.upper())
                atoms.append(a if rng.random() < 0.6 else f"{self.coefficient()} {a}")
            rel = rng.choice(["<=", ">="])
            text = " +\n    ".join(atoms) + f" {rel} {rng.randint(1, len(atoms))}"
        if weighted:
            return f"{_weight(rng)}: {text}" + (" ^2" if squared else "") + filters
        return f"{text} .{filters}"

    # -- file ------------------------------------------------------------------------
    def comment(self) -> str:
        rng = self.rng
        r = rng.random()
        words = " ".join(rng.choice(["weights", "learned", "from", "the", "paper", "rules",
                                     "for", "pedestrians", "signs", "TODO", "v2", "check"])
                         for _ in range(rng.randint(2, 8)))
        if r < 0.5:
            return f"// {words}"
        if r < 0.75:
            return f"# {words}"
        return f"/* {words}\n   {words} */"

    def rules(self, n: int) -> str:
        rng = self.rng
        out: list[str] = []
        open_end = False
        for i in range(n):
            if rng.random() < 0.08:
                out.append(self.comment())
            while True:
                r = rng.random()
                if r < 0.72:
                    rule = self.logical()
                elif r < 0.8:
                    rule = self.prior()
                else:
                    rule = self.arithmetic()
                # A weighted rule without `^2`, `.` or a filter at its end runs on into the
                # next rule unless that one starts with a weight: keep the file unambiguous.
                if not (open_end and not _WEIGHTED.match(rule)):
                    break
            open_end = not rule.endswith((".", "^1", "^2", "}"))
            if rng.random() < 0.04:
                rule += "  // " + rng.choice(["strong", "weak", "see above", "#3"])
            elif rng.random() < 0.02 and " & " in rule:
                rule = rule.replace(" & ", " /* and */ & ", 1)
            out.append(rule)
            out.append("")
        return "\n".join(out)


_WEIGHTED = re.compile(r"-?[0-9][0-9.eE-]*:")


def _args_of(lit: str) -> list[str]:
    inner = lit[lit.index("(") + 1: lit.rindex(")")]
    return [a.strip() for a in inner.split(",")]


def generate(n: int = 10_000, seed: int = 20240501) -> str:
    """The text of an ``n``-rule file; the same for the same ``n`` and ``seed``."""
    return _Gen(seed).rules(n)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("n", nargs="?", type=int, default=10_000)
    ap.add_argument("-o", "--output", default="-")
    ap.add_argument("--seed", type=int, default=20240501)
    args = ap.parse_args(argv)
    text = generate(args.n, args.seed)
    if args.output == "-":
        sys.stdout.write(text)
    else:
        with open(args.output, "w", encoding="utf-8") as f:
            f.write(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
