"""Click parameter types that refuse what ``int`` and ``float`` accept but no command can
use: ``nan`` and infinities where a finite number is needed (``click.FloatRange`` lets
``nan`` through, since every comparison with it is false), and numbers not written in
ASCII digits (Python reads ``١٢``, full-width ``１２`` and ``1_000`` as numbers; a shell
script's typo should not be). A refused value is a usage error naming the option (exit 2,
as for any bad option)."""

from __future__ import annotations

import math

import click


def _plain(kind: click.ParamType, value, param, ctx) -> None:
    """Refuse a number written with anything but ASCII (digits, sign, point, exponent)."""
    if isinstance(value, str) and (not value.isascii() or "_" in value):
        kind.fail(f"{value!r} is not a number written in ASCII digits", param, ctx)


class Int(click.IntRange):
    """An integer (in a range, when given), written in ASCII digits."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        if self.min is None and self.max is None:
            self.name = "integer"  # help says INTEGER, as for click's int, not INTEGER RANGE

    def _describe_range(self) -> str:
        # no range to describe for a plain integer (click would print `x<=None`)
        return "" if self.min is None and self.max is None else super()._describe_range()

    def convert(self, value, param, ctx):
        _plain(self, value, param, ctx)
        return super().convert(value, param, ctx)


class Finite(click.FloatRange):
    """A finite float in a range, written in ASCII: ``nan``, ``inf`` and ``-inf`` are refused."""

    name = "finite number"

    def convert(self, value, param, ctx):
        _plain(self, value, param, ctx)
        rv = super().convert(value, param, ctx)
        if not math.isfinite(rv):
            self.fail(f"{value} is not a finite number", param, ctx)
        return rv


class Size(click.ParamType):
    """A memory size: ``4G``, ``512M``, ``1.5g`` or a number of bytes."""

    name = "size"

    def convert(self, value, param, ctx):
        if isinstance(value, int):
            return value
        from pslc.ground.memory import parse_size

        try:
            return parse_size(value)
        except ValueError as e:
            self.fail(str(e), param, ctx)


def not_empty(ctx, param, value):
    """A click callback: a path option given as ``""`` (an unset shell variable, say) is a
    usage error, not the option left out."""
    if isinstance(value, str) and value == "":
        raise click.BadParameter("an empty path; leave the option out, or give a path", ctx, param)
    return value

