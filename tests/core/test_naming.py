# SPDX-License-Identifier: GPL-3.0-or-later
"""Operand order: the Outliner's natural, case-insensitive order of names
(core/naming.py, a sort key), against its documented rules and against
Blender's own comparison written differently (its character loop)."""
from __future__ import annotations

from hypothesis import given, settings, strategies as st

from addon.core.naming import natural_compare, natural_key, natural_sort_key, operand_key, reordered


def test_examples_from_the_outliner():
    names = ["part10", "Cutter", "part2", "base", "Part1", "part02", "a.b", "a 1.b", "B", "b", "box.001", "box"]
    assert sorted(names, key=natural_key) == [
        "a.b", "a 1.b", "B", "b", "base", "box", "box.001", "Cutter", "Part1", "part2", "part02", "part10"]
    # Python's own order puts every capital first: that is what the code did before
    assert sorted(["base", "Cutter"]) == ["Cutter", "base"]
    assert natural_compare("base", "Cutter") < 0 < natural_compare("Cutter", "base")
    assert natural_compare("part2", "part10") < 0
    assert natural_compare("x", "x") == 0


def _blender_compare(a: str, b: str) -> int:
    """Blender's BLI_strcasecmp_natural as its source describes it, a
    character loop (the product uses a sort key): at a digit in both names
    the numbers compare (leading zeros skipped, a longer run is larger, the
    first pair that differs in zeros remembered); otherwise lower-cased
    characters, a '.' first; at the end of either name, the zeros, then
    byte order of the whole names."""
    s1, s2 = a.encode(), b.encode()
    i = j = 0
    tie = 0
    low = lambda c: c + 32 if 65 <= c <= 90 else c
    while True:
        if i < len(s1) and j < len(s2) and chr(s1[i]).isdigit() and chr(s2[j]).isdigit():
            e1, e2 = i, j
            while e1 < len(s1) and chr(s1[e1]).isdigit():
                e1 += 1
            while e2 < len(s2) and chr(s2[e2]).isdigit():
                e2 += 1
            n1, n2 = s1[i:e1].lstrip(b"0"), s2[j:e2].lstrip(b"0")
            if (len(n1), n1) != (len(n2), n2):
                return -1 if (len(n1), n1) < (len(n2), n2) else 1
            z1, z2 = (e1 - i) - len(n1), (e2 - j) - len(n2)
            if tie == 0 and z1 != z2:
                tie = 1 if z1 > z2 else -1
            i, j = e1, e2
        if i >= len(s1) or j >= len(s2):
            break
        c1, c2 = low(s1[i]), low(s2[j])
        if c1 != c2:
            if c1 == 46:
                return -1
            if c2 == 46:
                return 1
            return -1 if c1 < c2 else 1
        i, j = i + 1, j + 1
    return tie or (s1 > s2) - (s1 < s2)


_names = st.text(alphabet="abAB0129 ._-", min_size=0, max_size=7)


@settings(max_examples=600, deadline=None, derandomize=True)
@given(_names, _names)
def test_agrees_with_blenders_comparison(a, b):
    """Everywhere but where one name's runs (numbers by value, letters
    ignoring case) start the other's (Blender then orders by the zeros, then
    by bytes, which is no total order: see test_a_total_order; '00' and '0A'
    are such a pair), with spaces, punctuation and zeros."""
    ta, tb = natural_sort_key(a)[0], natural_sort_key(b)[0]
    if ta != tb and (ta[:len(tb)] == tb or tb[:len(ta)] == ta):
        shorter, longer = (a, b) if len(ta) < len(tb) else (b, a)
        assert natural_compare(shorter, longer) < 0  # a prefix comes first
        return
    assert natural_compare(a, b) == _blender_compare(a, b), (a, b)


@settings(max_examples=300, deadline=None)
@given(st.text(alphabet="aB9_.", max_size=5), st.integers(0, 10**6), st.integers(0, 10**6),
       st.text(alphabet="aB9_.", max_size=5))
def test_numbers_compare_by_value(prefix, m, n, suffix):
    if prefix[-1:].isdigit() or suffix[:1].isdigit():
        return  # the number would run into its neighbours
    a, b = f"{prefix}{m}{suffix}", f"{prefix}{n}{suffix}"
    assert (natural_compare(a, b) > 0) - (natural_compare(a, b) < 0) == (m > n) - (m < n)


@settings(max_examples=300, deadline=None)
@given(st.lists(st.text(alphabet="abAB01._ ", max_size=6), min_size=3, max_size=3))
def test_a_total_order(names):
    a, b, c = names
    assert natural_compare(a, b) == -natural_compare(b, a)
    assert (natural_compare(a, b) == 0) == (a == b)
    ordered = sorted(names, key=natural_key)
    for x, y in zip(ordered, ordered[1:]):
        assert natural_compare(x, y) <= 0
    if natural_compare(a, b) <= 0 and natural_compare(b, c) <= 0:
        assert natural_compare(a, c) <= 0


@settings(max_examples=300, deadline=None)
@given(st.text(alphabet="abcXYZ_", min_size=1, max_size=6), st.text(alphabet="abcXYZ_", min_size=1, max_size=6))
def test_case_does_not_order_different_names(a, b):
    if a.lower().startswith(b.lower()) or b.lower().startswith(a.lower()):
        return  # one is a prefix of the other: it comes first, whatever the case
    assert natural_compare(a, b) == natural_compare(a.swapcase(), b) == natural_compare(a, b.upper())


def test_explicit_order_comes_first_then_names():
    items = [("zeta", 0), ("Alpha", 0), ("mid", 2), ("first", 1), ("beta", 0)]
    got = [n for n, _ in sorted(items, key=lambda t: operand_key(*t))]
    assert got == ["first", "mid", "Alpha", "beta", "zeta"]


def test_reordered_moves_one_name():
    assert reordered("abcd", 2, -1) == ["a", "c", "b", "d"]
    assert reordered("abcd", 0, -1) == ["a", "b", "c", "d"]
    assert reordered("abcd", 3, 1) == ["a", "b", "c", "d"]
    assert reordered("abcd", 1, 5) == ["a", "c", "d", "b"]
