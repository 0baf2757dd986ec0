# SPDX-License-Identifier: GPL-3.0-or-later
"""Algebraic objects in Blender: custom-property names, uniform-only edits,
and a bad polynomial that leaves the rest of the viewport drawing."""
from __future__ import annotations

import math

import numpy as np

from viewport_util import overlay_frame
import test_viewport


def test_custom_property_edit_costs_no_compile(builder, ext_mod):
    a = builder.empty("Fig4", "ALGEBRAIC", polynomial="(x^2+y^2+z^2)(K1 x^2 + K2 y^2) - 2z(x^2+y^2)", bound_radius=1.5)
    a["K1"], a["K2"] = 0.5, 1.0
    builder.camera((4, -4, 3), (math.radians(60), 0, math.radians(45)), width=64, height=48)
    render_scene = ext_mod("addon.blender.bake").render_scene
    renderer = ext_mod("addon.gpu.renderer").get_renderer()
    first, problems = render_scene(builder.scene, samples=1)
    assert problems == [] and (first.depth < 1e9).any()
    n = renderer.compile_count
    a["K1"] = 0.9
    second, _ = render_scene(builder.scene, samples=1)
    assert renderer.compile_count == n
    assert np.abs(second.depth - first.depth).max() > 1e-3
    a.sdf.polynomial = "x^2 + y^2 + z^2 - 1"
    render_scene(builder.scene, samples=1)
    assert renderer.compile_count == n + 1


def test_bad_polynomial_drops_only_that_object(builder, ext_mod):
    overlay = ext_mod("addon.blender.overlay")
    builder.empty("Ball", "PRIMITIVE", primitive="SPHERE")
    bad = builder.empty("Broken", "ALGEBRAIC", location=(2, 0, 0), polynomial="x^2 + K9 y - 1")
    builder.camera((0, -6, 0), (math.radians(90), 0, 0), width=64, height=48)
    scene = builder.scene
    scene.sdf.viewport_samples = 1
    vm, pm = test_viewport.camera_matrices(scene, 64, 48)
    state = overlay.ViewState()
    _, depth = overlay_frame(overlay, scene, vm, pm, 64, 48, state, passes=2)
    assert not state.error and (depth < 1.0).any(), "the rest of the scene must still draw"
    (problem,) = state.problems
    assert problem.name == "Broken" and "unknown name 'K9'" in problem.message
