# SPDX-License-Identifier: GPL-3.0-or-later
"""The planted-bug list (tools/planted.py) stays applicable: each entry's
text occurs exactly once in its file, ids are unique and the tests it names
first exist. A stale entry would be reported by ``./sdf mutate planted`` and
plant nothing."""
from __future__ import annotations

import importlib.util
import os

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _planted():
    spec = importlib.util.spec_from_file_location("planted", os.path.join(ROOT, "tools", "planted.py"))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.MUTATIONS


def test_every_planted_bug_applies_once_and_names_real_tests():
    mutations = _planted()
    ids = [m.id for m in mutations]
    assert len(mutations) > 100 and len(set(ids)) == len(ids)
    stale = []
    for m in mutations:
        with open(os.path.join(ROOT, m.path), encoding="utf-8") as f:
            count = f.read().count(m.old)
        if count != 1 or m.old == m.new:
            stale.append(f"{m.id}: {count} times in {m.path}")
        for t in m.first:
            assert os.path.exists(os.path.join(ROOT, "tests", t)), (m.id, t)
    assert stale == []


def _mutate_tool():
    import sys
    sys.path.insert(0, os.path.join(ROOT, "tools"))
    spec = importlib.util.spec_from_file_location("mutate_tool", os.path.join(ROOT, "tools", "mutate.py"))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_a_budgeted_run_takes_the_bugs_in_an_order_of_each_commits_own():
    """./sdf mutate within its 30 minutes reaches only part of the list: the
    order is a permutation of the whole list, the same for one commit and
    another for the next, so successive commits start from different bugs."""
    tool, mutations = _mutate_tool(), _planted()
    a, again, b = (tool.planted_order(mutations, seed) for seed in ("c0ffee", "c0ffee", "beef42"))
    assert sorted(m.id for m in a) == sorted(m.id for m in mutations)
    assert [m.id for m in a] == [m.id for m in again] and [m.id for m in a] != [m.id for m in b]
    # the first fifth of one commit's order and of the next share few bugs
    fifth = len(mutations) // 5
    assert len({m.id for m in a[:fifth]} & {m.id for m in b[:fifth]}) < fifth // 2
