# SPDX-License-Identifier: GPL-3.0-or-later
"""Modifiers (round, shell, mirror, elongate, linear and radial arrays, displace),
the generated map() run in float64 (glsl_cpu.py) against a numpy reference
written from each operation's definition (every copy of an array, not the
cells the shader checks):
- the field never exceeds the true distance to its own zero set, sampled
  densely (sign changes on a grid, bisected);
- near the surface it is the reference's field: the checked cells hold the
  nearest copy;
- the data-driven evaluator refuses modifiers and the bake falls back to
  generated code."""
from __future__ import annotations

import os

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

import glsl_cpu
import reference as ref
from addon.core import codegen, ir

QUICK = bool(os.environ.get("MUTANT_UNDER_TEST"))
_settings = settings(max_examples=10 if QUICK else 30, deadline=None, derandomize=True)


def _rot_z(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _child_ref(child: list, q: np.ndarray) -> np.ndarray:
    """The assembly's field (a union of primitives) at local points."""
    return ref.scene_eval(ref.Op("UNION", [ref.Prim(s, dict(p), m) for s, p, m in child]), q)[0]


def _modified_ref(mod: ir.Modifier, child: list, q: np.ndarray) -> np.ndarray:
    """Each modifier from its definition, in float64."""
    f = lambda x: _child_ref(child, x)  # noqa: E731
    if mod.kind == "ROUND":
        return f(q) - mod.amount
    if mod.kind == "SHELL":
        return np.abs(f(q)) - 0.5 * mod.amount
    if mod.kind == "MIRROR":
        return f(np.where(np.array(mod.axes), np.abs(q), q))
    if mod.kind == "ELONGATE":
        h = np.array(mod.size)
        return f(q - np.clip(q, -h, h))
    if mod.kind == "ARRAY":
        return np.min([f(q - i * np.array(mod.offset)) for i in range(mod.count)], axis=0)
    if mod.kind == "DISPLACE":
        # sum over octaves of a 2^-o sin sin sin of 2^o s R^o q, the field plus it over (1 + n a s)
        turn = np.array([[0.36, 0.48, -0.8], [-0.8, 0.6, 0.0], [0.48, 0.64, 0.6]]).T
        noise, x = np.zeros(len(q)), q * mod.scale
        for o in range(mod.count):
            noise += mod.amount * 0.5 ** o * np.prod(np.sin(x), axis=1)
            x = 2.0 * x @ turn.T
        return (f(q) + noise) / (1.0 + mod.count * mod.amount * mod.scale)
    if mod.kind in ("TWIST", "BEND"):
        # the warped field (the shapes' space turned by k z or k x about the axis), and its
        # factor written from the Jacobian's norm, against the zero set sampled densely
        perm = {0: [1, 2, 0], 1: [2, 0, 1], 2: [0, 1, 2]}[mod.axis]
        back = np.argsort(perm)
        w = q[:, perm]
        angle = -mod.amount * (w[:, 0] if mod.kind == "BEND" else w[:, 2])
        c, s = np.cos(angle), np.sin(angle)
        warped = np.stack([c * w[:, 0] - s * w[:, 1], s * w[:, 0] + c * w[:, 1], w[:, 2]], axis=1)[:, back]
        return f(warped)
    # RADIAL: copy k is the shape turned by k 2pi/n about Z
    return np.min([f(q @ _rot_z(2.0 * np.pi * k / mod.count)) for k in range(mod.count)], axis=0)


def _placement_matrix(loc, angle, scale) -> np.ndarray:
    m = np.eye(4)
    m[:3, :3] = _rot_z(angle) @ np.diag([1.0, 1.0, 1.0]) * scale
    m[:3, 3] = loc
    return m


@st.composite
def _case(draw):
    kind = draw(st.sampled_from(ir.MODIFIERS))
    child = []
    for _ in range(draw(st.integers(1, 2))):
        shape = draw(st.sampled_from(("SPHERE", "BOX", "TORUS", "CAPSULE")))
        params = {"SPHERE": dict(radius=draw(st.floats(0.2, 0.6))),
                  "BOX": dict(size=tuple(draw(st.floats(0.1, 0.5)) for _ in range(3)), rounding=0.0),
                  "TORUS": dict(radius=draw(st.floats(0.3, 0.6)), minor_radius=draw(st.floats(0.05, 0.2))),
                  "CAPSULE": dict(radius=draw(st.floats(0.1, 0.3)), height=draw(st.floats(0.3, 1.0)))}[shape]
        m = _placement_matrix([draw(st.floats(-0.6, 1.8)) for _ in range(3)], draw(st.floats(-3, 3)), 1.0)
        child.append((shape, params, m))
    mod = ir.Modifier(
        kind, amount=draw(st.floats(0.02, 0.3) if kind not in ("TWIST", "BEND") else st.floats(-2.0, 2.0)),
        axes=tuple(draw(st.booleans()) for _ in range(3)),
        size=tuple(draw(st.floats(0.0, 0.5)) for _ in range(3)),
        count=draw(st.integers(1, 12 if kind != "DISPLACE" else 4)),
        offset=tuple(draw(st.floats(-1.2, 1.2)) for _ in range(3)),
        scale=draw(st.floats(1.0, 6.0)), axis=draw(st.integers(0, 2)))
    place = _placement_matrix([draw(st.floats(-1, 1)) for _ in range(3)], draw(st.floats(-3, 3)),
                              draw(st.floats(0.6, 1.6)))
    return mod, child, place


def _program(mod, child, place):
    assembly = ir.Assembly("modified", [ir.Primitive(f"p{i}", s, m, **p) for i, (s, p, m) in enumerate(child)])
    tree = ir.SceneTree([ir.Instance("modifier", place, assembly, modifier=mod)])
    program = codegen.generate(tree, entry="probe", values="constant")
    return tree, glsl_cpu.Program(program.typedef_source + program.fragment_source)


def _world_ref(mod, child, place, x):
    inv = np.linalg.inv(place)
    q = x @ inv[:3, :3].T + inv[:3, 3]
    return _modified_ref(mod, child, q) * np.linalg.svd(place[:3, :3], compute_uv=False)[-1]


def _zero_set(field, lo, hi, n=28):
    """Points of the zero set: sign changes between grid neighbours, bisected."""
    axes = [np.linspace(lo[i], hi[i], n) for i in range(3)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1)
    values = field(grid.reshape(-1, 3)).reshape(n, n, n)
    found = []
    for axis in range(3):
        a = [slice(None)] * 3
        b = [slice(None)] * 3
        a[axis], b[axis] = slice(0, -1), slice(1, None)
        change = np.sign(values[tuple(a)]) != np.sign(values[tuple(b)])
        pa, pb = grid[tuple(a)][change], grid[tuple(b)][change]
        fa = values[tuple(a)][change]
        for _ in range(30):
            mid = 0.5 * (pa + pb)
            fm = field(mid)
            left = np.sign(fm) == np.sign(fa)
            pa = np.where(left[:, None], mid, pa)
            fa = np.where(left, fm, fa)
            pb = np.where(left[:, None], pb, mid)
        found.append(0.5 * (pa + pb))
    return np.concatenate(found), float(max((hi[i] - lo[i]) / (n - 1) for i in range(3)))


@_settings
@given(case=_case(), seed=st.integers(0, 2**31))
def test_a_modified_field_never_exceeds_the_distance_to_its_own_zero_set(case, seed):
    """The generated field of every modifier, at random points, against the
    distance to its zero set sampled densely (its own surface, found from
    the reference); and equal to the reference near the surface."""
    mod, child, place = case
    tree, cpu = _program(mod, child, place)
    from addon.core.bounds import bound

    sphere = bound(tree.roots[0])
    assert sphere is not None
    c, r = np.asarray(sphere[0]), float(sphere[1])
    lo, hi = c - r - 0.3, c + r + 0.3
    field = lambda x: _world_ref(mod, child, place, x)  # noqa: E731
    surface, spacing = _zero_set(field, lo, hi)
    rng = np.random.default_rng(seed)
    pts = rng.uniform(lo - 0.5, hi + 0.5, size=(14, 3))
    got = np.array([cpu.call("map", p) for p in pts])
    want = field(pts)
    # a warp's field is the warped one divided by its Lipschitz factor: not the reference's
    # value, but its sign; the others' is the reference's near the surface, no larger elsewhere
    exact = mod.kind not in ("TWIST", "BEND")
    if exact:
        assert np.all(got <= want + 1e-5), (got - want).max()
    if len(surface):
        dist = np.min(np.linalg.norm(pts[:, None, :] - surface[None, :, :], axis=-1), axis=1)
        # the sampled set lies within a grid spacing of every part of the surface
        assert np.all(got <= dist + spacing), (got - dist).max()
    # near the surface the checked cells hold the nearest copy: the reference's value
    near = surface[rng.choice(len(surface), size=min(6, len(surface)), replace=False)] if len(surface) else pts[:0]
    near = near + rng.normal(scale=0.03, size=near.shape)
    got_near, want_near = np.array([cpu.call("map", p) for p in near]), field(near)
    if exact:
        np.testing.assert_allclose(got_near, want_near, rtol=1e-5, atol=1e-5)
    else:
        sure = np.abs(want_near) > 1e-4
        assert np.array_equal(np.sign(got_near[sure]), np.sign(want_near[sure]))
    # the sphere bounds the surface (culling relies on it)
    if len(surface):
        assert np.all(np.linalg.norm(surface - c, axis=1) <= r + 1e-6)


def test_arrays_check_only_the_nearby_cells_and_the_data_evaluator_refuses_modifiers():
    """A 1,000-copy array costs the code of one copy (a loop over the
    nearby cells), and the bake's evaluator choice falls back to generated
    code, since the data-driven evaluator holds no modifiers."""
    child = [("SPHERE", dict(radius=0.3), np.eye(4))]
    mod = ir.Modifier("ARRAY", count=1000, offset=(1.0, 0.0, 0.0))
    tree, cpu = _program(mod, child, np.eye(4))
    source = codegen.generate(tree, entry="probe", values="constant").fragment_source
    assert source.count("sdSphere(") == 2  # its definition and one call, in the loop
    for x in (0.0, 3.4, 999.2, 1200.0, -5.0):
        p = np.array([x, 0.2, 0.0])
        assert abs(cpu.call("map", p) - _modified_ref(mod, child, p[None])[0]) < 1e-5
    program = codegen.generate_chosen(tree, interactive=False, rays=1e9)
    assert program.variant != "data"


def test_radial_and_linear_arrays_of_many_copies_far_from_their_axis():
    """Copies far apart (only the nearest cells checked): at points by each
    copy's surface the field is the reference's, and everywhere no larger."""
    child = [("BOX", dict(size=(0.3, 0.2, 0.25), rounding=0.0), _placement_matrix([2.0, 0.3, 0.1], 0.4, 1.0))]
    rng = np.random.default_rng(4)
    for mod in (ir.Modifier("RADIAL", count=12), ir.Modifier("ARRAY", count=9, offset=(0.9, 0.4, 0.0))):
        tree, cpu = _program(mod, child, np.eye(4))
        source = codegen.generate(tree, entry="probe", values="constant").fragment_source
        assert "for (int j = -1; j <= 1; j += 2)" in source  # the farther copies are bounded, not evaluated
        for k in range(mod.count):
            if mod.kind == "RADIAL":
                centre = _rot_z(2.0 * np.pi * k / mod.count) @ np.array([2.0, 0.3, 0.1])
            else:
                centre = np.array([2.0, 0.3, 0.1]) + k * np.array(mod.offset)
            # points by the copy's surface: the reference's value (the copy is checked)
            pts = centre + rng.normal(size=(40, 3)) * np.array([0.35, 0.25, 0.3])
            want = _modified_ref(mod, child, pts)
            pts, want = pts[np.abs(want) < 0.05][:3], want[np.abs(want) < 0.05][:3]
            assert len(pts)
            np.testing.assert_allclose([cpu.call("map", p) for p in pts], want, rtol=1e-5, atol=1e-5)
        far = rng.uniform(-4, 4, size=(20, 3))
        assert np.all(np.array([cpu.call("map", p) for p in far]) <= _modified_ref(mod, child, far) + 1e-5)


def test_strong_warps_are_divided_by_their_factor():
    """A box twisted and bent hard (k E about 2): just off its surface the
    field stays below the distance to the warped surface sampled densely,
    which an undivided field would exceed by about the factor (2.4 for the
    twist, 3 for the bend)."""
    child = [("BOX", dict(size=(0.25, 0.6, 0.9), rounding=0.0), _placement_matrix([0.3, 0.0, 0.0], 0.3, 1.0))]
    rng = np.random.default_rng(11)
    for mod in (ir.Modifier("TWIST", amount=2.0, axis=2), ir.Modifier("BEND", amount=1.6, axis=1)):
        tree, cpu = _program(mod, child, np.eye(4))
        from addon.core.bounds import bound

        c, r = bound(tree.roots[0])
        field = lambda x: _modified_ref(mod, child, x)  # noqa: E731
        surface, spacing = _zero_set(field, np.asarray(c) - r - 0.2, np.asarray(c) + r + 0.2, n=44)
        picks = surface[rng.choice(len(surface), size=12, replace=False)]
        pts = picks + rng.normal(size=picks.shape) * 0.25
        dist = np.min(np.linalg.norm(pts[:, None, :] - surface[None, :, :], axis=-1), axis=1)
        got = np.array([cpu.call("map", p) for p in pts])
        assert np.all(got <= dist + 0.5 * spacing), (mod.kind, (got - dist).max(), spacing)


def test_mirror_keeps_the_positive_side():
    """A box off-centre on +X and a ball on -Y, mirrored across X and Y: the
    field is the reference's (the positive parts reflected), so the ball,
    on the negative side of Y, is gone and the box is drawn on both sides."""
    child = [("BOX", dict(size=(0.3, 0.2, 0.25), rounding=0.0), _placement_matrix([0.9, 0.3, 0.0], 0.3, 1.0)),
             ("SPHERE", dict(radius=0.3), _placement_matrix([0.0, -0.9, 0.0], 0.0, 1.0))]
    mod = ir.Modifier("MIRROR", axes=(True, True, False))
    _, cpu = _program(mod, child, np.eye(4))
    pts = np.random.default_rng(6).uniform(-1.5, 1.5, size=(30, 3))
    got = np.array([cpu.call("map", p) for p in pts])
    np.testing.assert_allclose(got, _modified_ref(mod, child, pts), rtol=1e-5, atol=1e-5)
    assert cpu.call("map", np.array([-0.9, -0.3, 0.0])) < 0.0  # the box's reflection
    assert cpu.call("map", np.array([0.0, -0.9, 0.0])) > 0.1  # the ball on the dropped side
