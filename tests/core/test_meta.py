# SPDX-License-Identifier: GPL-3.0-or-later
"""Meta-surfaces (obj.sdf.operation = 'META'): the generated map() against
the float64 reference (tests/reference.py ``meta``, Blinn's sum taken n-ary
in one go, where the shader folds a binary form), and the properties that
make it safe to trace: a lower bound of the distance to its own surface
(checked against the surface found by dense sampling along rays), no larger
than the union, at most r ln n below it, and independent of operand order."""
from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

import glsl_cpu
import reference as ref
from addon.core import bounds, codegen, ir
from test_culling import _solid
from test_generated_code import QUICK, _cpu_own, _to_ref

_settings = settings(max_examples=8 if QUICK else 20, deadline=None, derandomize=True)
_radius = st.floats(0.05, 1.0)


def _meta(kids, r):
    return ir.Operation("meta", "META", r, kids)


def _fibonacci(n: int) -> np.ndarray:
    i = np.arange(n) + 0.5
    z = 1.0 - 2.0 * i / n
    phi = np.pi * (1.0 + 5 ** 0.5) * i
    s = np.sqrt(1.0 - z * z)
    return np.stack([s * np.cos(phi), s * np.sin(phi), z], 1)


@_settings
@given(kids=st.lists(_solid(), min_size=1, max_size=4), r=_radius, seed=st.integers(0, 2**31))
def test_map_is_the_blobby_sum(kids, r, seed):
    """Every variant's map() equals -r ln sum exp(-d_i / r) of the operands'
    exact distances, taken n-ary in float64."""
    tree = ir.SceneTree([_meta(kids, r)])
    rng = np.random.default_rng(seed)
    pts = rng.uniform(-8.0, 8.0, size=(10, 3))
    expected = ref.scene_eval(_to_ref(tree.roots[0]), pts)[0]
    for variant in codegen.VALUE_VARIANTS:
        cpu = _cpu_own(codegen.generate(tree, entry="probe", values=variant))
        got = np.array([cpu.call("map", p) for p in pts])
        np.testing.assert_allclose(got, expected, rtol=1e-5, atol=1e-5)  # values travel as float32


@_settings
@given(kids=st.lists(_solid(), min_size=2, max_size=4), r=_radius, seed=st.integers(0, 2**31))
def test_the_field_is_a_safe_bound_of_its_own_surface(kids, r, seed):
    """map()'s magnitude at a point never exceeds the distance to the
    meta-surface: the reference field keeps its sign within that radius,
    sampled along 400 directions at 200 depths each (near and far points)."""
    node = _meta(kids, r)
    cpu = _cpu_own(codegen.generate(ir.SceneTree([node]), entry="probe", values="constant"))
    rng = np.random.default_rng(seed)
    centre, radius = bounds.bound(node)
    dirs = _fibonacci(400)
    for p in centre + rng.uniform(-1.2, 1.2, size=(3, 3)) * radius:
        f = cpu.call("map", p)
        ts = np.linspace(0.0, abs(f) * (1 - 1e-6), 201)[1:]
        field = ref.scene_eval(_to_ref(node), p + dirs[:, None, :] * ts[None, :, None])[0]
        assert np.all(np.sign(field) == np.sign(f)), (p, f)


@_settings
@given(kids=st.lists(_solid(), min_size=2, max_size=4), r=_radius, seed=st.integers(0, 2**31))
def test_union_below_and_order_free(kids, r, seed):
    """min d_i - r ln n <= map() <= min d_i (the meta-surface holds the
    union and swells it by at most r ln n); reversing the operands changes
    nothing beyond rounding; 1-Lipschitz between nearby points."""
    rng = np.random.default_rng(seed)
    pts = rng.uniform(-6.0, 6.0, size=(8, 3))
    forward = _cpu_own(codegen.generate(ir.SceneTree([_meta(kids, r)]), entry="probe", values="constant"))
    backward = _cpu_own(codegen.generate(ir.SceneTree([_meta(kids[::-1], r)]), entry="probe", values="constant"))
    hard = _cpu_own(codegen.generate(ir.SceneTree([ir.Operation("u", "UNION", 0.0, kids)]), entry="probe",
                                     values="constant"))
    for p in pts:
        d, u = forward.call("map", p), hard.call("map", p)
        assert u - r * np.log(len(kids)) - 1e-9 <= d <= u + 1e-12
        assert abs(backward.call("map", p) - d) <= 1e-9 * (1.0 + abs(d))
        q = p + rng.normal(size=3) * 0.05
        assert abs(forward.call("map", q) - d) <= np.linalg.norm(q - p) * (1 + 1e-9) + 1e-12


def test_nearby_operands_flow_together_and_far_ones_do_not():
    """Balls of radius 1, 0.5 apart at their surfaces: with r = 0.5 the
    point midway between the first two (outside both by 0.25) is inside the
    meta-surface (0.25 - r ln 2 < 0: the blobs merge), and further inside
    with a third ball beyond (every operand adds to the sum); a ball 22 r
    away changes the field by less than 1e-6."""
    def ball(x):
        m = np.eye(4)
        m[0, 3] = x
        return ir.Primitive(f"b{x}", "SPHERE", m, radius=1.0)

    r = 0.5
    two = _cpu_own(codegen.generate(ir.SceneTree([_meta([ball(0.0), ball(2.5)], r)]), entry="probe"))
    three = _cpu_own(codegen.generate(ir.SceneTree([_meta([ball(0.0), ball(2.5), ball(5.0)], r)]), entry="probe"))
    gap = np.array([1.25, 0.0, 0.0])
    d2, d3 = two.call("map", gap), three.call("map", gap)
    assert d2 < 0.0 and d3 < d2
    far = _cpu_own(codegen.generate(ir.SceneTree([_meta([ball(0.0), ball(2.0 + 20 * r + 1.0)], r)]), entry="probe"))
    alone = _cpu_own(codegen.generate(ir.SceneTree([ball(0.0)]), entry="probe"))
    p = np.array([1.0, 0.0, 0.0])
    assert abs(far.call("map", p) - alone.call("map", p)) < 1e-6


def test_meta_at_zero_radius_is_the_union():
    kids = [ir.Primitive("a", "SPHERE", np.eye(4)), ir.Primitive("b", "BOX", np.eye(4), size=(0.5, 2.0, 0.5))]
    meta = codegen.generate(ir.SceneTree([_meta(kids, 0.0)]), entry="probe", values="constant")
    union = codegen.generate(ir.SceneTree([ir.Operation("u", "UNION", 0.0, kids)]), entry="probe", values="constant")
    assert "opMeta" not in meta.fragment_source and "op_meta.glsl" not in meta.includes
    assert meta.fragment_source == union.fragment_source
    with_r = codegen.generate(ir.SceneTree([_meta(kids, 0.2)]), entry="probe", values="constant")
    assert "op_meta.glsl" in with_r.includes and "op_smooth.glsl" not in with_r.includes
    assert isinstance(glsl_cpu.Program(with_r.typedef_source + with_r.fragment_source).call("map", np.zeros(3)), float)
