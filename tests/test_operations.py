# SPDX-License-Identifier: GPL-3.0-or-later
"""Set operations as the generated shader evaluates them, held to the
properties that define them (property-based, with hypothesis).

The operands are planes whose distances are coordinates: the first is z,
the second x, the third y. Probing map() at (x, y, z) then evaluates the
operation on (z, x, y) through the same generated code a scene uses.
"""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from addon.core import codegen, ir

# local z of each plane is world z, x, y
_AXES = (np.eye(3), np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]]),
         np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]]))


def _plane(i: int) -> ir.Primitive:
    m = np.eye(4)
    m[:3, :3] = _AXES[i]
    return ir.Primitive(f"operand {i}", "PLANE", m)


def _evaluate(ext_mod, op: str, blend: float, operands: np.ndarray) -> np.ndarray:
    """op folded over the columns of operands (N, 2 or 3), on the GPU."""
    n = operands.shape[1]
    tree = ir.SceneTree([ir.Operation("op", op, blend, [_plane(i) for i in range(n)])])
    pts = np.zeros((len(operands), 3))
    pts[:, 2], pts[:, 0] = operands[:, 0], operands[:, 1]
    if n > 2:
        pts[:, 1] = operands[:, 2]
    renderer = ext_mod("addon.gpu.renderer").get_renderer()
    return renderer.probe(codegen.generate(tree, entry="probe"), pts).astype(np.float64)


def _tol(a, b, k):
    return 4e-6 * (1.0 + np.abs(a) + np.abs(b) + k)  # float32 rounding of the inputs and the blend


_values = st.floats(-8.0, 8.0, allow_nan=False, width=32)
_pairs = st.lists(st.tuples(_values, _values), min_size=1, max_size=48)
_settings = settings(max_examples=40, deadline=None, derandomize=True)


def _with_neighbours(pairs) -> np.ndarray:
    """Each pair, then the same pair moved by up to 1e-2 on each operand."""
    p = np.asarray(pairs, dtype=np.float32).astype(np.float64)
    rng = np.random.default_rng(len(p))
    moved = p + rng.uniform(-1e-2, 1e-2, size=p.shape)
    return np.concatenate([p, moved]).astype(np.float32).astype(np.float64)


# op -> (the hard operation it softens, which side of it the blend lies, the
# difference whose size decides whether the blend reaches a point)
_SOFT = {
    "UNION": (lambda a, b: np.minimum(a, b), -1.0, lambda a, b: a - b),
    "INTERSECTION": (lambda a, b: np.maximum(a, b), 1.0, lambda a, b: a - b),
    "DIFFERENCE": (lambda a, b: np.maximum(a, -b), 1.0, lambda a, b: a + b),  # a minus b = smooth max(a, -b)
}


@pytest.mark.parametrize("op", list(_SOFT))
@_settings
@given(pairs=_pairs, k=st.floats(0.02, 4.0))
def test_soft_operation_properties(ext_mod, op, pairs, k):
    """Each soft operation lies on its side of the hard one and at most k/4
    from it, equals it once the operands differ by k or more, and is
    1-Lipschitz; the soft union is symmetric."""
    hard_of, side, gap_of = _SOFT[op]
    ab = _with_neighbours(pairs)
    a, b = ab[:, 0], ab[:, 1]
    d = _evaluate(ext_mod, op, k, ab)
    tol = _tol(a, b, k)
    hard = hard_of(a, b)
    assert np.all(side * (d - hard) >= -tol), "the blend is on the wrong side of the hard operation"
    assert np.all(side * (d - hard) <= k / 4 + tol), "the blend is more than k/4 from the hard operation"
    far = np.abs(gap_of(a, b)) >= k * (1 + 1e-5) + tol
    assert np.all(np.abs(d[far] - hard[far]) <= tol[far]), "the blend reaches past a difference of k"
    n = len(pairs)
    step = np.abs(ab[n:] - ab[:n]).max(axis=1)
    assert np.all(np.abs(d[n:] - d[:n]) <= step + tol[:n] + tol[n:]), "not 1-Lipschitz"
    if op == "UNION":
        swapped = _evaluate(ext_mod, op, k, ab[:, ::-1].copy())
        assert np.all(np.abs(swapped - d) <= tol), "the soft union depends on operand order"


@pytest.mark.parametrize("op,expected", [
    ("UNION", lambda a, b, c: np.minimum(np.minimum(a, b), c)),
    ("INTERSECTION", lambda a, b, c: np.maximum(np.maximum(a, b), c)),
    ("DIFFERENCE", lambda a, b, c: np.maximum(np.maximum(a, -b), -c)),  # the first minus all the others
])
def test_hard_operations_fold_over_every_operand(ext_mod, op, expected):
    rng = np.random.default_rng(11)
    abc = rng.uniform(-3.0, 3.0, size=(2000, 3)).astype(np.float32).astype(np.float64)
    d = _evaluate(ext_mod, op, 0.0, abc)
    np.testing.assert_allclose(d, expected(*abc.T), rtol=0, atol=1e-6)
    # every operand decides somewhere
    winners = np.argmin(np.abs(np.stack([abc[:, 0], -abc[:, 1] if op == "DIFFERENCE" else abc[:, 1],
                                         -abc[:, 2] if op == "DIFFERENCE" else abc[:, 2]], 1)
                               - d[:, None]), axis=1)
    assert set(winners) == {0, 1, 2}


def test_smooth_difference_cuts_with_every_operand(ext_mod):
    """With three operands and a blend, the third cuts too: where only it is
    inside (c < -k), the result is outside by at least -c - k/4."""
    rng = np.random.default_rng(12)
    k = 0.3
    abc = np.stack([rng.uniform(-3, -1, 500), rng.uniform(1, 3, 500), rng.uniform(-3, -1, 500)], 1)
    d = _evaluate(ext_mod, "DIFFERENCE", k, abc)
    assert np.all(d >= -abc[:, 2] - k / 4 - 1e-5)
