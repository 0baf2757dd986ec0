# SPDX-License-Identifier: GPL-3.0-or-later
"""The tracer's step methods (glsl/sphere_trace.glsl), run as generated on the
CPU in float64: none passes the first root of the float64 reference, the
accelerated ones take fewer steps where rays graze, and a ray that runs out
of steps near a surface ends on its best candidate instead of a hole."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

import glsl_cpu
import reference as ref
from addon.core import codegen, ir
from test_generated_code import QUICK, _node, _to_ref, _uniforms

# threshold 0.25 px, a pixel of 0.004 at every depth: a hit tolerance of 1e-3
_FRAME = {"trace": np.array([256.0, 0.25, 100.0, 1.0]), "pixel": np.array([0.004, 0.0, 0.0, 0.0]),
          "world_to_cam": glsl_cpu.Mat(np.eye(4)), "viewport": np.array([64.0, 64.0, 0.0, 0.0])}
TOL = 1e-3


def _tracer(tree: ir.SceneTree, method: str, variant: str = "uniform", **frame) -> glsl_cpu.Program:
    p = codegen.generate(tree, entry="trace", step_method=method, values=variant)
    assert p.step_method == method
    return glsl_cpu.Program(p.typedef_source + p.fragment_source,
                            uniforms={**_uniforms(p), "frame": {**_FRAME, **frame}})


def _floor() -> ir.SceneTree:
    return ir.SceneTree([ir.Primitive("floor", "PLANE", np.eye(4))])


@pytest.mark.parametrize("method", codegen.STEP_METHODS)
def test_a_grazing_ray_ends_its_refinement_within_the_tolerance(method):
    """A ray passing a stretched cylinder 2.2e-4 from its side (within the
    hit tolerance, 1e-3): the hit stays within the tolerance of the surface.
    The accelerated refinement once stepped on past the closest approach
    and reported a hit 2.9e-3 off (found by the test below)."""
    m = np.array([[-0.97984988, 0.01743041, 0.4077088, -2.0], [0.0, -1.53022903, 0.04777837, 0.91601562],
                  [0.32151324, 0.05312124, 1.24254109, -0.3125], [0.0, 0.0, 0.0, 1.0]])
    p = ir.Primitive("p0", "CYLINDER", m, radius=0.23828125, height=1.6171875)
    node = _to_ref(p)
    rng = np.random.default_rng(12194515)  # the ray the test below drew
    d = rng.normal(size=(8, 3))
    o = -6.0 * d / np.linalg.norm(d, axis=1)[:, None] + rng.uniform(-1, 1, size=(8, 3))
    d = -o + rng.uniform(-1.5, 1.5, size=(8, 3))
    o, v = o[5], d[5] / np.linalg.norm(d[5])
    ts = np.linspace(5.8, 6.0, 20001)
    assert 1e-4 < ref.scene_eval(node, o + ts[:, None] * v)[0].min() < 3e-4  # the pass: a grazing miss
    r = _tracer(ir.SceneTree([p]), method).call("sphereTrace", o, v, True)
    assert r.hit and 0.0 <= float(ref.scene_eval(node, (o + r.t * v)[None])[0][0]) < TOL, (r.t, r.steps)


@pytest.mark.parametrize("method,variant", [(m, "uniform") for m in codegen.STEP_METHODS]
                         + [(codegen.DEFAULT_STEP_METHOD, "data")])
@settings(max_examples=6 if QUICK else 15, deadline=None, derandomize=True)
@given(roots=st.lists(_node(), min_size=1, max_size=3), seed=st.integers(0, 2**31))
def test_no_method_passes_the_first_root(method, variant, roots, seed):
    """Whatever the tree, a hit lies in front of the reference's first root
    and outside every solid, and a ray the reference hits is not lost; with
    the generated map() and with the data-driven evaluator."""
    tree = ir.SceneTree(roots)
    cpu = _tracer(tree, method, variant)
    node = ref.Op("UNION", [_to_ref(r) for r in roots])
    rng = np.random.default_rng(seed)
    n = 4 if QUICK else 8
    dirs = rng.normal(size=(n, 3))
    origins = -6.0 * dirs / np.linalg.norm(dirs, axis=1)[:, None] + rng.uniform(-1, 1, size=(n, 3))
    dirs = -origins + rng.uniform(-1.5, 1.5, size=(n, 3))
    dirs /= np.linalg.norm(dirs, axis=1)[:, None]
    outside = ref.scene_eval(node, origins)[0] > 0.0
    origins, dirs = origins[outside], dirs[outside]
    hit, t_ref, _, _ = ref.trace(node, origins, dirs, 100.0, scale=6.0)
    for o, v, h, t in zip(origins, dirs, hit, t_ref):
        r = cpu.call("sphereTrace", o, v, True)
        if r.hit and not h:
            # a hit the reference lacks only where the ray grazes within the
            # tolerance (seen: a torus passed at 5.8e-4, hit at 5.9e-4)
            assert -1e-6 <= float(ref.scene_eval(node, (o + r.t * v)[None])[0][0]) < TOL, (method, r.t)
        elif r.hit:
            assert r.t <= t + 1e-6 * (1 + t), (method, r.t, t)
            assert ref.scene_eval(node, (o + r.t * v)[None])[0][0] >= -1e-6  # values travel as float32
            if r.steps >= _FRAME["trace"][0]:
                # out of steps: the candidate rule's own promise, within 8
                # tolerances of a surface (seen: 0.26 in front of a capsule
                # met at 3 degrees, its refinement held to the budget's grace)
                assert float(ref.scene_eval(node, (o + r.t * v)[None])[0][0]) < 8 * TOL, (method, r.t, t)
                continue
            # in front of the root by at most a few tolerances along the ray: the
            # refinement and its extrapolation each move at most one (worst
            # seen 2.8 at a grazing angle)
            assert t - r.t <= 4 * TOL / max(abs(float(np.dot(v, _grad(node, o + t * v)))), 1e-3) + 1e-6
        else:
            # a lost hit only where the ray grazes within the tolerance
            assert not h or float(ref.scene_eval(node, (o + t * v)[None])[0][0]) < TOL


def _grad(node, p, h=1e-6):
    e = np.eye(3) * h
    g = np.array([ref.scene_eval(node, np.array([p + e[i], p - e[i]]))[0] for i in range(3)])
    g = (g[:, 0] - g[:, 1]) / (2 * h)
    return g / max(np.linalg.norm(g), 1e-300)


# evaluations (refinement included) to reach a floor 1 unit below, by slope
_GRAZING_STEPS = {0.3: {"SPHERE": 31, "RELAXED": 32, "ACCELERATED": 24},
                  0.05: {"SPHERE": 155, "RELAXED": 101, "ACCELERATED": 91}}


@pytest.mark.parametrize("slope", sorted(_GRAZING_STEPS))
def test_accelerated_methods_take_fewer_steps_on_a_grazing_floor(slope):
    """Towards a floor at a shallow angle every method lands on the exact root
    (1 / slope, within 1e-5 of the distance, which it stops short by) and
    the accelerated step gets there in fewer evaluations
    (measured counts in _GRAZING_STEPS, the grazing march and its solve
    included; bars 10 % above them). RELAXED pays one refused step at the
    steeper angle."""
    v = np.array([np.sqrt(1 - slope ** 2), 0.0, -slope])
    o = np.array([0.0, 0.0, 1.0])
    for method, measured in _GRAZING_STEPS[slope].items():
        r = _tracer(_floor(), method).call("sphereTrace", o, v, True)
        # (it stops 1e-5 of the distance short: the GPU's field is float32's)
        assert r.hit and 0.0 <= 1.0 / slope - r.t <= 1.5e-5 / slope, (method, r.t)
        assert r.steps <= 1.1 * measured, (method, r.steps)
        if method == "SPHERE":
            assert abs(r.steps - measured) <= 1  # Hart's steps on a plane are a fixed sequence


@pytest.mark.parametrize("method", codegen.STEP_METHODS)
def test_the_longer_step_falls_back_in_front_of_a_wall(method):
    """A wall right behind a thin gap: a relaxed step that would jump it is
    refused (the spheres of its ends do not overlap) and the ray stops at the
    wall's face, not behind it."""
    m = np.eye(4)
    m[:3, 3] = (0.0, 0.0, 3.0)
    wall = ir.Primitive("wall", "BOX", m, size=(5.0, 5.0, 0.01))
    s = np.eye(4)
    s[:3, 3] = (0.0, 0.9, 1.5)
    ball = ir.Primitive("ball", "SPHERE", s, radius=0.8)  # shortens the steps before the wall
    r = _tracer(ir.SceneTree([wall, ball]), method).call("sphereTrace", np.zeros(3), np.array([0.0, 0.0, 1.0]), True)
    assert r.hit and 2.99 - TOL <= r.t <= 2.99 + 1e-6, (method, r.t)  # the face, as float32


@pytest.mark.parametrize("method", codegen.STEP_METHODS)
def test_the_depth_extrapolation_never_jumps_a_thin_wall(method):
    """A ray runs half a tolerance above a floor, sinking by 1e-4 per unit,
    towards a 2e-3 thick wall 8 tolerances ahead of where it hits: the
    grazing march towards the floor's root (5 units on) must not carry the
    hit through the wall (its steps are at most 1.5 tolerances)."""
    v = np.array([np.sqrt(1 - 1e-8), 0.0, -1e-4])
    o = np.array([0.0, 0.0, 0.5 * TOL])
    m = np.eye(4)
    m[:3, 3] = (9.0 * TOL, 0.0, 0.5)
    wall = ir.Primitive("wall", "BOX", m, size=(1e-3, 1.0, 0.5))
    r = _tracer(ir.SceneTree([_floor().roots[0], wall]), method).call("sphereTrace", o, v, True)
    assert r.hit and r.t <= 8.0 * TOL + 1e-9, (method, r.t)


def test_out_of_steps_ends_on_the_best_candidate():
    """With a budget too small to converge, a ray grazing the floor ends on a
    point within CANDIDATE_PIXELS (8) hit tolerances of it, in front of the
    root; a ray that leaves the floor, or one still far from it, stays a
    miss, and so does one that only passed close to a ball on its way."""
    v = np.array([np.sqrt(1 - 0.02 ** 2), 0.0, -0.02])
    o = np.array([0.0, 0.0, 0.005])
    for method in codegen.STEP_METHODS:
        cpu = _tracer(_floor(), method, trace=np.array([12.0, 0.25, 100.0, 1.0]))
        r = cpu.call("sphereTrace", o, v, True)
        assert r.hit and r.t <= 0.25, (method, r.t)
        assert 0.0 <= o[2] + r.t * v[2] <= 8 * TOL  # within CANDIDATE_PIXELS of the floor
        assert not cpu.call("sphereTrace", o, np.array([v[0], 0.0, 0.02]), True).hit
        far = _tracer(_floor(), method, trace=np.array([3.0, 0.25, 100.0, 1.0]))
        assert not far.call("sphereTrace", o * 10, v, True).hit  # 3 steps leave it 47 tolerances up
        m = np.eye(4)
        m[:3, 3] = (0.5, 0.0, -0.503)
        ball = ir.Primitive("ball", "SPHERE", m, radius=0.5)  # the ray passes 3 tolerances above it
        # budgets that run out just after the closest pass (at t = 0.5), far from max distance
        budget = {"SPHERE": 40.0, "RELAXED": 40.0, "ACCELERATED": 32.0}[method]
        r = _tracer(ir.SceneTree([ball]), method, trace=np.array([budget, 0.25, 1e9, 1.0])).call(
            "sphereTrace", np.array([0.0, 0.0, 0.0]), np.array([1.0, 0.0, 0.0]), False)
        assert not r.hit and 0.5 < r.t < 1e3, (method, r.t)


def test_algebraic_scenes_trace_with_sphere_steps():
    """An algebraic node's along-ray step only bounds forwards: its programs
    use SPHERE, whatever was asked."""
    from addon.core.polynomial import parse
    alg = ir.Algebraic("a", np.eye(4), parse("x^2 + y^2 + z^2 - 1"))
    for method in codegen.STEP_METHODS:
        p = codegen.generate(ir.SceneTree([alg]), step_method=method)
        assert p.step_method == "SPHERE" and "#define SDF_STEP_METHOD 0" in p.fragment_source
    p = codegen.generate(_floor(), step_method="RELAXED")
    assert "#define SDF_STEP_METHOD 1" in p.fragment_source
    assert codegen.generate(_floor(), entry="probe").step_method == ""
    with pytest.raises(ValueError, match="unknown step method 'BOGUS'"):
        codegen.generate(_floor(), step_method="BOGUS")


@pytest.mark.parametrize("method", codegen.STEP_METHODS)
def test_only_depth_rays_pay_for_the_refinement(method):
    """The jittered samples (refine false) stop at the hit decision: within
    the hit tolerance of the floor, in front of the refined hit, in fewer
    evaluations; the pixel-centre ray refines to a hundredth of it, or to
    1e-5 of the distance along the ray, where it stops short."""
    v = np.array([np.sqrt(1 - 0.3 ** 2), 0.0, -0.3])
    o = np.array([0.0, 0.0, 1.0])
    cpu = _tracer(_floor(), method)
    fine, rough = cpu.call("sphereTrace", o, v, True), cpu.call("sphereTrace", o, v, False)
    assert fine.hit and rough.hit and rough.steps < fine.steps
    assert 0.0 <= o[2] + rough.t * v[2] <= TOL and rough.t <= fine.t
    assert o[2] + fine.t * v[2] <= max(0.01 * TOL, 1.5e-5 * fine.t * 0.3) + 1e-9


def _shared_tracer(tree: ir.SceneTree, method: str, variant: str = "uniform") -> glsl_cpu.Program:
    p = codegen.generate(tree, entry="trace", step_method=method, values=variant, shared_start=True)
    assert "#define SDF_SHARED_START 1" in p.fragment_source
    return glsl_cpu.Program(p.typedef_source + p.fragment_source, uniforms={**_uniforms(p), "frame": _FRAME})


def _near_rays(rng, o, v, spread, n):
    """Rays that stray from (o, v) by the most the spread allows: origins
    spread[0] away, directions turned so that |v' - v| = spread[1]."""
    u = rng.normal(size=(n, 3))
    origins = o + spread[0] * u / np.linalg.norm(u, axis=1)[:, None]
    w = rng.normal(size=(n, 3))
    w -= (w @ v)[:, None] * v
    w /= np.linalg.norm(w, axis=1)[:, None]
    theta = 2.0 * np.arcsin(min(spread[1], 2.0) / 2.0)
    return origins, np.cos(theta) * v + np.sin(theta) * w


@pytest.mark.parametrize("method,variant", [(m, "uniform") for m in codegen.STEP_METHODS]
                         + [(codegen.DEFAULT_STEP_METHOD, "data")])
@settings(max_examples=5 if QUICK else 12, deadline=None, derandomize=True)
@given(roots=st.lists(_node(), min_size=1, max_size=3), seed=st.integers(0, 2**31),
       spread=st.tuples(st.sampled_from((0.0, 0.01, 0.05)), st.sampled_from((0.0, 0.004, 0.03))))
def test_the_shared_start_is_clear_for_every_ray_of_the_spread(method, variant, roots, seed, spread):
    """The pixel-centre ray's clear_t: every ray within the spread (origin
    spread.x away, direction spread.y) has no root of the float64 reference
    before it, and a sample started there with plain steps hits where it
    would from the camera, in front of its own first root."""
    tree = ir.SceneTree(roots)
    cpu = _shared_tracer(tree, method, variant)
    node = ref.Op("UNION", [_to_ref(r) for r in roots])
    rng = np.random.default_rng(seed)
    for _ in range(3 if QUICK else 5):
        d = rng.normal(size=3)
        o = -6.0 * d / np.linalg.norm(d) + rng.uniform(-1, 1, size=3)
        v = -o + rng.uniform(-1.5, 1.5, size=3)
        v /= np.linalg.norm(v)
        centre = cpu.call("sphereTraceFrom", o, v, True, True, 0.0, np.array(spread))
        if ref.scene_eval(node, o[None])[0][0] <= spreadReach(spread, o, 0.0, rounding=False):
            assert centre.clear_t == 0.0  # no ball around the start holds the others
            continue
        origins, dirs = _near_rays(rng, o, v, spread, 6)
        hit, t_ref, _, normal = ref.trace(node, origins, dirs, 100.0, scale=6.0)
        for o2, v2, h, t, n in zip(origins, dirs, hit, t_ref, normal):
            assert not h or t >= centre.clear_t - 1e-9 * (1 + t), (centre.clear_t, t)
            r = cpu.call("sphereTraceFrom", o2, v2, False, False, centre.clear_t, np.array([-1.0, -1.0]))
            if r.hit:
                assert centre.clear_t <= r.t <= t + 1e-6 * (1 + t), (r.t, t, centre.clear_t)
                # a ray that grazes a surface hits within the tolerances (up
                # to CANDIDATE_PIXELS of them where it runs out of steps)
                assert h or ref.scene_eval(node, (o2 + r.t * v2)[None])[0][0] < 8 * TOL
            else:
                # started at clear_t, a sample misses only where the reference misses too, or grazes the
                # surface it hits (within 5 degrees of tangent, where a tracer's steps stall)
                assert not h or abs(float(np.dot(n, v2))) < np.sin(np.radians(5.0)), (t, float(np.dot(n, v2)))


def spreadReach(spread, o, t, rounding=True):
    """How far the rays of a spread lie from its centre ray at parameter t,
    from the spread's definition (_near_rays: origins within spread.x of the
    centre's, directions a chord of spread.y from its direction, so the
    points part by at most spread.x + spread.y t), plus, with ``rounding``,
    float32's rounding of points |o| + t from the origin (a few ulps: 1e-5
    of it)."""
    return spread[0] + spread[1] * t + (1e-5 * (np.linalg.norm(o) + t) if rounding else 0.0)


def test_the_shared_start_lands_next_to_a_surface_seen_head_on():
    """Towards a floor 1 unit below at a steep angle the clear part ends
    within a few reaches of the hit (reach: the spread at the hit), and with
    no spread it ends at the hit's last step: samples start near the surface,
    not at the camera. Off (spread.x < 0) it stays at 0."""
    v = np.array([0.6, 0.0, -0.8])
    o = np.array([0.0, 0.0, 1.0])
    cpu = _shared_tracer(_floor(), "SPHERE")
    t_hit = 1.0 / 0.8
    for spread in ((0.0, 0.0), (0.002, 0.004)):
        r = cpu.call("sphereTraceFrom", o, v, True, True, 0.0, np.array(spread))
        reach = spread[0] + spread[1] * t_hit
        assert r.hit and t_hit - (8.0 * reach + 4 * TOL) / 0.8 <= r.clear_t <= t_hit, (spread, r.clear_t)
    assert cpu.call("sphereTraceFrom", o, v, True, True, 0.0, np.array([-1.0, 0.0])).clear_t == 0.0
    p = codegen.generate(_floor(), shared_start=True)
    assert "#define SDF_SHARED_START 1" in p.fragment_source
    from addon.core.polynomial import parse
    alg = ir.Algebraic("a", np.eye(4), parse("x^2 + y^2 + z^2 - 1"))  # directional steps: no shared start
    assert "#define SDF_SHARED_START 0" in codegen.generate(ir.SceneTree([alg]), shared_start=True).fragment_source
    assert "#define SDF_SHARED_START 0" in codegen.generate(_floor()).fragment_source


@pytest.mark.parametrize("method", codegen.STEP_METHODS)
@settings(max_examples=5 if QUICK else 12, deadline=None, derandomize=True)
@given(roots=st.lists(_node(), min_size=1, max_size=3), seed=st.integers(0, 2**31),
       spread=st.sampled_from(((0.01, 0.004), (0.05, 0.03), (0.002, 0.01))))
def test_the_shared_start_ends_only_where_the_field_is_within_the_reach(method, roots, seed, spread):
    """Long steps never end the shared start: where a ray's clear part ends
    before its trace does, it ends where the float64 reference field is
    below three times the spread's reach (a plain step that left the shrunk
    spheres less than the overlap they need, twice the reach, plus the reach
    the last sphere gives up), so the samples that start there are near a
    surface (or a loose bound of one), not wherever a long step fell short."""
    tree = ir.SceneTree(roots)
    cpu = _shared_tracer(tree, method)
    node = ref.Op("UNION", [_to_ref(r) for r in roots])
    rng = np.random.default_rng(seed)
    checked = 0
    for _ in range(4 if QUICK else 8):
        d = rng.normal(size=3)
        o = -6.0 * d / np.linalg.norm(d) + rng.uniform(-1, 1, size=3)
        v = -o + rng.uniform(-1.5, 1.5, size=3)
        v /= np.linalg.norm(v)
        if ref.scene_eval(node, o[None])[0][0] <= 2.0 * spreadReach(spread, o, 0.0):
            continue  # no clear part at all
        r = cpu.call("sphereTraceFrom", o, v, False, True, 0.0, np.array(spread))
        if r.clear_t >= r.t or r.steps >= 255:
            continue  # clear to where the trace ended (its hit, max distance or the step budget)
        f_end = ref.scene_eval(node, (o + r.clear_t * v)[None])[0][0]
        limit = 3.0 * spreadReach(spread, o, r.clear_t + f_end)
        assert f_end < limit + 1e-9 * (1 + r.clear_t), (method, r.clear_t, r.t, f_end, limit)
        checked += 1
    assume(checked > 0)  # an example whose rays all end clear checks nothing; hypothesis fails if most do


@pytest.mark.parametrize("method", ["SPHERE", codegen.DEFAULT_STEP_METHOD])
@settings(max_examples=5 if QUICK else 10, deadline=None, derandomize=True)
@given(roots=st.lists(_node(), min_size=1, max_size=3), seed=st.integers(0, 2**31))
def test_a_pixel_ray_continues_the_blocks_clear_part(method, roots, seed):
    """The block start: a block ray (spread of a block) proves its rays clear
    to clear_t; a pixel ray among them, started there with its own smaller
    spread, proves its pixel's rays clear to its own clear_t, and no ray of
    that pixel has a root of the float64 reference before it."""
    tree = ir.SceneTree(roots)
    cpu = _shared_tracer(tree, method)
    node = ref.Op("UNION", [_to_ref(r) for r in roots])
    rng = np.random.default_rng(seed)
    block, pixel = np.array([0.02, 0.04]), np.array([0.005, 0.01])
    for _ in range(3 if QUICK else 4):
        d = rng.normal(size=3)
        o = -6.0 * d / np.linalg.norm(d) + rng.uniform(-1, 1, size=3)
        v = -o + rng.uniform(-1.5, 1.5, size=3)
        v /= np.linalg.norm(v)
        if ref.scene_eval(node, o[None])[0][0] <= 0.1:
            continue  # the block's start inside a solid: covered by the test above
        b = cpu.call("sphereTraceFrom", o, v, False, True, 0.0, block)
        # a pixel ray within the block: offsets that leave room for the pixel's own spread
        (po,), (pv,) = _near_rays(rng, o, v, block - pixel, 1)
        p = cpu.call("sphereTraceFrom", po, pv, True, True, b.clear_t, pixel)
        assert p.clear_t >= b.clear_t
        origins, dirs = _near_rays(rng, po, pv, pixel, 6)
        hit, t_ref, _, _ = ref.trace(node, origins, dirs, 100.0, scale=6.0)
        for h, t in zip(hit, t_ref):
            assert not h or t >= p.clear_t - 1e-9 * (1 + t), (b.clear_t, p.clear_t, t)
