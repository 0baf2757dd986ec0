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
