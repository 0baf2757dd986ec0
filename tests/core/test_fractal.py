# SPDX-License-Identifier: GPL-3.0-or-later
"""The Mandelbulb (obj.sdf.kind = 'FRACTAL'): the generated map() against a
float64 numpy evaluation of the bulb's definition, its bound holding the
solid, the safe far field, and how often the derivative estimate (no proven
bound in 3D) oversteps near the surface."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import reference as ref
from addon.core import bounds, codegen, ir, tree_data
from test_culling import _rigid
from test_generated_code import QUICK, _cpu_own

_settings = settings(max_examples=6 if QUICK else 15, deadline=None, derandomize=True)


def _world(node: ir.Fractal, pts: np.ndarray) -> np.ndarray:
    """The placed bulb's estimate at world points (local estimate times the
    matrix's smallest singular value, as for every leaf)."""
    inv, sigma = ir.affine_inverse_and_scale(node.matrix)
    local = pts @ inv[:3, :3].T + inv[:3, 3]
    return ref.mandelbulb_estimate(local, node.power, node.iterations, node.bailout) * sigma


@_settings
@given(matrix=_rigid(spread=2.0), power=st.sampled_from((2.0, 3.5, 8.0)), iterations=st.sampled_from((4, 12)),
       bailout=st.sampled_from((1.5, 2.0, 4.0)), seed=st.integers(0, 2**31))
def test_map_is_the_bulb_estimate_inside_its_reach(matrix, power, iterations, bailout, seed):
    node = ir.Fractal("bulb", matrix, power=power, iterations=iterations, bailout=bailout)
    centre, radius = bounds.bound(node)
    rng = np.random.default_rng(seed)
    dirs = rng.normal(size=(12, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    pts = centre + dirs * radius * rng.uniform(0.0, 1.0, size=(12, 1)) ** (1 / 3)  # within the reach
    expected = _world(node, pts)
    for variant in ("uniform", "constant"):
        cpu = _cpu_own(codegen.generate(ir.SceneTree([node]), entry="probe", values=variant))
        got = np.array([cpu.call("map", p) for p in pts])
        np.testing.assert_allclose(got, expected, rtol=1e-4, atol=1e-5)  # values travel as float32


@_settings
@given(matrix=_rigid(spread=2.0), bailout=st.sampled_from((1.2, 2.0, 4.0)), seed=st.integers(0, 2**31))
def test_the_solid_lies_in_its_bound_and_the_far_field_is_safe(matrix, bailout, seed):
    """Points the estimate puts inside (<= 0) lie within the bound sphere;
    beyond its reach map() is the distance to that sphere, never more than
    the distance to any inside point."""
    node = ir.Fractal("bulb", matrix, bailout=bailout)
    centre, radius = bounds.bound(node)
    rng = np.random.default_rng(seed)
    pts = centre + rng.uniform(-1.6, 1.6, size=(20000, 3)) * radius
    inside = pts[_world(node, pts) <= 0.0]
    assert len(inside) > 0
    assert np.linalg.norm(inside - centre, axis=1).max() <= radius * (1 + 1e-9)
    cpu = _cpu_own(codegen.generate(ir.SceneTree([node]), entry="probe", values="constant"))
    for p in centre + rng.normal(size=(6, 3)) * 3.0 * radius:
        d = cpu.call("map", p)
        assert d <= np.linalg.norm(inside - p, axis=1).min() + 1e-6


def _fibonacci(n: int) -> np.ndarray:
    i = np.arange(n) + 0.5
    z = 1.0 - 2.0 * i / n
    phi = np.pi * (1.0 + 5 ** 0.5) * i
    return np.stack([np.sqrt(1 - z * z) * np.cos(phi), np.sqrt(1 - z * z) * np.sin(phi), z], 1)


@pytest.mark.parametrize("power,bar", [(8.0, 0.025), (4.0, 0.03)])
def test_how_often_the_estimate_oversteps_near_the_surface(power, bar):
    """The derivative estimate is a proven bound in 2D (Koebe) but not for
    the 3D bulb. Near the surface (0 < estimate < 0.05), the share of points
    with some inside point (estimate <= 0) closer than the estimate, in 200
    directions at 30 depths each: measured 1.7 % (power 8) and 2.0 % (power
    4) of 300 points; the bars are 1.5x. The offending inside points are the
    N-iteration set's fine, disconnected detail."""
    rng = np.random.default_rng(1)
    pts = rng.uniform(-1.3, 1.3, size=(20000, 3))
    d = ref.mandelbulb_estimate(pts, power)
    near = (d > 1e-4) & (d < 0.05)
    pts, d = pts[near][:300], d[near][:300]
    assert len(pts) == 300
    dirs = _fibonacci(200)
    over = 0
    for p, dp in zip(pts, d):
        ts = np.linspace(0.0, dp, 31)[1:]
        q = (p + dirs[:, None, :] * ts[None, :, None]).reshape(-1, 3)
        over += bool((ref.mandelbulb_estimate(q, power) <= 0.0).any())
    assert over / len(pts) <= bar


def test_bad_values_name_the_object_and_the_data_evaluator_hands_fractals_back():
    with pytest.raises(ValueError, match="Bulb: the Mandelbulb's power must be at least 2"):
        ir.Fractal("Bulb", np.eye(4), power=1.0)
    with pytest.raises(ValueError, match="Bulb: the Mandelbulb's bailout must be at least 1"):
        ir.Fractal("Bulb", np.eye(4), bailout=0.5)
    with pytest.raises(ValueError, match="iterations must be 1 to 256"):
        ir.Fractal("Bulb", np.eye(4), iterations=0)
    balls = [ir.Primitive(f"b{i}", "SPHERE", np.eye(4)) for i in range(300)]
    tree = ir.SceneTree([ir.Fractal("Bulb", np.eye(4)), *balls])
    with pytest.raises(tree_data.DataError, match="Bulb: .* not fractals"):
        tree_data.encode(tree)
    # beyond the uniform block the viewport would take the data evaluator;
    # with a fractal it keeps a generated program
    assert codegen.choose_variant(tree, interactive=True) == "data"
    assert codegen.generate_chosen(tree, interactive=True).variant == "constant"
