"""Fast constructors for the frozen dataclasses built in bulk (AST and IR nodes).

A frozen dataclass's ``__init__`` sets each field through ``object.__setattr__``;
building hundreds of thousands of nodes that way dominates parsing a large
file. :func:`maker` returns a function with the same positional signature that
creates the same object (same class, same field values, so ``==`` and
``hash`` agree) by writing the slots directly. Classes with a
``__post_init__`` get their own class back, except :class:`pslc.source.Span`,
whose only check (``end >= start``) the maker repeats.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Callable

from pslc.source import Span
from pslc.syntax import ast


def maker(cls: type) -> Callable[..., Any]:
    fields = [f for f in dataclasses.fields(cls) if f.init]
    names = [f.name for f in fields]
    post = getattr(cls, "__post_init__", None)
    from pslc.source import Span

    if post is not None and cls is not Span:
        return cls
    params = []
    env: dict[str, Any] = {"_new": object.__new__, "_cls": cls}
    for f in fields:
        if f.default is not dataclasses.MISSING:
            env[f"_d_{f.name}"] = f.default
            params.append(f"{f.name}=_d_{f.name}")
        elif f.default_factory is not dataclasses.MISSING:  # pragma: no cover - not used
            return cls
        else:
            params.append(f.name)
    slotted = "__slots__" in cls.__dict__
    body = ["    o = _new(_cls)"]
    if cls is Span:
        body.insert(0, "    if end < start: end = start")
    if slotted:
        for n in names:
            env[f"_s_{n}"] = cls.__dict__[n].__set__
            body.append(f"    _s_{n}(o, {n})")
    else:
        items = ", ".join(f"{n!r}: {n}" for n in names)
        body.append(f"    o.__dict__.update({{{items}}})")
    body.append("    return o")
    src = f"def make({', '.join(params)}):\n" + "\n".join(body) + "\n"
    exec(src, env)  # noqa: S102 - generated from the dataclass's own field names
    make = env["make"]
    make.__name__ = f"make_{cls.__name__}"
    return make


# The makers of the nodes the parser builds (same objects as the dataclasses' own __init__).
mk_span = maker(Span)
mk_var = maker(ast.Variable)
mk_const = maker(ast.Constant)
mk_sumvar = maker(ast.SumVariable)
mk_atom = maker(ast.Atom)
mk_special = maker(ast.SpecialAtom)
mk_literal = maker(ast.Literal)
mk_number = maker(ast.Number)
mk_logical = maker(ast.LogicalRule)
mk_comment = maker(ast.Comment)
mk_cardinality = maker(ast.Cardinality)
mk_minmax = maker(ast.MinMax)
mk_binarycoefficient = maker(ast.BinaryCoefficient)
mk_summand = maker(ast.Summand)
mk_filter = maker(ast.Filter)
mk_filterand = maker(ast.FilterAnd)
mk_filteror = maker(ast.FilterOr)
mk_filternot = maker(ast.FilterNot)
mk_arithmeticrule = maker(ast.ArithmeticRule)
