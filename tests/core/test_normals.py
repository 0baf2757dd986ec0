# SPDX-License-Identifier: GPL-3.0-or-later
"""The normal stencils (addon/core/normals.py) against the calculus they
claim: exact gradients of linear fields for every stencil, of quadratic
fields for the centrally symmetric ones, and an error that shrinks as the
radius (first order) or its square (second order); and the generated
source carries the chosen stencil alone."""
from __future__ import annotations

import re

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from addon.core import codegen, normals
from addon.core.ir import Primitive, SceneTree

SECOND_ORDER = ("CENTRAL", "OCTAHEDRON", "CUBE", "ICOSAHEDRON", "DODECAHEDRON")
# the order of the angular error in the radius (see test_error_order_on_a_sphere)
ORDER = {"FORWARD": 1, "TETRAHEDRON": 1, "CENTRAL": 2, "OCTAHEDRON": 2, "CUBE": 2, "ICOSAHEDRON": 4, "DODECAHEDRON": 4}
SAMPLES = {"FORWARD": 4, "CENTRAL": 6, "TETRAHEDRON": 4, "OCTAHEDRON": 6, "CUBE": 8, "ICOSAHEDRON": 12,
           "DODECAHEDRON": 20}

vec3 = st.tuples(*[st.floats(-3.0, 3.0)] * 3).map(np.array)


def estimate(name: str, f, p: np.ndarray, e: float) -> np.ndarray:
    at, weight = normals.stencil(name)
    g = sum(w * f(p + e * a) for a, w in zip(at, weight))
    return g / np.linalg.norm(g)


def unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


@pytest.mark.parametrize("name", normals.NORMAL_METHODS)
def test_stencil_shape(name):
    """Sample counts as the paper's solids have vertices; offsets on the unit
    sphere (FORWARD's centre aside); no two samples at one point."""
    at, weight = normals.stencil(name)
    assert len(at) == len(weight) == SAMPLES[name]
    lengths = np.linalg.norm(at, axis=1)
    assert np.allclose(lengths[lengths > 0], 1.0, atol=1e-15)
    assert (lengths == 0).sum() == (name == "FORWARD")
    assert len({tuple(np.round(a, 12)) for a in at}) == len(at)


@pytest.mark.parametrize("name", normals.NORMAL_METHODS)
@settings(max_examples=40, deadline=None)
@given(a=vec3, b=st.floats(-5, 5), p=vec3, e=st.floats(1e-3, 1.0))
def test_linear_fields_are_exact(name, a, b, p, e):
    """f = a.x + b: every stencil returns a / |a| wherever it is sampled."""
    if np.linalg.norm(a) < 1e-3:
        a = a + np.array([0.0, 0.0, 1.0])
    n = estimate(name, lambda q: a @ q + b, p, e)
    assert np.allclose(n, unit(a), atol=1e-9)


@pytest.mark.parametrize("name", SECOND_ORDER)
@settings(max_examples=40, deadline=None)
@given(a=vec3, h=st.lists(st.floats(-2, 2), min_size=6, max_size=6), p=vec3, e=st.floats(1e-3, 0.5))
def test_symmetric_stencils_are_exact_for_quadratics(name, a, h, p, e):
    """f = a.x + x^T H x / 2: the centrally symmetric stencils cancel the
    curvature term, so they return the exact gradient a + H p."""
    H = np.array([[h[0], h[3], h[4]], [h[3], h[1], h[5]], [h[4], h[5], h[2]]])
    grad = a + H @ p
    if np.linalg.norm(grad) < 1e-2:
        a = a + np.array([1.0, 0.0, 0.0])
        grad = a + H @ p
    n = estimate(name, lambda q: a @ q + 0.5 * q @ H @ q, p, e)
    assert np.allclose(n, unit(grad), atol=1e-8)


@pytest.mark.parametrize("name", normals.NORMAL_METHODS)
def test_error_order_on_a_sphere(name):
    """The worst angle to a sphere's exact normal at points of its surface,
    as the radius halves: halves for FORWARD and TETRAHEDRON (first order),
    quarters for CENTRAL, OCTAHEDRON and CUBE (second order), and falls 16x
    for ICOSAHEDRON and DODECAHEDRON, whose vertices also cancel the third
    derivatives (they are spherical 5-designs): fourth order."""
    rng = np.random.default_rng(3)
    pts = rng.normal(size=(200, 3))
    pts /= np.linalg.norm(pts, axis=1, keepdims=True)

    def worst(e):
        angles = [np.arccos(np.clip(estimate(name, lambda q: np.linalg.norm(q) - 1.0, p, e) @ p, -1, 1)) for p in pts]
        return max(angles)

    ratio = worst(0.2) / worst(0.1)
    # measured: FORWARD 2.00, TETRAHEDRON 1.97, CENTRAL and OCTAHEDRON 3.91,
    # CUBE 3.92, ICOSAHEDRON and DODECAHEDRON 15.5
    expected = 2.0 ** ORDER[name]
    assert expected * 0.9 < ratio < expected * 1.05


def _program(name: str, values: str = "constant") -> codegen.Program:
    tree = SceneTree([Primitive("s", "SPHERE", np.eye(4))])
    return codegen.generate(tree, values=values, normal_method=name)


@pytest.mark.parametrize("values", ["constant", "data"])
@pytest.mark.parametrize("name", normals.NORMAL_METHODS)
def test_only_the_chosen_stencil_is_compiled_in(name, values):
    src = _program(name, values).fragment_source
    defines = re.findall(r"#define SDF_NORMAL_STENCIL (.*)", src)
    assert len(defines) == 1
    assert defines[0].count("map(") == 1  # one call in a loop over the samples
    assert f"i < {SAMPLES[name]};" in defines[0]
    assert f"// {name}, {SAMPLES[name]} samples" in defines[0]
    assert src.count("\n  SDF_NORMAL_STENCIL\n") == 1  # its one use, in glsl/normal_stencil.glsl
    # the offsets in the source are the stencil's, to float32
    nums = [float(x) for x in re.findall(r"-?\d+\.\d+(?:e-?\d+)?", defines[0].replace("(", " ").replace(")", " "))]
    at, weight = normals.stencil(name)
    expected = [x for a, w in zip(at, weight) for x in (*w, *a)]
    assert np.allclose(nums, expected, atol=1e-7)


def test_the_stencil_is_part_of_the_key_and_refuses_unknown_names():
    keys = {_program(n).key for n in normals.NORMAL_METHODS}
    assert len(keys) == len(normals.NORMAL_METHODS)
    assert _program("CUBE").key == _program("CUBE").key
    with pytest.raises(ValueError, match="normal method 'HEXAGON'"):
        _program("HEXAGON")


def test_probe_programs_carry_no_stencil():
    tree = SceneTree([Primitive("s", "SPHERE", np.eye(4))])
    assert "SDF_NORMAL_STENCIL" not in codegen.generate(tree, entry="probe").fragment_source
