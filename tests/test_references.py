# SPDX-License-Identifier: GPL-3.0-or-later
"""The float64 references are checked by independent methods before they
check anything else: the closed-form primitive distances against distances
to the shapes' parametric surface patches (surface_patches.py), and the
reference soft minimum against the properties that define it."""
from __future__ import annotations

import zlib

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import reference as ref
import surface_patches as sp

SHAPES = [
    ("SPHERE", dict(radius=0.8)),
    ("BOX", dict(size=(0.9, 0.5, 0.3), rounding=0.0)),
    ("BOX", dict(size=(0.9, 0.5, 0.4), rounding=0.15)),
    ("BOX", dict(size=(0.3, 0.3, 0.3), rounding=0.3)),  # fully rounded: a sphere
    ("TORUS", dict(radius=0.8, minor_radius=0.25)),
    ("CYLINDER", dict(radius=0.6, height=1.4)),
    ("CYLINDER", dict(radius=0.2, height=2.0)),
    ("CAPSULE", dict(radius=0.35, height=1.8)),
    ("CAPSULE", dict(radius=0.5, height=0.6)),  # shorter than its diameter: a sphere
]


def _points(kind, params, seed):
    """Points everywhere: in a box around the shape, and just off the surface
    on both sides (where a wrong formula near edges and caps shows)."""
    rng = np.random.default_rng(seed)
    surface = sp.surface_points(kind, params, 0.05)
    near = surface[rng.integers(len(surface), size=150)]
    off = rng.normal(size=near.shape)
    off *= (rng.uniform(1e-3, 0.15, size=len(near)) / np.linalg.norm(off, axis=1))[:, None]
    extent = np.abs(surface).max(axis=0) * 1.6 + 0.1
    return np.concatenate([near + off, rng.uniform(-extent, extent, size=(150, 3))])


@pytest.mark.parametrize("kind,params", SHAPES, ids=[f"{k}-{i}" for i, (k, _) in enumerate(SHAPES)])
def test_closed_forms_match_the_surface_patches(kind, params):
    p = _points(kind, params, seed=zlib.crc32(repr((kind, params)).encode()))
    closed, _ = ref.prim_local(kind, params, p)
    patches = sp.signed_distance(kind, params, p)
    err = np.abs(closed - patches)
    assert err.max() <= 1e-9 * (1.0 + np.abs(closed).max()), (err.max(), p[err.argmax()])
    assert (closed < 0).any() and (closed > 0).any()


def test_box_samples_lie_on_the_patches():
    """Surface samples come from the parametrisation, not from the box formula."""
    params = dict(size=(0.9, 0.5, 0.4), rounding=0.15)
    pts = ref.surface_samples("BOX", params, n=4000)
    assert np.abs(sp.unsigned_distance(sp.box_patches(**params), pts[::40])).max() < 1e-12


_k = st.floats(0.01, 4.0)
_v = st.floats(-6.0, 6.0)


@settings(max_examples=200, deadline=None, derandomize=True)
@given(a=_v, b=_v, k=_k)
def test_reference_soft_minimum_properties(a, b, k):
    zero = np.zeros(3)
    d, _ = ref.smin(np.array(a), zero, np.array(b), zero, k)
    assert d <= min(a, b) + 1e-12
    assert d >= min(a, b) - k / 4 - 1e-12
    if abs(a - b) >= k:
        assert d == min(a, b)
    for da, db in ((1e-3, 0.0), (0.0, 1e-3), (7e-4, -5e-4)):
        d2, _ = ref.smin(np.array(a + da), zero, np.array(b + db), zero, k)
        assert abs(d2 - d) <= max(abs(da), abs(db)) + 1e-12


def test_the_balls_exact_roots_agree_with_tracing_their_field():
    """The two references for a union of balls: exact roots (trace_balls)
    and the sphere tracer on the field (trace), on rays that hit, miss,
    graze and start inside."""
    rng = np.random.default_rng(11)
    balls = [ref.Prim("SPHERE", {"radius": float(r)}, np.array([[s, 0, 0, x], [0, s, 0, y], [0, 0, s, z], [0, 0, 0, 1]]))
             for (x, y, z), r, s in zip(rng.uniform(-2, 2, (12, 3)), rng.uniform(0.2, 0.6, 12), rng.uniform(0.5, 2, 12))]
    tree = ref.Op("UNION", balls)
    origins = np.concatenate([np.tile([[0.0, -8.0, 0.0]], (400, 1)), balls[0].matrix[None, :3, 3].repeat(5, 0)])
    d = np.concatenate([rng.normal([0, 1, 0], 0.25, (400, 3)), rng.normal(size=(5, 3))])
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    exact = ref.trace_balls(*ref.ball_union(tree), origins, d, 100.0)
    traced = ref.trace(tree, origins, d, 100.0, scale=4.0)
    np.testing.assert_array_equal(exact[0], traced[0])
    hit = exact[0]
    assert 50 < hit.sum() < 400  # hits and misses both (measured: 63 hits of 405)
    np.testing.assert_allclose(exact[1][hit], traced[1][hit], atol=1e-6)
    np.testing.assert_allclose(exact[3][hit & (exact[1] > 0)], traced[3][hit & (exact[1] > 0)], atol=1e-5)
    assert np.all(exact[1][-5:] == 0.0)  # from a centre: inside at once
    assert ref.ball_union(ref.Op("UNION", balls, blend=0.1)) is None
    assert ref.ball_union(ref.Op("UNION", [ref.Prim("BOX", {"size": (1, 1, 1)})])) is None
