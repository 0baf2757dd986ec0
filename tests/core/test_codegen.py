# SPDX-License-Identifier: GPL-3.0-or-later
"""The pure-Python core: deterministic, minimal, structure-keyed GLSL."""
from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

from addon.core import codegen, ir
from addon.core.ir import Operation, Primitive, SceneTree

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def _moved(x: float) -> np.ndarray:
    m = np.eye(4)
    m[:3, 3] = (x, 0.5, -0.25)
    return m


def _tree(x: float = 0.0, blend: float = 0.3, radius: float = 1.0) -> SceneTree:
    return SceneTree([
        Operation("U", "UNION", blend, [Primitive("a", "SPHERE", _moved(x), radius=radius),
                                         Primitive("b", "BOX", np.eye(4), size=(1, 2, 3))]),
        Primitive("c", "PLANE", np.eye(4)),
    ])


def test_core_imports_no_bpy():
    code = "import sys; import addon.core.codegen, addon.core.frame, addon.core.ir; print('bpy' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_generation_is_deterministic():
    assert codegen.generate(_tree()).fragment_source == codegen.generate(_tree()).fragment_source


def test_values_do_not_change_the_key():
    a, b = codegen.generate(_tree(0.0, 0.3, 1.0)), codegen.generate(_tree(2.0, 0.7, 3.0))
    assert a.key == b.key
    assert not np.array_equal(a.values, b.values)


def test_shape_changes_the_key():
    base = codegen.generate(_tree()).key
    assert codegen.generate(_tree(blend=0.0)).key != base  # hard vs smooth union
    t = _tree()
    t.roots.append(Primitive("d", "TORUS", np.eye(4)))
    assert codegen.generate(t).key != base


def test_only_needed_files_are_included():
    p = codegen.generate(SceneTree([Primitive("s", "SPHERE", np.eye(4))]))
    assert "sd_sphere.glsl" in p.includes
    for unused in ("sd_box.glsl", "sd_torus.glsl", "op_smooth.glsl", "op_boolean.glsl"):
        assert unused not in p.includes
        assert unused not in p.fragment_source
    assert "sdBox" not in p.fragment_source
    full = codegen.generate(_tree())
    assert {"sd_sphere.glsl", "sd_box.glsl", "sd_plane.glsl", "op_smooth.glsl", "op_boolean.glsl"} <= set(full.includes)


def test_uniform_values_layout():
    m = np.diag([2.0, 3.0, 4.0, 1.0])
    m[:3, 3] = (1, 2, 3)
    p = codegen.generate(SceneTree([Primitive("s", "TORUS", m, radius=1.5, minor_radius=0.5)]))
    inv = np.linalg.inv(m)
    np.testing.assert_allclose(p.values[:3], inv[:3], rtol=1e-6)
    np.testing.assert_allclose(p.values[3, :2], (1.5, 0.5))
    assert p.values[4, 0] == np.float32(2.0)  # sigma_min of diag(2, 3, 4)


def test_sigma_min_bounds_sheared_matrices():
    rng = np.random.default_rng(3)
    for _ in range(50):
        m = np.eye(4)
        m[:3, :3] = rng.normal(size=(3, 3))
        inv, s = ir.affine_inverse_and_scale(m)
        v = rng.normal(size=(200, 3))
        local = v @ inv[:3, :3].T
        # |M^-1 v| * sigma_min <= |v|: local distances times sigma never overstep
        assert np.all(np.linalg.norm(local, axis=1) * s <= np.linalg.norm(v, axis=1) * (1 + 1e-9))


def test_degenerate_scale_is_dropped():
    p = codegen.generate(SceneTree([Primitive("flat", "SPHERE", np.diag([1.0, 0.0, 1.0, 1.0]))]))
    assert "sdSphere" not in p.fragment_source


def test_empty_scene_generates_a_valid_map():
    p = codegen.generate(SceneTree([]))
    assert "return 1.0e+10;" in p.fragment_source
    assert p.values.shape == (1, 4)


def test_empty_operation_is_skipped():
    p = codegen.generate(SceneTree([Operation("empty", "DIFFERENCE", 0.0, []), Primitive("s", "SPHERE", np.eye(4))]))
    assert "opDifference(" not in p.fragment_source.split("float map(vec3 p)")[1]


def test_constant_literals_are_the_float32_values():
    """Folded literals parse back to exactly the float32 the buffer would hold,
    negative ones parenthesised (``x - -1`` stays valid), non-finite refused."""
    rng = np.random.default_rng(7)
    for x in list(rng.normal(size=200) * 10.0 ** rng.integers(-8, 9, size=200)) + [0.0, -0.0, 1e10, 3e-39]:
        text = codegen.float_literal(x)
        assert np.float32(float(text.strip("()"))) == np.float32(x), (x, text)
        assert text.startswith("(-") == (str(float(np.float32(x))).startswith("-"))
    for bad in (float("inf"), float("nan"), 1e39):
        with pytest.raises(ValueError, match="non-finite"):
            codegen.float_literal(bad)


def test_folding_replaces_every_buffer_read():
    values = np.array([[1.0, -2.0, 0.5, 4.0], [0.25, 0.0, 0.0, -8.0]], dtype=np.float32)
    src = "a = scene.v[0]; b = scene.v[1].w; c = scene.v[0].zx; d = scene.v[1].xyz; scene.v[10]"
    with pytest.raises(IndexError):
        codegen.fold_constants(src, values)
    out = codegen.fold_constants(src[: src.rindex(";") + 1], values)
    assert out == ("a = vec4(1.0, (-2.0), 0.5, 4.0); b = (-8.0); c = vec2(0.5, 1.0); "
                   "d = vec3(0.25, 0.0, 0.0);")


def test_the_uniform_key_is_structural_and_the_constant_key_is_not():
    def tree(r):
        return ir.SceneTree([ir.Primitive("s", "SPHERE", np.eye(4), radius=r)])
    a, b = (codegen.generate(tree(r)) for r in (1.0, 2.0))
    assert a.key == b.key and a.variant == "uniform" and np.array_equal(a.uniform_values, a.values)
    ca, cb = (codegen.generate(tree(r), values="constant") for r in (1.0, 2.0))
    assert ca.key != cb.key and len({a.key, ca.key}) == 2 and ca.variant == "constant"
    assert ca.uniform_values.shape == (1, 4) and "vec4 v[1];" in ca.typedef_source
    assert "vec4 v[1];" not in a.typedef_source
    with pytest.raises(ValueError, match="unknown value variant 'bogus'"):
        codegen.generate(tree(1.0), values="bogus")


def test_constant_programs_only_move_unrotated_objects():
    """In a constant program an object that is only moved reads no matrix
    (its point is p plus the offset, no opTransform, no scale factor), one
    that is only placed at the origin reads p itself, and a rotated one keeps
    the full transform; the field equals the uniform program's exactly."""
    import glsl_cpu
    moved = np.eye(4)
    moved[:3, 3] = (0.5, -1.25, 2.0)
    turned = np.eye(4)
    turned[:3, :3] = [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]
    scaled = np.diag([2.0, 2.0, 2.0, 1.0])
    prims = [Primitive("a", "BOX", moved, size=(0.5, 0.6, 0.7)), Primitive("b", "SPHERE", np.eye(4), radius=0.8),
             Primitive("c", "TORUS", turned), Primitive("d", "SPHERE", scaled, radius=0.3)]
    tree = SceneTree(prims)
    const, uniform = codegen.generate(tree, values="constant"), codegen.generate(tree)
    body = const.fragment_source[const.fragment_source.index("float map(vec3 p)"):]
    body = body[: body.index("\n}\n")]
    assert body.count("opTransform(") == 2  # the turned and the scaled ones
    assert "sdBox((p + vec3((-0.5), 1.25, (-2.0)))" in body and "sdSphere(p, 0.800000011920929)" in body
    assert body.count(" * ") == 1  # only the scaled one multiplies by its sigma
    assert "op_transform.glsl" in const.includes
    assert "op_transform.glsl" not in codegen.generate(SceneTree(prims[:2]), values="constant").includes
    pts = np.random.default_rng(3).uniform(-3, 3, size=(40, 3))
    a = glsl_cpu.Program(const.typedef_source + const.fragment_source, uniforms={})
    b = glsl_cpu.Program(uniform.typedef_source + uniform.fragment_source,
                         uniforms={"scene": {"v": [np.array(r, dtype=np.float64) for r in uniform.values]}})
    for p in pts:
        assert a.call("map", p) == b.call("map", p)
