# SPDX-License-Identifier: GPL-3.0-or-later
"""Culling by bounding spheres (addon/core/bounds.py, codegen): every bound
holds its subtree's surface (checked against surface samples and the float64
reference field, not against the bound formulas), the culled map() is a lower
bound of the true distance, it equals the unculled map() near surfaces, and
tracing gives the same hits."""
from __future__ import annotations

import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import glsl_cpu
import reference as ref
from addon.core import bounds, codegen, ir, tree_data
from test_generated_code import QUICK, _SHAPES, _matrix, _to_ref, _uniforms

_settings = settings(max_examples=10 if QUICK else 25, deadline=None, derandomize=True)
# the map comparisons run two programs on the CPU interpreter at 40-60
# points an example: 15 examples a variant (25 took 31 s of the suite)
_map_settings = settings(max_examples=10 if QUICK else 15, deadline=None, derandomize=True)


@st.composite
def _rigid(draw, spread=6.0):
    """Rotation, uniform scale and translation: the reference distances are exact."""
    q, _ = np.linalg.qr(np.array([[draw(st.floats(-1, 1)) for _ in range(3)] for _ in range(3)]) + 2 * np.eye(3))
    m = np.eye(4)
    m[:3, :3] = q * draw(st.floats(0.5, 1.5))
    m[:3, 3] = [draw(st.floats(-spread, spread)) for _ in range(3)]
    return m


@st.composite
def _solid(draw, matrix=_rigid()):
    shape = draw(st.sampled_from(sorted(s for s in _SHAPES if s != "PLANE")))
    return ir.Primitive(f"p{draw(st.integers(0, 10**6))}", shape, draw(matrix), **_SHAPES[shape](draw))


def _samples(node: ir.Primitive) -> np.ndarray:
    params = {k: getattr(node, k) for k in ("radius", "size", "rounding", "minor_radius", "height")}
    params = {"SPHERE": {"radius": params["radius"]}, "BOX": {"size": params["size"], "rounding": params["rounding"]},
              "TORUS": {"radius": params["radius"], "minor_radius": params["minor_radius"]},
              "CYLINDER": {"radius": params["radius"], "height": params["height"]},
              "CAPSULE": {"radius": params["radius"], "height": params["height"]}}[node.shape]
    return ref.surface_samples(node.shape, params, node.matrix, n=2000)


@_settings
@given(prim=_solid(matrix=_matrix()))
def test_a_primitive_bound_holds_its_surface(prim):
    """Any affine placement, shear and non-uniform scale included."""
    centre, radius = bounds.bound(prim)
    pts = _samples(prim)
    assert np.linalg.norm(pts - centre, axis=1).max() <= radius * (1 + 1e-9)


def test_planes_and_their_unions_are_unbounded():
    plane = ir.Primitive("floor", "PLANE", np.eye(4))
    ball = ir.Primitive("ball", "SPHERE", np.eye(4))
    assert bounds.bound(plane) is None
    assert bounds.bound(ir.Operation("u", "UNION", 0.0, [ball, plane])) is None
    inter = bounds.bound(ir.Operation("i", "INTERSECTION", 0.0, [plane, ball]))
    assert inter is not None and inter[1] == 1.0  # inside the ball
    # an intersection lies inside its smallest operand: the tightest bound is kept
    big = ir.Primitive("big", "SPHERE", np.eye(4), radius=3.0)
    assert bounds.bound(ir.Operation("i2", "INTERSECTION", 0.0, [big, ball]))[1] == 1.0
    assert bounds.bound(ir.Operation("d", "DIFFERENCE", 0.0, [plane, ball])) is None


@pytest.mark.parametrize("op", ["UNION", "INTERSECTION", "DIFFERENCE", "META"])
@_settings
@given(kids=st.lists(_solid(matrix=_matrix()), min_size=1, max_size=4), blend=st.sampled_from((0.0, 0.3, 1.2)),
       seed=st.integers(0, 2**31))
def test_an_operation_bound_holds_every_point_of_its_solid(op, kids, blend, seed):
    """Points where the reference field of the operation is <= 0 (its solid
    and surface, soft blends included) lie inside the bound."""
    node = ir.Operation("op", op, blend, kids)
    b = bounds.bound(node)
    assert b is not None
    centre, radius = b
    rng = np.random.default_rng(seed)
    pts = centre + rng.uniform(-1.6, 1.6, size=(4000, 3)) * (radius + 1.0)
    field = ref.scene_eval(_to_ref(node), pts)[0]
    inside = pts[field <= 0.0]
    assert np.all(np.linalg.norm(inside - centre, axis=1) <= radius * (1 + 1e-9))


def test_soft_unions_of_algebraic_surfaces_are_unbounded():
    from addon.core.polynomial import parse
    alg = ir.Algebraic("a", np.eye(4), parse("x^2 + y^2 + z^2 - 1"))
    ball = ir.Primitive("b", "SPHERE", np.eye(4))
    assert bounds.bound(alg) is not None
    assert bounds.bound(ir.Operation("u", "UNION", 0.0, [alg, ball])) is not None
    assert bounds.bound(ir.Operation("u", "UNION", 0.5, [alg, ball])) is None


def _cpu(program):
    return glsl_cpu.Program(program.typedef_source + program.fragment_source, uniforms=_uniforms(program))


@pytest.mark.parametrize("variant", codegen.VALUE_VARIANTS)
@_map_settings
@given(prims=st.lists(_solid(), min_size=codegen.CULL_MIN_OPERANDS, max_size=codegen.CULL_MIN_OPERANDS + 6),
       seed=st.integers(0, 2**31))
def test_culled_map_is_the_unculled_one(variant, prims, seed):
    """With rigid placements (the operands' fields are true distances) the
    culled map() equals the unculled one exactly, far and near, and never
    exceeds the true distance."""
    tree = ir.SceneTree([ir.Operation("u", "UNION", 0.0, prims)])
    culled = codegen.generate(tree, entry="probe", values=variant, cull=True)
    plain = codegen.generate(tree, entry="probe", values=variant)
    if variant == "data":
        ops = [{op for _, op in tree_data.instructions(p.values)} for p in (culled, plain)]
        assert tree_data.OP_BRANCH in ops[0] and tree_data.OP_BRANCH not in ops[1]
    else:
        assert "length(p - " in culled.fragment_source and "length(p - " not in plain.fragment_source
    a, b = _cpu(culled), _cpu(plain)
    rng = np.random.default_rng(seed)
    near = np.concatenate([_samples(p)[rng.integers(0, 100, 3)] for p in prims])
    pts = np.concatenate([rng.uniform(-12, 12, size=(12 if QUICK else 30, 3)),
                          near + rng.normal(scale=0.05, size=near.shape)])
    true = ref.scene_eval(ref.Op("UNION", [_to_ref(p) for p in prims]), pts)[0]
    for pt, t in zip(pts, true):
        c, u = a.call("map", pt), b.call("map", pt)
        assert c <= t + 1e-5 * (1 + abs(t)), (pt, c, t)
        assert c == u, (pt, c, u)


@pytest.mark.parametrize("variant", ["constant", "data"])
@_map_settings
@given(prims=st.lists(_solid(matrix=_matrix()), min_size=codegen.CULL_MIN_OPERANDS,
                      max_size=codegen.CULL_MIN_OPERANDS + 4), seed=st.integers(0, 2**31))
def test_culled_map_stays_a_bound_under_any_placement(variant, prims, seed):
    """Shear and non-uniform scale make the fields loose lower bounds; a
    skipped group can then only leave the value where another operand's
    bound put it: never below the unculled value, never above the distance
    to the surfaces (measured from dense surface samples, which can only
    overestimate it by their spacing)."""
    tree = ir.SceneTree([ir.Operation("u", "UNION", 0.0, prims)])
    a = _cpu(codegen.generate(tree, entry="probe", values=variant, cull=True))
    b = _cpu(codegen.generate(tree, entry="probe", values=variant))
    rng = np.random.default_rng(seed)
    pts = rng.uniform(-10, 10, size=(10 if QUICK else 25, 3))
    samples = np.concatenate([_samples(p) for p in prims])
    inside = ref.scene_eval(ref.Op("UNION", [_to_ref(p) for p in prims]), pts)[0] <= 0.0
    for pt, ins in zip(pts, inside):
        c, u = a.call("map", pt), b.call("map", pt)
        far = np.linalg.norm(samples - pt, axis=1).min()
        assert u - 1e-6 <= c, (pt, c, u)
        assert ins or c <= far + 1e-5 * (1 + far), (pt, c, far)  # map runs on float32 values


def test_culling_skips_far_groups():
    """Near any sphere of a row, map() reads that sphere's leaf only and
    skips the other groups by their bounds; its value is exact."""
    m = [np.eye(4) for _ in range(codegen.CULL_MIN_OPERANDS)]
    for i, mm in enumerate(m):
        mm[:3, 3] = (3.0 * i, 0.0, 0.0)
    tree = ir.SceneTree([ir.Primitive(f"s{i}", "SPHERE", mm) for i, mm in enumerate(m)])
    program = codegen.generate(tree, entry="probe", values="constant", cull=True)
    cpu = _cpu(program)
    real, calls = cpu.call, []

    def spy(name, *args):
        calls.append(name)
        return real(name, *args)

    cpu.call = spy
    for x in (0.0, 3.0 * (codegen.CULL_MIN_OPERANDS - 1)):
        calls.clear()
        near = cpu.call("map", np.array([x, 1.5, 0.0]))
        assert abs(near - 0.5) < 1e-6
        assert calls.count("sdSphere") <= codegen.CULL_LEAF, calls.count("sdSphere")  # measured: 2


def test_uniform_programs_group_in_tree_order():
    """Moving an object keeps a uniform program's source (the viewport never
    recompiles for a drag); constant programs group by position."""
    def tree(x):
        ms = [np.eye(4) for _ in range(codegen.CULL_MIN_OPERANDS)]
        for i, mm in enumerate(ms):
            mm[:3, 3] = (2.0 * i, 0.0, 0.0)
        ms[0][:3, 3] = (x, 0.0, 0.0)  # the others at 2 to 30
        return ir.SceneTree([ir.Primitive(f"s{i}", "SPHERE", mm, radius=0.5) for i, mm in enumerate(ms)])
    assert codegen.generate(tree(0.0), cull=True).key == codegen.generate(tree(31.0), cull=True).key
    moved = codegen.generate(tree(31.0), values="constant", cull=True).fragment_source
    # s0, moved to x = 31, is evaluated last: after s15 (x = 30)
    assert moved.index("(-31.0)") > moved.index("(-30.0)")
    kept = codegen.generate(tree(31.0), cull=True)
    first = int(re.search(r"sdSphere\(opTransform\(p, scene\.v\[(\d+)\]", kept.fragment_source).group(1))
    assert kept.values[first][3] == -31.0  # the uniform program still reads s0 first


def test_out_of_range_values_are_refused_and_never_culled():
    """A value past float32's safe range is a fatal problem; a non-finite
    transform has no bound (so it is never culled, when in doubt evaluated)."""
    ok = ir.Primitive("ok", "SPHERE", np.eye(4), radius=1e17)
    assert bounds.value_range_problem(ok) is None
    for bad in (ir.Primitive("big", "SPHERE", np.eye(4), radius=1e19),
                ir.Primitive("inf", "BOX", np.diag([np.inf, 1.0, 1.0, 1.0])),
                ir.Primitive("nan", "TORUS", np.eye(4), minor_radius=float("nan"))):
        p = bounds.value_range_problem(bad)
        assert p is not None and p.fatal and p.name == bad.name and "32-bit floats" in p.message
    assert bounds.bound(ir.Primitive("inf", "SPHERE", np.diag([np.inf, 1.0, 1.0, 1.0]))) is None


def test_reach_and_blend_warnings_need_a_bound():
    far = np.eye(4)
    far[:3, 3] = (0.0, 50.0, 0.0)
    ball = ir.Primitive("ball", "SPHERE", far, radius=2.0)
    floor = ir.Primitive("floor", "PLANE", np.eye(4))
    assert [p.name for p in bounds.beyond_reach([ball, floor], np.zeros(3), 47.9)] == ["ball"]
    assert bounds.beyond_reach([ball, floor], np.zeros(3), 48.1) == []  # 48 to the sphere's near side
    soft = ir.Operation("soft", "UNION", 4.5, [ball, ir.Primitive("b2", "SPHERE", np.eye(4), radius=1.0)])
    (p,) = bounds.blend_problems(soft)
    assert p.name == "soft" and "larger than its operands (the largest is 4 across)" in p.message
    soft.blend = 3.9
    assert bounds.blend_problems(soft) == []
    assert bounds.blend_problems(ir.Operation("s", "UNION", 9.0, [floor])) == []  # unbounded: no size to compare
