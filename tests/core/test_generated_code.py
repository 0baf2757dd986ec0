# SPDX-License-Identifier: GPL-3.0-or-later
"""The generated GLSL, run on the CPU in float64 (glsl_cpu.py), against the
independent references: map() of random trees against reference.py, the
algebraic kernels against numpy polynomial arithmetic, the ray coefficients
and values of every catalogue surface against algebraic_reference.py, the
EXACT step against the oracle's first root, and the packed FrameData against
an independent camera model. No Blender, no GPU: this is what ``./sdf
mutate core`` drives."""
from __future__ import annotations

import itertools
import math
import os
import re
import zlib

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import algebraic_reference as aref
import glsl_cpu
import reference as ref
from addon.core import alg_kernels, codegen, frame, ir, tree_data
from addon.core.polynomial import parse

# Under ./sdf mutate (mutmut sets MUTANT_UNDER_TEST) the expensive checks
# look at fewer rays and points: a mutant usually fails on the first anyway.
QUICK = bool(os.environ.get("MUTANT_UNDER_TEST"))
_settings = settings(max_examples=15 if QUICK else 40, deadline=None, derandomize=True)

_trapezoid = getattr(np, "trapezoid", None) or np.trapz  # numpy 2 renamed trapz (and 2.4 dropped it)


def _scene(program: codegen.Program) -> dict:
    return {"v": [np.array(r, dtype=np.float64) for r in program.uniform_values]}


def _uniforms(program: codegen.Program) -> dict:
    """What the renderer binds: the SceneData buffer, and the data-driven
    program's scene texture."""
    out = {"scene": _scene(program)}
    texels = program.texels_at(np.zeros(3))  # the data-driven tree, or the instance tables
    if texels is not None:
        out["scene_data"] = texels.astype(np.float64)
    return out


def _cpu(program: codegen.Program, **uniforms) -> glsl_cpu.Program:
    return glsl_cpu.Program(program.typedef_source + program.fragment_source,
                            uniforms={**_uniforms(program), **uniforms})


def _cpu_own(program: codegen.Program, **uniforms) -> glsl_cpu.Program:
    """Given only what its variant reads: constant programs get no SceneData
    buffer at all, data-driven ones their texture alone."""
    texels = {"scene_data": _uniforms(program)["scene_data"]} if program.has_texture else {}
    own = {"uniform": _uniforms(program), "constant": texels, "data": texels}[program.variant]
    return glsl_cpu.Program(program.typedef_source + program.fragment_source, uniforms={**own, **uniforms})


# --------------------------------------------------------------- map() of trees
_SHAPES = {
    "SPHERE": lambda d: dict(radius=d(st.floats(0.2, 1.5))),
    "BOX": lambda d: dict(size=tuple(d(st.floats(0.2, 1.2)) for _ in range(3)), rounding=d(st.floats(0.0, 0.2))),
    "TORUS": lambda d: dict(radius=d(st.floats(0.5, 1.2)), minor_radius=d(st.floats(0.05, 0.45))),
    "CYLINDER": lambda d: dict(radius=d(st.floats(0.2, 1.0)), height=d(st.floats(0.2, 2.0))),
    "CAPSULE": lambda d: dict(radius=d(st.floats(0.1, 0.6)), height=d(st.floats(0.2, 2.5))),
    "PLANE": lambda d: dict(),
}
_REF_PARAMS = {"SPHERE": ("radius",), "BOX": ("size", "rounding"), "TORUS": ("radius", "minor_radius"),
               "CYLINDER": ("radius", "height"), "CAPSULE": ("radius", "height"), "PLANE": ()}


@st.composite
def _matrix(draw):
    q, r = np.linalg.qr(np.array([[draw(st.floats(-1, 1)) for _ in range(3)] for _ in range(3)]) + 2 * np.eye(3))
    scale = np.diag([draw(st.floats(0.4, 2.0)) for _ in range(3)])
    m = np.eye(4)
    m[:3, :3] = q @ scale
    m[:3, 3] = [draw(st.floats(-2, 2)) for _ in range(3)]
    return m


@st.composite
def _node(draw, depth=0):
    if depth >= 2 or draw(st.booleans()):
        shape = draw(st.sampled_from(sorted(_SHAPES)))
        return ir.Primitive(f"p{draw(st.integers(0, 10**6))}", shape, draw(_matrix()), **_SHAPES[shape](draw))
    op = draw(st.sampled_from(("UNION", "INTERSECTION", "DIFFERENCE", "META")))
    blend = draw(st.sampled_from((0.0, 0.0, 0.15, 0.6)))
    return ir.Operation("op", op, blend, draw(st.lists(_node(depth + 1), min_size=1, max_size=3)))


def _to_ref(node):
    if isinstance(node, ir.Primitive):
        params = {k: getattr(node, k) for k in _REF_PARAMS[node.shape]}
        return ref.Prim(node.shape, params, node.matrix)
    return ref.Op(node.op, [_to_ref(c) for c in node.children], node.blend)


@_settings
@given(roots=st.lists(_node(), min_size=1, max_size=3), seed=st.integers(0, 2**31), cull=st.booleans())
def test_a_private_copy_of_the_values_changes_no_value(roots, seed, cull):
    """codegen.with_private_values (software renderers): the uniform
    program reads the SceneData block only in the copy main() makes first,
    and map() gives what it gave from the block, bit for bit."""
    program = codegen.generate(ir.SceneTree(roots), entry="probe", values="uniform", cull=cull)
    private = codegen.with_private_values(program)
    body = private.fragment_source.split("void loadSceneValues()", 1)[1].split("\n}\n", 1)[1]
    assert "scene.v[" not in body and "sv[" in body and private.key != program.key
    assert body.count("loadSceneValues();") == 1
    assert codegen.with_private_values(private) is private
    pts = np.random.default_rng(seed).uniform(-3.0, 3.0, size=(8, 3))
    cpu = _cpu(private)
    cpu.call("loadSceneValues")
    plain = _cpu(program)
    got = np.array([cpu.call("map", p) for p in pts])
    np.testing.assert_array_equal(got, [plain.call("map", p) for p in pts])


def test_other_programs_keep_their_reads():
    ball = ir.SceneTree([ir.Primitive("b", "SPHERE", np.eye(4), radius=1.0)])
    for variant in ("constant", "data"):
        p = codegen.generate(ball, entry="probe", values=variant)
        assert codegen.with_private_values(p) is p


@pytest.mark.parametrize("variant", codegen.VALUE_VARIANTS)
@_settings
@given(roots=st.lists(_node(), min_size=1, max_size=3), seed=st.integers(0, 2**31))
def test_map_of_random_trees_matches_the_reference(variant, roots, seed):
    """Whatever the tree, map() computes the reference field: every node, its
    placement, its parameters, every operand of every operation, in order;
    with its values in the uniform buffer or folded into the source."""
    program = codegen.generate(ir.SceneTree(roots), entry="probe", values=variant)
    cpu = _cpu_own(program)
    tree = ref.Op("UNION", [_to_ref(r) for r in roots])
    pts = np.random.default_rng(seed).uniform(-3.0, 3.0, size=(12, 3))
    expected = ref.scene_eval(tree, pts)[0]
    got = np.array([cpu.call("map", p) for p in pts])
    np.testing.assert_allclose(got, expected, rtol=1e-5, atol=1e-5)  # the scene's values travel as float32


def test_map_of_an_empty_scene_is_far():
    cpu = _cpu(codegen.generate(ir.SceneTree([]), entry="probe"))
    assert cpu.call("map", np.zeros(3)) >= 1e9


# ------------------------------------------------------------------ kernels
@pytest.mark.parametrize("n", [2, 5, 13, 17])
def test_polynomial_kernels(n):
    """The unrolled kernels against numpy: products (truncated to the
    degree), combinations, Horner evaluation, derivatives and their term size."""
    cpu = glsl_cpu.Program(f"#define ALG_N {n}\n" + alg_kernels.kernels(n))
    rng = np.random.default_rng(n)
    a, b = rng.normal(size=n), rng.normal(size=n)
    _, r = cpu.call("polyMul", list(a), list(b), [0.0] * n)
    np.testing.assert_allclose(r, np.convolve(a, b)[:n], rtol=1e-12, atol=1e-12)
    _, r = cpu.call("polyCombine", list(a), list(b), -0.5, [0.0] * n)
    np.testing.assert_allclose(r, a - 0.5 * b, rtol=1e-12)
    _, r = cpu.call("polyScale", list(a), 3.0, [0.0] * n)
    np.testing.assert_allclose(r, 3.0 * a)
    assert cpu.call("polyConstant", [9.0] * n, 2.5)[1] == [2.5] + [0.0] * (n - 1)
    assert cpu.call("polyLinear", [9.0] * n, 1.5, -2.0)[1] == [1.5, -2.0] + [0.0] * (n - 2)
    s = 0.7
    assert math.isclose(cpu.call("polyEval", list(a), s), np.polyval(a[::-1], s), rel_tol=1e-12)
    for k in range(min(4, n)):
        d = np.polyder(a[::-1], k) if k else a[::-1]
        v = cpu.call("algDerivative", list(a), k, s)
        assert math.isclose(v[0], np.polyval(d, s), rel_tol=1e-10, abs_tol=1e-12), k
        assert math.isclose(v[1], np.polyval(np.abs(np.polyder(a[::-1], k) if k else a[::-1]), s), rel_tol=1e-10), k


@_settings
@given(coefs=st.lists(st.floats(-3, 3), min_size=3, max_size=9), a=st.floats(-1.0, 1.0), w=st.floats(0.01, 2.0))
def test_interval_sign_never_excludes_a_root(coefs, a, w):
    """The Bernstein exclusion test: a strict sign it reports holds on the
    whole interval (dense sampling never finds the other sign)."""
    n = len(coefs)
    cpu = glsl_cpu.Program(f"#define ALG_N {n}\n" + alg_kernels.kernels(n))
    sign = cpu.call("algIntervalSign", list(coefs), a, w)
    values = np.polyval(np.array(coefs)[::-1], np.linspace(a, a + w, 2001))
    if sign > 0:
        assert values.min() > 0
    elif sign < 0:
        assert values.max() < 0
    elif values.min() > 0.5 * np.abs(values).max() or values.max() < -0.5 * np.abs(values).max():
        # a clearly one-signed, slowly varying stretch is excluded once narrow enough
        assert cpu.call("algIntervalSign", list(coefs), a, w / 64.0) != 0


@_settings
@given(coefs=st.lists(st.floats(-3, 3), min_size=3, max_size=7), r0=st.floats(1e-3, 2.0), iterations=st.integers(1, 6))
def test_lipschitz_step_is_root_free(coefs, r0, iterations):
    """The Lipschitz fixed point's step: whatever the iteration did, g keeps
    the sign of g(0) on [0, step) (eq. 4.3: |g'| <= Lip(r) there)."""
    n = len(coefs)
    if abs(coefs[0]) < 1e-3:
        return  # on a root already
    from addon.core.codegen import read_glsl

    cpu = glsl_cpu.Program(f"#define ALG_N {n}\nint g_inner_steps = 0;\n" + read_glsl("alg_lipschitz.glsl"))
    step = cpu.call("algLipschitzStep", list(coefs), r0, iterations)
    assert step >= 0.0
    values = np.polyval(np.array(coefs)[::-1], np.linspace(0.0, step, 4001, endpoint=False))
    assert np.all(np.sign(values) == np.sign(coefs[0])), (step, values.min(), values.max())


@pytest.mark.parametrize("n", [3, 11, 17])
def test_interval_sign_margin_covers_float32_rounding(n):
    """The exclusion margin is 32 n float32 epsilons of the terms' size (the
    rounding of n-term sums, with room): with a smaller one a polynomial
    whose Bernstein coefficients are all rounding would be excluded."""
    src = alg_kernels.kernels(n)
    (margin,) = re.findall(r"float tol = ([0-9.e+-]+) \* scale;", src)
    assert math.isclose(float(margin), 32 * n * 1.2e-7, rel_tol=1e-6)


def test_interval_sign_sees_each_sign():
    cpu = glsl_cpu.Program("#define ALG_N 3\n" + alg_kernels.kernels(3))
    assert cpu.call("algIntervalSign", [2.0, 0.0, 1.0], -1.0, 2.0) == 1  # x^2 + 2 > 0
    assert cpu.call("algIntervalSign", [-2.0, 0.0, -1.0], -1.0, 2.0) == -1
    assert cpu.call("algIntervalSign", [-0.25, 0.0, 1.0], -1.0, 2.0) == 0  # roots at +-0.5


# --------------------------------------------------------- algebraic surfaces
_ENTRIES = {e["name"]: e for e in aref.HARD_SURFACES + aref.HIGH_DEGREE}


def _algebraic(entry, estimator="EXACT", matrix=None):
    poly = parse(entry["text"], entry["names"])
    node = ir.Algebraic(entry["name"], np.eye(4) if matrix is None else matrix, poly, bound_radius=entry["R"],
                        mode=entry["mode"], estimator=estimator)
    return node, poly


_FRAME = {"trace": np.array([256.0, 0.25, 1000.0, 1.0]), "pixel": np.array([0.004, 0.0, 0.0, 0.0]),
          "world_to_cam": glsl_cpu.Mat(np.eye(4)), "viewport": np.array([64.0, 64.0, 0.0, 0.0])}


@pytest.mark.parametrize("variant", codegen.GENERATED_VARIANTS)
@pytest.mark.parametrize("name", sorted(_ENTRIES))
def test_values_gradients_and_ray_coefficients(name, variant):
    """f and grad f (forward-mode from the formula as typed) and the exact
    coefficients of f along a ray, for every catalogue surface, with the
    coefficients in the uniform buffer or folded into the source."""
    entry = _ENTRIES[name]
    node, poly = _algebraic(entry)
    program = codegen.generate(ir.SceneTree([node]), entry="trace", values=variant)
    cpu = _cpu(program, frame=_FRAME) if variant == "uniform" else glsl_cpu.Program(
        program.typedef_source + program.fragment_source, uniforms={"frame": _FRAME})
    terms = aref.entry_terms(entry)
    rng = np.random.default_rng(zlib.crc32(name.encode()))
    n = poly.working_degree + 1
    for _ in range(2 if QUICK else 4):
        q = rng.uniform(-1.0, 1.0, 3) * entry["R"] * 0.6
        v = rng.normal(size=3)
        fg = cpu.call("alg0FG", q)
        # the polynomial's constants travel as float32
        scale = aref.poly_eval([(abs(c), i, j, k) for c, i, j, k in terms], np.abs(q)[None])[0] + 1.0
        assert abs(fg[0] - aref.poly_eval(terms, q[None])[0]) <= 2e-6 * scale
        np.testing.assert_allclose(fg[1:], aref.poly_grad(terms, q[None])[0], rtol=0, atol=2e-5 * scale)
        _, c = cpu.call("alg0Ray", q, v, [0.0] * n)
        expected = aref.ray_coefficients(terms, q[None], v[None])[0]
        expected = np.pad(expected, (0, n - len(expected)))
        big = aref.ray_coefficients([(abs(c_), i, j, k) for c_, i, j, k in terms], np.abs(q)[None], np.abs(v)[None])[0]
        np.testing.assert_allclose(c, expected, rtol=0, atol=2e-6 * (1 + np.abs(big).max()))


@pytest.mark.parametrize("name", ["kummer_paper", "heart", "torus", "needle", "barth_decic", "shell12", "near_spheres"])
def test_exact_step_is_safe_and_lands_on_the_first_root(name):
    """The EXACT step, run as written (root isolation, refinement, margins),
    never passes the oracle's first root along the ray, and at the surface
    it is the root itself; with no root in the ball, the ray never meets it."""
    entry = _ENTRIES[name]
    node, _ = _algebraic(entry, matrix=np.diag([1.0, 1.0, 1.0, 1.0]))
    cpu = _cpu(codegen.generate(ir.SceneTree([node]), entry="trace"), frame=_FRAME)
    terms = aref.entry_terms(entry)
    R = entry["R"]
    rng = np.random.default_rng(zlib.crc32(name.encode()) + 1)
    eps = 0.25 * 0.004  # the hit tolerance of _FRAME
    for _ in range(4 if QUICK else 10):
        d, o = rng.normal(size=3), rng.normal(size=3)
        d /= np.linalg.norm(d)
        o *= R * rng.uniform(0.0, 0.9) / np.linalg.norm(o)  # inside the ball
        hit, t = aref.first_root(terms, o[None], d[None], R, entry["mode"])
        step = cpu.call("alg0Step", o, d)
        if not hit[0]:
            # no root: never met again, unless just ahead the ray passes the
            # zero set closer than float32 can resolve: the search reads that
            # near miss as a touch and stops (measured: within 5.4 eps of the
            # zero set, 0.04 ahead, in one of the decic's rays)
            ahead = o + (step + np.linspace(0.0, 0.05 * R, 501))[:, None] * d
            gap = np.abs(aref.poly_eval(terms, ahead)) / np.linalg.norm(aref.poly_grad(terms, ahead), axis=1)
            assert step >= 1e9 or gap.min() <= 8 * eps, (o, d, step)
            continue
        root = t[0]
        if entry["mode"] == "SOLID" and aref.poly_eval(terms, o[None])[0] < 0:
            assert step <= 0.0  # inside the solid
            continue
        assert step <= root + 1e-9, f"stepped past the first root: {step} > {root}"
        # stepping on as the tracer does reaches the root (a step may stop
        # short when the root search runs out of iterations: that is safe)
        march = 0.0
        for _ in range(32):
            s = cpu.call("alg0Step", o + march * d, d)
            if s < eps:
                break
            march += s
        assert root - eps - 1e-6 <= march <= root + 1e-9, (march, root)
        if root > 2 * eps:  # from just short of the surface, the step is the rest of the way
            near = o + (root - 0.5 * eps) * d
            assert abs(cpu.call("alg0Step", near, d) - 0.5 * eps) <= 1e-6


_PLACED = np.array([[1.2, 0.3, 0.0, 0.4], [-0.2, 0.8, 0.1, -0.3], [0.1, 0.0, 1.3, 0.2], [0.0, 0.0, 0.0, 1.0]])


@pytest.mark.parametrize("estimator", ["EXACT", "LIPSCHITZ"])
@pytest.mark.parametrize("name", ["kummer_paper", "torus", "barth_sextic", "shell12"])
def test_safe_estimators_never_pass_the_first_root(estimator, name):
    """The safe estimators' steps, for an object under shear and non-uniform
    scale, never pass the first root along the world ray (the oracle works
    in the object's frame: o' = M^-1 o, d' = M^-1 d keeps t the world distance)."""
    entry = _ENTRIES[name]
    node, _ = _algebraic(entry, estimator, matrix=_PLACED)
    cpu = _cpu(codegen.generate(ir.SceneTree([node]), entry="trace"), frame=_FRAME)
    terms = aref.entry_terms(entry)
    inv = np.linalg.inv(_PLACED)
    rng = np.random.default_rng(zlib.crc32((estimator + name).encode()))
    checked = 0
    for _ in range(24 if QUICK else 40):
        o = _PLACED[:3, 3] + rng.normal(size=3) * entry["R"] * 1.2
        d = _PLACED[:3, 3] + rng.uniform(-0.5, 0.5, 3) * entry["R"] - o  # towards the object
        d /= np.linalg.norm(d)
        ol, dl = inv[:3, :3] @ o + inv[:3, 3], inv[:3, :3] @ d
        if entry["mode"] == "SOLID" and aref.poly_eval(terms, ol[None])[0] < 0 and np.linalg.norm(ol) < entry["R"]:
            continue  # inside the solid: the step is the way out, negative
        hit, t = aref.first_root(terms, ol[None], dl[None], entry["R"], entry["mode"])
        step = cpu.call("alg0Step", o, d)
        if hit[0]:
            checked += 1
            assert step <= t[0] + 1e-9, f"{estimator} stepped past the first root: {step} > {t[0]}"
    assert checked >= (3 if QUICK else 10)


def test_exact_step_keeps_two_close_roots_apart():
    """The Barth decic case that tunnelled: a ray through a fold whose two
    simple roots are 0.026 apart, so the bottom of the dip between them lies
    within one hit tolerance of the first. The step from the first root must
    be 0, not the way to the bottom of the dip."""
    entry = _ENTRIES["barth_decic"]
    node, _ = _algebraic(entry)
    frame_ = dict(_FRAME, pixel=np.array([0.067, 0.0, 0.0, 0.0]))  # eps 0.0167, as in the defect's view
    cpu = _cpu(codegen.generate(ir.SceneTree([node]), entry="trace"), frame=frame_)
    terms = aref.entry_terms(entry)
    o, d = (a[25, 26] for a in aref.pixel_rays(aref.views(1.5)["axis_x"]))  # the pixel that tunnelled
    hit, t = aref.first_root(terms, o[None], d[None], entry["R"], "SURFACE")
    c = aref.ray_coefficients(terms, (o + t[0] * d)[None], d[None])[0]
    second = min(r.real for r in np.roots(c[::-1]) if abs(r.imag) < 1e-9 and r.real > 1e-9)
    assert hit[0] and second < 2 * 0.0167, "the fixture should have two roots within two hit tolerances"
    on_root = o + t[0] * d
    assert abs(cpu.call("alg0Step", on_root, d)) <= 1e-6
    before = o + (t[0] - 0.004) * d
    assert abs(cpu.call("alg0Step", before, d) - 0.004) <= 1e-6


@pytest.mark.parametrize("mode", ["SURFACE", "SOLID"])
def test_field_is_the_documented_one(mode):
    """map() of an algebraic node: the distance to the bound sphere outside
    it, f / |grad f| inside (SOLID: the larger of the two), times sigma."""
    entry = dict(_ENTRIES["torus"], mode=mode)
    m = np.diag([1.5, 1.5, 1.5, 1.0])
    m[:3, 3] = (0.3, -0.2, 0.1)
    node, _ = _algebraic(entry, matrix=m)
    cpu = _cpu(codegen.generate(ir.SceneTree([node]), entry="probe"))
    implicit = ref.Implicit(aref.entry_terms(entry), entry["R"], mode, m)
    pts = np.random.default_rng(5).uniform(-4, 4, size=(40, 3))
    np.testing.assert_allclose([cpu.call("map", p) for p in pts], implicit.field(pts), rtol=1e-5, atol=1e-5)


def test_taylor_coefficients_are_the_ray_coefficients():
    """Algorithm 1 of the paper computes the Taylor coefficients of f along
    the ray: off the coordinate planes they are the exact ray coefficients."""
    entry = _ENTRIES["kummer_paper"]
    node, poly = _algebraic(entry, "TAYLOR")
    cpu = _cpu(codegen.generate(ir.SceneTree([node]), entry="trace"), frame=_FRAME)
    terms = aref.entry_terms(entry)
    n = poly.working_degree + 1
    for q, v in (((0.3, -0.4, 0.7), (0.2, 0.9, -0.3)), ((-1.1, 0.5, 0.25), (-0.6, -0.1, 0.8))):
        _, P = cpu.call("alg0Taylor", np.array(q), np.array(v), [0.0] * n)
        expected = aref.ray_coefficients(terms, np.array([q]), np.array([v]))[0]
        np.testing.assert_allclose(P[:len(expected)], expected, rtol=1e-9, atol=1e-9)


# --------------------------------------------------------------- frame data
def _frame_struct(buffer: np.ndarray, typedef: str) -> dict:
    """The FrameData buffer read by the layout the GLSL struct declares."""
    members = glsl_cpu.Program(typedef).structs["FrameData"].members
    out, pos = {}, 0
    for typ, name, dims in members:
        count = int(dims[1]) if dims else 0  # an array member's length (a literal: ("num", "8"))
        size = (16 if typ == "mat4" else 4) * (count or 1)
        chunk = np.asarray(buffer[pos:pos + size], dtype=np.float64)
        out[name] = glsl_cpu.Mat(chunk.reshape(4, 4).T) if typ == "mat4" else \
            chunk.reshape(count, 4) if count else chunk
        pos += size
    assert pos == len(buffer), "the buffer and the struct disagree in size"
    return out


@pytest.mark.parametrize("ortho", [False, True])
def test_packed_frame_gives_the_camera_rays(ortho):
    """pack_frame() laid out as frame_data.glsl declares it drives
    cameraRay() to the rays of an independent camera model, camera-relative
    (offsets from the camera's position, core/rebase.py), and the footprint
    is the size of a pixel at the hit depth."""
    w, h = 40, 30
    c2w = np.eye(4)
    c2w[:3, :3] = ref._unit(np.array([[0.8, 0.0, 0.6], [0.0, 1.0, 0.0], [-0.6, 0.0, 0.8]]), (1, 0, 0)).T
    c2w[:3, 3] = (1.0, -2.0, 3.0)
    if ortho:
        proj = np.array([[2 / 4.0, 0, 0, 0], [0, 2 / 3.0, 0, 0], [0, 0, -2 / 99.9, -100.1 / 99.9], [0, 0, 0, 1]])
    else:
        f = 1.0 / math.tan(0.4)
        proj = np.array([[f * h / w, 0, 0, 0], [0, f, 0, 0], [0, 0, -100.1 / 99.9, -2 * 0.1 * 100 / 99.9], [0, 0, -1, 0]])
    view = frame.View(c2w, proj, w, h)
    data = frame.pack_frame(view, frame.TraceSettings(), frame.Lighting(), (0, 0), 1, 0)
    program = codegen.generate(ir.SceneTree([ir.Primitive("s", "SPHERE", np.eye(4))]), entry="trace")
    cpu = _cpu(program, frame=_frame_struct(data, program.typedef_source))
    for px, py in ((0.5, 0.5), (39.5, 0.5), (12.25, 20.75)):
        _, ro, rd = cpu.call("cameraRay", np.array([px, py]), np.zeros(3), np.zeros(3))
        # independent: unproject the pixel's NDC through the inverse view-projection
        ndc = np.array([2 * px / w - 1, 2 * py / h - 1])
        inv = c2w @ np.linalg.inv(proj)
        a, b = inv @ np.array([*ndc, -1.0, 1.0]), inv @ np.array([*ndc, 1.0, 1.0])
        a, b = a[:3] / a[3] - c2w[:3, 3], b[:3] / b[3] - c2w[:3, 3]
        np.testing.assert_allclose(ro, a, atol=1e-5)  # the frame travels as float32
        np.testing.assert_allclose(rd, (b - a) / np.linalg.norm(b - a), atol=1e-6)
        depth = 5.0
        p = ro + rd * 7.0
        assert math.isclose(cpu.call("cameraDepth", p), -(np.linalg.inv(c2w) @ np.append(p + c2w[:3, 3], 1.0))[2],
                            rel_tol=1e-6)
        # a pixel's world size at a depth: the distance between neighbouring pixels' rays there
        _, ro2, rd2 = cpu.call("cameraRay", np.array([px + 1.0, py]), np.zeros(3), np.zeros(3))
        at = lambda o_, d_: o_ + d_ * (depth - cpu.call("cameraDepth", o_)) / (-(np.linalg.inv(c2w)[:3, :3] @ d_)[2])
        size = np.linalg.norm(at(ro2, rd2) - at(ro, rd))
        assert math.isclose(cpu.call("pixelFootprint", depth), size, rel_tol=2e-2)
    sun = _frame_struct(data, program.typedef_source)["lamp_pos"][0, :3]
    assert math.isclose(np.linalg.norm(sun), 1.0, rel_tol=1e-6)


def test_a_folded_frame_traces_as_the_buffer_does():
    """A bake's program with its FrameData folded in reads from the buffer
    only what draws change (tile origin, samples, sample base), and traces
    the same rays to the same hits as the program that reads it all; values
    it was not folded for are still the buffer's (here: a different tile)."""
    w, h = 40, 30
    c2w = np.eye(4)
    c2w[:3, 3] = (0.3, -6.0, 0.5)
    c2w[:3, :3] = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])  # columns: right, up, back
    f = 1.0 / math.tan(0.4)
    proj = np.array([[f * h / w, 0, 0, 0], [0, f, 0, 0], [0, 0, -100.1 / 99.9, -2 * 0.1 * 100 / 99.9], [0, 0, -1, 0]])
    view = frame.View(c2w, proj, w, h)
    trace, light = frame.TraceSettings(max_steps=90, hit_threshold=0.3), frame.Lighting(
        lamps=(frame.Sun((0.45, -0.35, 0.82), (1.0, 0.5, 0.25), 0.1),))
    tree = ir.SceneTree([ir.Primitive("s", "SPHERE", np.eye(4)), ir.Primitive("b", "BOX", _moved(1.2, 0.0, 0.3))])
    plain = codegen.generate(tree, values="constant")
    folded = codegen.generate(tree, values="constant", frame=frame.pack_frame(view, trace, light))
    assert folded.key != plain.key and plain.frame is None and folded.frame is not None
    reads = set(re.findall(r"\bframe\.(\w+)(?:\.([xyzw]+))?", folded.fragment_source.split("void main()")[1]))
    assert reads == {("viewport", "zw"), ("trace", "w"), ("pixel", "z"), ("options", "y"), ("options", "z"),
                     ("options", "w")}, reads
    assert "frame.cam_to_world" in plain.fragment_source and "frame.cam_to_world" not in folded.fragment_source
    data = frame.pack_frame(view, trace, light, (8, 4), 3, 0)  # another tile: per-draw values differ
    fs = _frame_struct(data, plain.typedef_source)
    a, b = _cpu(plain, frame=fs), _cpu(folded, frame=fs)
    hits = 0
    for px in ((20.5, 15.5), (3.25, 27.5), (31.0, 9.75)):
        _, ro, rd = a.call("cameraRay", np.array(px), np.zeros(3), np.zeros(3))
        _, ro2, rd2 = b.call("cameraRay", np.array(px), np.zeros(3), np.zeros(3))
        np.testing.assert_array_equal(ro, ro2)
        np.testing.assert_array_equal(rd, rd2)
        ra, rb = a.call("sphereTrace", ro, rd, True), b.call("sphereTrace", ro, rd, True)
        assert (ra.hit, ra.t, ra.steps) == (rb.hit, rb.t, rb.steps)
        hits += ra.hit
        np.testing.assert_array_equal(a.call("shadeSky", rd), b.call("shadeSky", rd))
    assert hits >= 1
    # the shared start reads the same constants
    assert codegen.fold_frame("frame.viewport.zw + frame.viewport.xy", data) == \
        f"frame.viewport.zw + vec2({float(w)!r}, {float(h)!r})"
    with pytest.raises(ValueError, match="FrameData has"):
        codegen.fold_frame("frame.trace.x", data[:-4])


def _moved(x, y, z):
    m = np.eye(4)
    m[:3, 3] = (x, y, z)
    return m


# ------------------------------------------------------------ point estimators
def _ball_chord(o_local, v_local, R):
    """Entry and exit of the local ray o + t v through |q| <= R (t: world distance)."""
    a, b, c = v_local @ v_local, o_local @ v_local, o_local @ o_local - R * R
    disc = b * b - a * c
    if disc < 0:
        return None
    r = math.sqrt(disc)
    return (-b - r) / a, (-b + r) / a


@pytest.mark.parametrize("estimator", ["LINEAR", "QUADRATIC", "TAYLOR", "LIPSCHITZ", "EXACT"])
@pytest.mark.parametrize("mode", ["SURFACE", "SOLID"])
def test_estimator_steps_follow_their_definitions(estimator, mode):
    """Each estimator's step, for a placed object, from the oracle's values:
    outside the bound sphere the exact distance to it (or never); inside,
    LINEAR |f| / |grad f| and QUADRATIC 2|f| / (|g| + sqrt(|g|^2 + 2|H||f|))
    (Balint & Valasek, Figure 4's baselines) times sigma, TAYLOR the paper's
    Algorithm 2 on the exact ray coefficients, never beyond the sphere's exit;
    negative inside a SOLID."""
    entry = dict(_ENTRIES["torus"], mode=mode)
    m = np.diag([1.3, 1.3, 1.3, 1.0]) @ np.array([[1, 0, 0, 0.2], [0, 0.8, -0.6, -0.1], [0, 0.6, 0.8, 0.3], [0, 0, 0, 1.0]])
    node, _ = _algebraic(entry, estimator, matrix=m)
    node.taylor_iterations, node.taylor_lambda = 3, 0.6
    cpu = _cpu(codegen.generate(ir.SceneTree([node]), entry="trace"), frame=_FRAME)
    terms, R = aref.entry_terms(entry), entry["R"]
    inv = np.linalg.inv(m)
    sigma = np.linalg.svd(m[:3, :3], compute_uv=False).min()
    rng = np.random.default_rng(zlib.crc32((estimator + mode).encode()))
    for k in range(6 if QUICK else 14):
        o = m[:3, 3] + rng.normal(size=3) * (3.0 if k < 4 else 1.0)
        d = rng.normal(size=3)
        d /= np.linalg.norm(d)
        q, v = inv[:3, :3] @ o + inv[:3, 3], inv[:3, :3] @ d
        step = cpu.call("alg0Step", o, d)
        chord = _ball_chord(q, v, R)
        if np.linalg.norm(q) > R * (1 + 1e-4):  # outside: the way to the sphere, or never
            ahead = chord is not None and chord[1] >= 0
            assert math.isclose(step, max(chord[0], 0.0), rel_tol=1e-6, abs_tol=1e-6) if ahead else step >= 1e9
            continue
        f = aref.poly_eval(terms, q[None])[0]
        g = np.linalg.norm(aref.poly_grad(terms, q[None])[0])
        sign = -1.0 if mode == "SOLID" and f < 0 else 1.0
        if estimator in ("EXACT", "LIPSCHITZ"):
            assert (step <= 0) if sign < 0 else step >= 0
            continue
        exit_ = chord[1]
        if estimator == "LINEAR":
            expected = abs(f) / g * sigma
        elif estimator == "QUADRATIC":
            h = np.linalg.norm(aref.poly_hessian(terms, q[None])[0])
            expected = 2 * abs(f) / (g + math.sqrt(g * g + 2 * h * abs(f))) * sigma
        else:  # Algorithm 2 from the linear estimate, on the Taylor (= ray) coefficients
            P = aref.ray_coefficients(terms, q[None], v[None])[0]
            r = abs(f) / g * sigma
            for _ in range(node.taylor_iterations):
                lip = sum(n * r ** (n - 1) * abs(P[n]) for n in range(1, len(P)))
                r = (1 - node.taylor_lambda) * r + node.taylor_lambda * abs(P[0]) / lip
            expected = r
        assert abs(step) <= exit_ + 2.5e-3 * R / np.linalg.norm(v) + 1e-9  # never past the sphere, and its margin
        if expected < exit_:
            assert math.isclose(step, sign * expected, rel_tol=1e-5, abs_tol=1e-9), (estimator, step, expected)  # float32 values


@pytest.mark.parametrize("name", ["kummer_paper", "barth_sextic", "torus_chain12"])
def test_hessian_norm_for_the_quadratic_estimator(name):
    entry = _ENTRIES[name]
    node, _ = _algebraic(entry, "QUADRATIC")
    cpu = _cpu(codegen.generate(ir.SceneTree([node]), entry="trace"), frame=_FRAME)
    terms = aref.entry_terms(entry)
    rng = np.random.default_rng(zlib.crc32(name.encode()) + 7)
    for q in rng.uniform(-1, 1, size=(5, 3)) * entry["R"] * 0.7:
        expected = np.linalg.norm(aref.poly_hessian(terms, q[None])[0])  # Frobenius
        assert math.isclose(cpu.call("alg0Hessian", q), expected, rel_tol=2e-6, abs_tol=1e-6)


# --------------------------------------------------------------- frame data
def test_packed_frame_carries_every_value():
    """Each FrameData member, read by the struct's declared layout, holds
    what pack_frame was given."""
    c2w = np.eye(4)
    c2w[:3, 3] = (0.5, 1.5, -2.0)
    proj = np.diag([1.2, 1.6, -1.002, 0.0])
    proj[2, 3], proj[3, 2] = -0.2002, -1.0
    view = frame.View(c2w, proj, 320, 200)
    trace = frame.TraceSettings(max_steps=77, hit_threshold=0.4, max_distance=321.0)
    spot_rows = np.linalg.inv(np.diag([2.0, 1.0, 1.0]))  # a spot scaled 2x along X: an elliptic cone
    lamps = (frame.Sun((0.0, 3.0, 4.0), (1.0, 2.0, 3.0), 0.2),
             frame.Lamp("POINT", (4.0, 5.0, 6.0), position=(1.5, 1.5, 1.0), radius=0.25, sphere=True),
             frame.Lamp("SPOT", (1.0, 1.0, 1.0), position=(0.5, 1.5, 3.0), direction=(0.0, 0.0, -1.0),
                        axes=tuple(map(tuple, spot_rows)), spot_size=math.radians(60), spot_blend=0.25,
                        shadow=False, glossy=False),
             frame.Lamp("RECT", (7.0, 8.0, 9.0), position=(0.5, 1.5, 4.0), direction=(0.0, 0.0, -2.0),
                        axes=((0.5, 0.0, 0.0), (0.0, 0.25, 0.0)), spread=math.radians(60), diffuse=False))
    light = frame.Lighting(lamps=lamps, world=(0.05, 0.06, 0.07), sky_zenith=(0.1, 0.2, 0.3),
                           sky_horizon=(0.4, 0.5, 0.6), ground=(0.7, 0.8, 0.9), transparent=True)
    data = frame.pack_frame(view, trace, light, (64, 32), 5, 9)
    program = codegen.generate(ir.SceneTree([]), entry="trace")
    f = _frame_struct(data, program.typedef_source)
    relative = c2w.copy()
    relative[:3, 3] = 0.0  # view-relative: the shader's points are offsets from the camera
    np.testing.assert_allclose(f["cam_to_world"].m, relative, atol=1e-6)
    np.testing.assert_allclose(f["world_to_cam"].m, np.linalg.inv(relative), atol=1e-6)
    np.testing.assert_allclose(f["proj"].m, proj, atol=1e-6)
    np.testing.assert_allclose(f["inv_proj"].m, np.linalg.inv(proj), atol=1e-5)
    np.testing.assert_allclose(f["viewport"], (320, 200, 64, 32))
    np.testing.assert_allclose(f["trace"], (77, 0.4, 321.0, 5), rtol=1e-6)
    a, b = view.pixel_footprint()
    np.testing.assert_allclose(f["pixel"][:3], (a, b, 9), rtol=1e-6)
    assert a == 0.0 and math.isclose(b, min(2 / (1.2 * 320), 2 / (1.6 * 200)), rel_tol=1e-12)
    assert f["light"][0] == 4 and len(f["lamp_pos"]) == frame.MAX_LAMPS and not f["lamp_pos"][4:].any()
    # kinds; a Sun's unit direction and 1 - cos of its angular radius (the cone it samples)
    np.testing.assert_allclose(f["lamp_pos"][:4, 3], [0, 1, 2, 3])
    np.testing.assert_allclose(f["lamp_pos"][0, :3], (0.0, 0.6, 0.8), rtol=1e-6)
    np.testing.assert_allclose(f["lamp_emit"][0], (1, 2, 3, 1.0 - math.cos(0.1)), rtol=1e-6)
    # positions are offsets from the view's origin (the camera here)
    np.testing.assert_allclose(f["lamp_pos"][1, :3], (1.0, 0.0, 3.0), atol=1e-6)
    np.testing.assert_allclose(f["lamp_emit"][1], (4, 5, 6, 0.25))
    # the spot: its inverse rows, cos(size / 2) and the blend's slope 1 / ((1 - cos) blend)
    np.testing.assert_allclose([f["lamp_u"][2, :3], f["lamp_v"][2, :3], f["lamp_n"][2, :3]], spot_rows, atol=1e-7)
    assert math.isclose(f["lamp_u"][2, 3], math.cos(math.radians(30)), rel_tol=1e-6)
    assert math.isclose(f["lamp_v"][2, 3], 1 / ((1 - math.cos(math.radians(30))) * 0.25), rel_tol=1e-6)
    # the rectangle: half-size vectors, unit normal, spread: k and tan(spread / 2), with k keeping the
    # power of a Lambertian face: 2 pi int_0^s k (tan s - tan a) cos a sin a da = pi (numerically)
    np.testing.assert_allclose(f["lamp_u"][3, :3], (0.5, 0, 0)), np.testing.assert_allclose(f["lamp_v"][3, :3], (0, .25, 0))
    np.testing.assert_allclose(f["lamp_n"][3, :3], (0.0, 0.0, -1.0))
    k, tan_s = f["lamp_u"][3, 3], f["lamp_v"][3, 3]
    assert math.isclose(tan_s, math.tan(math.radians(30)), rel_tol=1e-6)
    alpha = np.linspace(0.0, math.radians(30), 20001)
    power = 2 * math.pi * _trapezoid(k * (tan_s - np.tan(alpha)) * np.cos(alpha) * np.sin(alpha), alpha)
    assert math.isclose(power, math.pi, rel_tol=1e-5)
    # flags: shadows, sphere, no diffuse, no glossy
    L = frame
    assert list(f["lamp_n"][:4, 3]) == [L.LAMP_SHADOW, L.LAMP_SHADOW | L.LAMP_SPHERE, L.LAMP_NO_GLOSSY,
                                       L.LAMP_SHADOW | L.LAMP_NO_DIFFUSE]
    np.testing.assert_allclose(f["world"], (0.05, 0.06, 0.07, 1.0), rtol=1e-6)
    for name, value in (("sky_zenith", (0.1, 0.2, 0.3)), ("sky_horizon", (0.4, 0.5, 0.6)), ("ground", (0.7, 0.8, 0.9))):
        np.testing.assert_allclose(f[name][:3], value, rtol=1e-6)
    assert f["options"][0] == 1.0
    tall = frame.View(c2w, proj, 200, 320)  # now the vertical pixel is the smaller
    assert math.isclose(tall.pixel_footprint()[1], min(2 / (1.2 * 200), 2 / (1.6 * 320)), rel_tol=1e-12)
    assert tall.pixel_footprint()[1] == 2 / (1.6 * 320)
    ortho = frame.View(c2w, np.diag([0.5, 0.8, -0.02, 1.0]), 100, 50)
    assert not ortho.is_perspective() and view.is_perspective()
    assert ortho.pixel_footprint() == (min(2 / (0.5 * 100), 2 / (0.8 * 50)), 0.0)
    opaque = _frame_struct(frame.pack_frame(view, trace, frame.Lighting(), (0, 0), 1, 0), program.typedef_source)
    assert opaque["options"][0] == 0.0 and opaque["world"][3] == 0.0  # no World: the fixed sky


# ----------------------------------------------------------------------- ir
def test_sigma_min_and_degenerate_matrices():
    m = np.eye(4)
    m[:3, :3] = np.diag([2.0, 0.5, 3.0]) @ np.array([[1, 0.4, 0], [0, 1, 0], [0, 0, 1]])
    inv, s = ir.affine_inverse_and_scale(m)
    assert math.isclose(s, np.linalg.svd(m[:3, :3], compute_uv=False).min(), rel_tol=1e-12)
    np.testing.assert_allclose(inv @ m, np.eye(4), atol=1e-12)
    for flat in (np.diag([1.0, 0.0, 1.0, 1.0]), np.diag([1.0, 1e-14, 1.0, 1.0]), np.zeros((4, 4))):
        inv, s = ir.affine_inverse_and_scale(flat)
        assert s == 0.0 and np.array_equal(inv, np.eye(4))
    inv, s = ir.affine_inverse_and_scale(np.diag([1.0, 1e-9, 1.0, 1.0]))  # thin, not flat
    assert math.isclose(s, 1e-9)


def test_unknown_kinds_name_the_object():
    with pytest.raises(ValueError, match="Blob: unknown primitive 'BLOB'"):
        ir.Primitive("Blob", "BLOB", np.eye(4))
    with pytest.raises(ValueError, match="Op: unknown operation 'XOR'"):
        ir.Operation("Op", "XOR")
    poly = parse("x - 1")
    with pytest.raises(ValueError, match="A: unknown mode 'HOLLOW'"):
        ir.Algebraic("A", np.eye(4), poly, mode="HOLLOW")
    with pytest.raises(ValueError, match="A: unknown estimator 'GUESS'"):
        ir.Algebraic("A", np.eye(4), poly, estimator="GUESS")
    assert ir.Primitive("P", "BOX", np.eye(4).ravel()).matrix.shape == (4, 4)


def test_leaves_in_depth_first_order():
    p = [ir.Primitive(f"p{i}", "SPHERE", np.eye(4)) for i in range(4)]
    a = ir.Algebraic("a", np.eye(4), parse("x"))
    tree = ir.SceneTree([ir.Operation("u", "UNION", 0.0, [p[0], ir.Operation("v", "UNION", 0.0, [p[1], a])]), p[2],
                         ir.Operation("empty", "UNION")])
    assert [n.name for n in tree.primitives()] == ["p0", "p1", "a", "p2"]


# ------------------------------------------------------ what a compiler sees
def _program_matrix():
    m = np.eye(4)
    prims = [ir.Primitive(f"p{s}", s, m) for s in codegen._PRIMITIVE_GLSL]
    for op in ir.OPERATIONS:
        for blend in (0.0, 0.3):
            yield f"{op.lower()}-{blend}", ir.SceneTree([ir.Operation(op, op, blend, prims[:3])])
    yield "every-primitive", ir.SceneTree(prims)
    yield "mandelbulb", ir.SceneTree([ir.Operation("m", "META", 0.3, [ir.Fractal("bulb", m), prims[0]])])
    yield "empty", ir.SceneTree([])
    for est in ir.ESTIMATORS:
        for mode in ir.ALGEBRAIC_MODES:
            alg = ir.Algebraic("A", m, parse("x^2 + y^2 - z^3 + 0.5"), estimator=est, mode=mode)
            yield f"{est.lower()}-{mode.lower()}", ir.SceneTree([alg])
            yield f"{est.lower()}-{mode.lower()}-blended", ir.SceneTree([ir.Operation("s", "UNION", 0.2, [alg, prims[0]])])
            yield f"{est.lower()}-{mode.lower()}-after-primitives", ir.SceneTree([prims[1], prims[4], alg])


@pytest.mark.parametrize("name,tree", list(_program_matrix()), ids=[n for n, _ in _program_matrix()])
def test_generated_programs_would_compile(name, tree):
    """Every function is defined above its first call and every name is
    declared (what a GLSL compiler checks, without one); the constants say
    what the program holds."""
    generated_only = any(isinstance(n, (ir.Algebraic, ir.Fractal)) for n in tree.primitives())
    for entry, shadows, variant in itertools.product(("trace", "probe"), (False, True), codegen.VALUE_VARIANTS):
        if variant == "data" and generated_only:
            with pytest.raises(tree_data.DataError, match="not algebraic surfaces|not fractals"):
                codegen.generate(tree, entry=entry, shadows=shadows, values=variant)
            continue
        p = codegen.generate(tree, entry=entry, shadows=shadows, values=variant)
        cpu = glsl_cpu.Program(p.typedef_source + p.fragment_source)
        assert cpu.link_problems() == [], (entry, shadows, variant)
        assert ("scene.v[" in p.fragment_source) == (variant == "uniform" and len(tree.roots) > 0)
        assert p.entry == entry and p.vertex_source.strip() and p.values.dtype == np.float32
        assert p.values.ndim == 2 and p.values.shape[1] == 4 and len(p.values) >= 1
        assert cpu.defines["SDF_SHADOWS"] == str(int(shadows and entry == "trace"))
        assert ("shadowVisible" in cpu.functions) == (shadows and entry == "trace")
        assert ("sphereTrace" in cpu.functions) == (entry == "trace") and "map" in cpu.functions
        for f in p.includes:
            assert codegen.read_glsl(f)  # every include exists
    with pytest.raises(ValueError, match="unknown shader entry 'bogus'"):
        codegen.generate(tree, entry="bogus")


def test_map_ray_is_map_or_the_estimators_step():
    """mapRay(p, v): map(p) without algebraic nodes; with them, each node's
    along-ray step in hard operations and its field under soft ones."""
    m = np.eye(4)
    m[:3, 3] = (0.5, 0.0, 0.0)
    prims = ir.SceneTree([ir.Operation("u", "UNION", 0.0, [ir.Primitive("s", "SPHERE", m), ir.Primitive("b", "BOX", np.eye(4))])])
    cpu = _cpu(codegen.generate(prims, entry="trace"), frame=_FRAME)
    rng = np.random.default_rng(3)
    for p, v in zip(rng.uniform(-3, 3, (5, 3)), rng.normal(size=(5, 3))):
        assert cpu.call("mapRay", p, v / np.linalg.norm(v)) == cpu.call("map", p)
    alg = ir.Algebraic("A", np.eye(4), parse("x^2+y^2+z^2-1"), bound_radius=1.5, mode="SOLID")
    for blend, via in ((0.0, "alg0Step"), (0.3, "alg0Field")):
        tree = ir.SceneTree([ir.Operation("u", "UNION", blend, [alg, ir.Primitive("s", "SPHERE", m, radius=0.2)])])
        cpu = _cpu(codegen.generate(tree, entry="trace"), frame=_FRAME)
        p, d = np.array([0.0, -2.5, 0.3]), np.array([0.0, 1.0, 0.0])
        own = cpu.call(via, p, d) if via == "alg0Step" else cpu.call(via, p)
        sphere = np.linalg.norm(p - m[:3, 3]) - 0.2
        expected = min(own, sphere) if blend == 0 else ref.smin(np.array(own), np.zeros(3), np.array(sphere),
                                                               np.zeros(3), blend)[0]
        assert math.isclose(cpu.call("mapRay", p, d), float(expected), rel_tol=1e-6)


# ------------------------------------------------------------- formula forms
# (as typed, as the oracle's parser reads it)
_FORMS = [("-(x^2 + y^2) + z^3 - 1", "-(x^2 + y^2) + z^3 - 1"), ("x^1 y^2 + (-z)^3 x", "x^1*y^2 + (-z)^3*x"),
          ("z - x*y + 0.5 x y z", "z - x*y + 0.5*x*y*z"), ("(x y)^2 - (-(y - z))^1 + 2", "(x*y)^2 - (-(y - z))^1 + 2")]


@pytest.mark.parametrize("text,plain", _FORMS)
def test_every_form_of_formula(text, plain):
    """Unary minus, first powers and mixed terms (whose Hessian entries have
    factor 1) through values, gradients, ray coefficients and the Hessian."""
    terms = aref.parse_poly(plain)
    poly = parse(text)
    node = ir.Algebraic("F", np.eye(4), poly, bound_radius=2.0, estimator="QUADRATIC")
    for estimator in ("QUADRATIC", "EXACT"):
        node.estimator = estimator
        program = codegen.generate(ir.SceneTree([node]), entry="trace")
        cpu = _cpu(program, frame=_FRAME)
        assert cpu.link_problems() == []
        for q, v in zip(np.random.default_rng(9).uniform(-1, 1, (3, 3)), np.random.default_rng(10).normal(size=(3, 3))):
            fg = cpu.call("alg0FG", q)
            assert math.isclose(fg[0], aref.poly_eval(terms, q[None])[0], rel_tol=1e-6, abs_tol=1e-6)
            np.testing.assert_allclose(fg[1:], aref.poly_grad(terms, q[None])[0], rtol=1e-6, atol=1e-6)
            if estimator == "QUADRATIC":
                h = np.linalg.norm(aref.poly_hessian(terms, q[None])[0])
                assert math.isclose(cpu.call("alg0Hessian", q), h, rel_tol=1e-6, abs_tol=1e-6)
            else:
                n = poly.working_degree + 1
                _, c = cpu.call("alg0Ray", q, v, [0.0] * n)
                expected = aref.ray_coefficients(terms, q[None], v[None])[0]
                np.testing.assert_allclose(c[:len(expected)], expected, rtol=1e-6, atol=1e-6)


def test_lipschitz_and_taylor_steps_use_their_own_settings():
    """LIPSCHITZ: the fixed point of eq. 4.3 from the linear estimate with the
    node's iteration count; TAYLOR from a given start radius r0."""
    entry = dict(_ENTRIES["torus"], mode="SURFACE")
    terms, R = aref.entry_terms(entry), entry["R"]
    q, d = np.array([0.9, 0.3, 0.25]), np.array([-0.6, 0.3, 0.74])
    d /= np.linalg.norm(d)
    P = aref.ray_coefficients(terms, q[None], d[None])[0]
    S = _ball_chord(q, d, R)[1]

    def lipschitz(r, iterations):
        safe = r
        for _ in range(iterations + 1):
            lip = sum(n * r ** (n - 1) * abs(P[n]) for n in range(1, len(P)))
            rr = abs(P[0]) / lip
            safe, r = min(r, rr), rr
        return safe

    for iterations in (1, 5):
        node, _ = _algebraic(entry, "LIPSCHITZ")
        node.taylor_iterations = iterations
        cpu = _cpu(codegen.generate(ir.SceneTree([node]), entry="trace"), frame=_FRAME)
        r0 = max(min(abs(P[0]) / abs(P[1]), S), 1e-6)
        assert math.isclose(cpu.call("alg0Step", q, d), min(lipschitz(r0, iterations), S + 2e-3 * R), rel_tol=1e-5)
    node, _ = _algebraic(entry, "TAYLOR")
    node.taylor_r0, node.taylor_iterations, node.taylor_lambda = 0.3, 2, 0.5
    cpu = _cpu(codegen.generate(ir.SceneTree([node]), entry="trace"), frame=_FRAME)
    r = 0.3
    for _ in range(2):
        lip = sum(n * r ** (n - 1) * abs(P[n]) for n in range(1, len(P)))
        r = 0.5 * r + 0.5 * abs(P[0]) / lip
    assert math.isclose(cpu.call("alg0Step", q, d), min(r, S + 2e-3 * R), rel_tol=1e-5)


@pytest.mark.parametrize("estimator", ["LINEAR", "QUADRATIC", "TAYLOR", "LIPSCHITZ", "EXACT"])
def test_inside_a_solid_the_step_is_negative(estimator):
    entry = dict(_ENTRIES["torus"], mode="SOLID")
    node, _ = _algebraic(entry, estimator)
    cpu = _cpu(codegen.generate(ir.SceneTree([node]), entry="trace"), frame=_FRAME)
    for angle in (0.3, 2.0, 4.4):  # on the tube's core circle: inside
        q = np.array([math.cos(angle), math.sin(angle), 0.05])
        assert cpu.call("alg0Step", q, np.array([0.0, 0.0, 1.0])) < 0.0
        assert cpu.call("alg0Field", q) < 0.0


def test_plain_scenes_carry_no_polynomial_kernels():
    p = codegen.generate(ir.SceneTree([ir.Primitive("s", "SPHERE", np.eye(4))]), entry="trace")
    assert "polyMul" not in p.fragment_source and "#define ALG_N 2" in p.fragment_source


@pytest.mark.parametrize("outer,inner,expect", [(0.0, 0.0, "alg0Step"), (0.3, 0.0, "alg0Field"),
                                                (0.0, 0.3, "alg0Field")])
def test_map_ray_steps_only_outside_soft_operations(outer, inner, expect):
    """An algebraic node traces by its step unless some operation around it
    blends, however deep."""
    alg = ir.Algebraic("A", np.eye(4), parse("x^2+y^2+z^2-1"), mode="SOLID")
    ball = ir.Primitive("s", "SPHERE", np.eye(4), radius=0.2)
    inside = ir.Operation("in", "UNION", inner, [ir.Operation("deep", "INTERSECTION", 0.0, [alg, ball]), ball])
    tree = ir.SceneTree([ir.Operation("out", "UNION", outer, [ball, inside]), ir.Operation("after", "UNION", 0.0, [alg])])
    src = codegen.generate(tree, entry="trace").fragment_source
    ray = src.split("float mapRay(vec3 p, vec3 v)")[1].split("\n}")[0]
    first, second = ray.split("alg")[1:3]
    assert ("alg" + first).startswith(expect), ray
    assert ("alg" + second).startswith("alg1Step"), "a hard operation after a blended one steps again"


def test_soft_operations_in_their_blend_zone():
    """map() of soft operations where the blend acts (|a - b| < k), against
    the reference soft minimum."""
    a, b = np.eye(4), np.eye(4)
    a[:3, 3], b[:3, 3] = (-0.6, 0, 0), (0.6, 0, 0)
    k = 0.5
    rng = np.random.default_rng(4)
    pts = np.stack([rng.uniform(-0.3, 0.3, 60), rng.uniform(-1.2, 1.2, 60), rng.uniform(-0.3, 0.3, 60)], 1)
    for op in ir.OPERATIONS:
        tree = ir.SceneTree([ir.Operation("o", op, k, [ir.Primitive("a", "SPHERE", a, radius=0.8),
                                                       ir.Primitive("b", "SPHERE", b, radius=0.8)])])
        cpu = _cpu(codegen.generate(tree, entry="probe"))
        ref_tree = ref.Op(op, [ref.Prim("SPHERE", dict(radius=0.8), a), ref.Prim("SPHERE", dict(radius=0.8), b)], k)
        expected = ref.scene_eval(ref_tree, pts)[0]
        hard = ref.scene_eval(ref.Op(op, ref_tree.children, 0.0), pts)[0]
        assert np.abs(expected - hard).max() > 0.05, "the points should lie where the blend acts"
        np.testing.assert_allclose([cpu.call("map", p) for p in pts], expected, rtol=1e-6, atol=1e-6)


@pytest.mark.parametrize("variant", codegen.GENERATED_VARIANTS)
@settings(max_examples=8 if QUICK else 20, deadline=None, derandomize=True)
@given(seed=st.integers(0, 2**31), count=st.integers(codegen.INSTANCE_LOOP_MIN, 40))
def test_an_instance_loop_is_the_union_of_its_placements(variant, seed, count):
    """Placements of one assembly (a box and a torus) drawn by the loop over
    the instance table, its groups and its nearest-surface cull: map() is
    the float64 minimum over the placements of the assembly's exact field,
    at points near and among them, to float32 rounding; with the assembly's
    values literals or, in uniform programs, copied from the uniform block
    into the assembly's own array."""
    rng = np.random.default_rng(seed)
    box_m, torus_m = np.eye(4), np.eye(4)
    torus_m[:3, 3] = (0.6, 0.0, 0.3)
    assembly = ir.Assembly("asset", [ir.Operation("asset union", "UNION", 0.0, [
        ir.Primitive("box", "BOX", box_m, size=(0.4, 0.3, 0.2), rounding=0.05),
        ir.Primitive("torus", "TORUS", torus_m, radius=0.5, minor_radius=0.1)])])
    placements = []
    for _ in range(count):
        q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        m = np.eye(4)
        m[:3, :3] = q * rng.uniform(0.5, 2.0)  # rotation and uniform scale: the fields stay distances
        m[:3, 3] = rng.uniform(-8.0, 8.0, size=3)
        placements.append(m)
    tree = ir.SceneTree([ir.Instance(f"inst {i}", m, assembly) for i, m in enumerate(placements)])
    program = codegen.generate(tree, values=variant)
    assert "dataFetch(" in program.fragment_source  # drawn by the loop
    assert ("asm0_v[" in program.fragment_source) == (variant == "uniform")
    cpu = _cpu(program)
    points = np.concatenate([m[:3, 3] + rng.normal(scale=1.0, size=(3, 3)) for m in placements[:6]]
                            + [rng.uniform(-10.0, 10.0, size=(12, 3))])
    expected = np.full(len(points), np.inf)
    for m in placements:
        for kind, params, local in (("BOX", {"size": (0.4, 0.3, 0.2), "rounding": 0.05}, box_m),
                                    ("TORUS", {"radius": 0.5, "minor_radius": 0.1}, torus_m)):
            expected = np.minimum(expected, ref.world_sdf(kind, params, m @ local, points)[0])
    got = np.array([cpu.call("map", p) for p in points])
    np.testing.assert_allclose(got, expected, rtol=1e-4, atol=1e-4)


@pytest.mark.parametrize("algebraic", [False, True])
def test_the_tracer_calls_the_field_once_a_loop(algebraic):
    """A compiler inlines the field at every call, so the calls, not the
    evaluations, set the compile time: the trace's start, its steps and its
    refinement are iterations of one loop, so the tracer calls mapRay() once
    and map() once (the grazing march); the start and the refinement once
    had calls of their own."""
    leaf = (ir.Algebraic("A", np.eye(4), parse("x^4+y^4+z^4-1"), mode="SOLID") if algebraic
            else ir.Primitive("s", "SPHERE", np.eye(4)))
    src = codegen.generate(ir.SceneTree([leaf]), entry="trace").fragment_source
    tracer = re.sub(r"//[^\n]*", "", src.split("TraceResult sphereTraceFrom(")[1].split("\n}\n")[0])
    assert len(re.findall(r"\bmapRay\(", tracer)) == 1, tracer
    assert len(re.findall(r"(?<![\w.])map\(", tracer)) == 1, tracer
    loops = tracer.split("\n  for (")
    assert len(loops) == 2 and "mapRay(" in loops[1].split("\n  }\n")[0]  # in the loop's body
