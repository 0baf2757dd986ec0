# SPDX-License-Identifier: GPL-3.0-or-later
"""Operand order: the order Blender's Outliner lists objects in, and an
explicit order that artists set without renaming.

The Outliner sorts names "naturally" and without regard to case
(``BLI_strcasecmp_natural`` in Blender's blenlib): runs of digits compare as
numbers (``part2`` before ``part10``), letters compare as lower case
(``base`` before ``Cutter``), a ``.`` comes before any other character, a
name that is a prefix of another comes first, and names equal in all of that
are told apart by their leading zeros (fewer first), then by plain byte order
(so ``A`` before ``a``). Written here from that description, as a sort key
(lower-casing ASCII letters only, as Blender does).
"""
from __future__ import annotations

import re
from typing import Iterable


def _token(t: str) -> tuple:
    if t.isdigit():
        digits = t.lstrip("0")
        return (48, len(digits), digits)  # a number ranks among characters as a digit does
    c = ord(t)
    c = c + 32 if 65 <= c <= 90 else c
    return (-1 if c == 46 else c, 0, "")


def natural_sort_key(name: str) -> tuple:
    """The sort key: the name's runs of ASCII digits (as numbers) and other
    characters (lower-cased, a '.' before all), then its leading zeros, then
    its bytes. A key makes it a total order; Blender's own comparison, which
    breaks ties between a name and a longer one by byte order, is not
    ('b' < 'b0' < 'B1' < 'b' there), and agrees with it everywhere else."""
    tokens = re.findall(r"[0-9]+|[^0-9]", name)
    zeros = tuple(len(t) - len(t.lstrip("0")) for t in tokens if t.isdigit())
    return tuple(_token(t) for t in tokens), zeros, name.encode("utf-8")


def natural_compare(a: str, b: str) -> int:
    """-1, 0 or 1 as ``a`` sorts before, with or after ``b`` in the Outliner."""
    ka, kb = natural_sort_key(a), natural_sort_key(b)
    return (ka > kb) - (ka < kb)


natural_key = natural_sort_key


def operand_key(name: str, order: int):
    """Sort key of an operand: those with an explicit order (``order`` > 0,
    set by moving operands in the panel) first, by that order; the others
    after them, as the Outliner lists their names."""
    return (0, order, natural_key(name)) if order > 0 else (1, 0, natural_key(name))


def reordered(names: Iterable[str], index: int, offset: int) -> list[str]:
    """The names with the one at ``index`` moved by ``offset`` places
    (clamped to the ends of the list)."""
    out = list(names)
    if not 0 <= index < len(out):
        raise IndexError(f"no operand at position {index}")
    target = min(max(index + offset, 0), len(out) - 1)
    out.insert(target, out.pop(index))
    return out
