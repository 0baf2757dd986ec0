# SPDX-License-Identifier: GPL-3.0-or-later
"""Surfaces (obj.sdf.color, specular and roughness): the generated
sceneSurface() against the float64 reference (reference.scene_surface:
inheritance of each value, selection by the hard operations, the soft
ones' partial derivatives, the meta-surface's kernel weights), and what a
scene's shader carries: no surface code where one surface serves the whole
scene."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import reference as ref
from addon.core import codegen, ir, tree_data
from test_generated_code import QUICK, _SHAPES, _cpu_own, _matrix, _to_ref

_settings = settings(max_examples=10 if QUICK else 30, deadline=None, derandomize=True)
_color = st.one_of(st.none(), st.tuples(*[st.floats(0.0, 1.0)] * 3))
_value = st.one_of(st.none(), st.floats(0.0, 1.0))


@st.composite
def _node(draw, depth=0):
    surface = dict(color=draw(_color), specular=draw(_value), roughness=draw(_value))
    if depth >= 2 or draw(st.booleans()):
        shape = draw(st.sampled_from(sorted(s for s in _SHAPES if s != "PLANE")))
        return ir.Primitive(f"p{draw(st.integers(0, 10**6))}", shape, draw(_matrix()), **surface,
                            **_SHAPES[shape](draw))
    op = draw(st.sampled_from(ir.OPERATIONS))
    blend = draw(st.sampled_from((0.0, 0.15, 0.6)))
    return ir.Operation("op", op, blend, draw(st.lists(_node(depth + 1), min_size=1, max_size=3)), **surface)


def _ref(node):
    out = _to_ref(node)
    out.color, out.specular, out.roughness = node.color, node.specular, node.roughness
    if isinstance(node, ir.Operation):
        out.children = [_ref(c) for c in node.children]
    return out


def _surface(cpu, p) -> np.ndarray:
    s = cpu.call("sceneSurface", p)
    return np.array([*s.albedo, s.specular, s.roughness])


def _albedo(cpu, p) -> np.ndarray:
    return _surface(cpu, p)[:3]


@_settings
@given(roots=st.lists(_node(), min_size=1, max_size=3), seed=st.integers(0, 2**31))
def test_surface_of_random_trees_matches_the_reference(roots, seed):
    tree = ir.SceneTree(roots)
    rng = np.random.default_rng(seed)
    pts = rng.uniform(-3.0, 3.0, size=(10, 3))
    expected = ref.scene_surface(ref.Op("UNION", [_ref(r) for r in roots]), pts)[1]
    for variant in ("uniform", "constant"):
        cpu = _cpu_own(codegen.generate(tree, values=variant))
        got = np.array([_surface(cpu, p) for p in pts])
        np.testing.assert_allclose(got, expected, atol=2e-5)  # surfaces and distances travel as float32


def _ball(x, color=None, radius=1.0):
    m = np.eye(4)
    m[0, 3] = x
    return ir.Primitive(f"ball {x}", "SPHERE", m, radius=radius, color=color)


def test_inheritance_and_blends_at_chosen_points():
    red, blue, green = (1.0, 0.0, 0.0), (0.0, 0.0, 1.0), (0.0, 1.0, 0.0)
    tree = ir.SceneTree([
        ir.Operation("group", "UNION", 0.0, [_ball(0.0), _ball(3.0, blue)], color=red),
        _ball(-3.0),  # no colour anywhere above it: the clay
        ir.Operation("soft", "UNION", 0.8, [_ball(10.0, red), _ball(11.5, green)]),
        # a red ball with a blue one cut out of it: the cut's surface is blue
        ir.Operation("cut", "DIFFERENCE", 0.0, [_ball(20.0, red, 1.0), _ball(21.0, blue, 0.6)]),
    ])
    cpu = _cpu_own(codegen.generate(tree, values="constant"))

    def at(x):
        return _albedo(cpu, np.array([x, 0.0, 1.2]))

    np.testing.assert_allclose(at(0.0), red)  # inherited from its operation
    np.testing.assert_allclose(at(3.0), blue)  # its own
    np.testing.assert_allclose(at(-3.0), ir.DEFAULT_ALBEDO)
    np.testing.assert_allclose(at(10.75), (0.5, 0.5, 0.0), atol=1e-12)  # midway in a soft union: half each
    assert at(10.2)[0] > 0.5 > at(11.3)[0]
    np.testing.assert_allclose(_albedo(cpu, np.array([20.5, 0.0, 0.0])), blue)  # on the cut
    np.testing.assert_allclose(_albedo(cpu, np.array([18.9, 0.0, 0.0])), red)  # outside, by the red


def test_one_albedo_carries_no_colour_code_and_a_value_edit_keeps_the_key():
    plain = codegen.generate(ir.SceneTree([_ball(0.0), _ball(3.0)]))
    assert "weightUnion" not in plain.fragment_source and "color_blend.glsl" not in plain.includes
    assert f"return {codegen.default_surface()};" in plain.fragment_source
    red = codegen.generate(ir.SceneTree([ir.Operation("g", "UNION", 0.0, [_ball(0.0), _ball(3.0)], color=(1, 0, 0))]))
    pink = codegen.generate(ir.SceneTree([ir.Operation("g", "UNION", 0.0, [_ball(0.0), _ball(3.0)], color=(1, .5, .5),
                                                       roughness=0.2)]))
    assert "weightUnion" not in red.fragment_source and red.key == pink.key  # one surface, held in the buffer
    assert np.allclose(pink.values[-2], (1, .5, .5, 0.5)) and np.isclose(pink.values[-1, 0], 0.2)
    two = codegen.generate(ir.SceneTree([_ball(0.0, (1, 0, 0)), _ball(3.0, (0, 0, 1))]))
    other = codegen.generate(ir.SceneTree([_ball(0.0, (0, 1, 0)), _ball(3.0, (0, 0, 1))]))
    assert "color_blend.glsl" in two.includes and two.key == other.key
    probe = codegen.generate(ir.SceneTree([_ball(0.0, (1, 0, 0)), _ball(3.0, (0, 0, 1))]), entry="probe")
    assert "sceneSurface" not in probe.fragment_source
    surface = codegen.generate(ir.SceneTree([_ball(0.0, (1, 0, 0)), _ball(3.0, (0, 0, 1))]), entry="probe",
                               probe_surface=True)
    assert "Surface s = sceneSurface(p);" in surface.fragment_source and "color_blend.glsl" in surface.includes


def test_the_data_evaluator_hands_coloured_scenes_back():
    balls = [_ball(float(i), (1.0, 0.0, 0.0) if i == 7 else None) for i in range(300)]
    tree = ir.SceneTree(balls)
    with pytest.raises(tree_data.DataError, match="sets colours or materials"):
        codegen.generate(tree, values="data")
    assert codegen.choose_variant(tree, interactive=True) == "data"
    assert codegen.generate_chosen(tree, interactive=True).variant == "constant"
    plain = codegen.generate(ir.SceneTree([_ball(float(i)) for i in range(300)]), values="data")
    assert "sceneSurface" in plain.fragment_source
