# SPDX-License-Identifier: GPL-3.0-or-later
"""Algebraic objects in Blender: custom-property names, uniform-only edits,
and a bad polynomial that leaves the rest of the viewport drawing."""
from __future__ import annotations

import math

import numpy as np

from viewport_util import overlay_frame
import test_viewport
from test_render_basics import _render_variant


def test_custom_property_edit_costs_no_compile(builder, ext_mod):
    """In the uniform-buffer variant (the viewport's) a custom property is a
    value: editing it recompiles nothing; a new formula compiles once."""
    a = builder.empty("Fig4", "ALGEBRAIC", polynomial="(x^2+y^2+z^2)(K1 x^2 + K2 y^2) - 2z(x^2+y^2)", bound_radius=1.5)
    a["K1"], a["K2"] = 0.5, 1.0
    builder.camera((4, -4, 3), (math.radians(60), 0, math.radians(45)), width=64, height=48)
    renderer = ext_mod("addon.gpu.renderer").get_renderer()
    _, problems = ext_mod("addon.blender.bake").render_scene(builder.scene, samples=1)
    assert problems == []
    first = _render_variant(ext_mod, builder.scene, "uniform")
    assert (first.depth < 1e9).any()
    n = renderer.compile_count
    a["K1"] = 0.9
    second = _render_variant(ext_mod, builder.scene, "uniform")
    assert renderer.compile_count == n
    assert np.abs(second.depth - first.depth).max() > 1e-3
    a.sdf.polynomial = "x^2 + y^2 + z^2 - 1"
    _render_variant(ext_mod, builder.scene, "uniform")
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


def test_scaled_rotated_algebraic_object_matches_the_oracle(builder, ext_mod):
    """An algebraic object under rotation, non-uniform scale and an offset:
    the oracle transforms each pixel's ray into the object's local frame."""
    import algebraic_reference as aref
    import scenes_ref

    text = "((x)^2+(y)^2+(z)^2+A^2-B^2)^2 - 4*A^2*((x)^2+(y)^2)"
    obj = builder.empty("Torus", "ALGEBRAIC", location=(0.4, -0.3, 0.2), rotation=(0.7, 0.2, -0.4),
                        scale=(1.4, 0.7, 1.1), polynomial=text, bound_radius=1.5, mode="SOLID")
    obj["A"], obj["B"] = 1.0, 0.35
    builder.camera((3.5, -4.0, 3.0), scenes_ref.look_at((3.5, -4.0, 3.0), (0.4, -0.3, 0.2)), lens=40, width=96,
                   height=72)
    builder.update()
    result, problems = ext_mod("addon.blender.bake").render_scene(builder.scene, samples=1)
    assert problems == []
    h, w = result.depth.shape
    _, d = scenes_ref.camera_rays(builder.scene, w, h)
    cam = scenes_ref.matrix(builder.scene.camera)
    M = scenes_ref.matrix(obj)
    inv = np.linalg.inv(M)
    o_local = np.broadcast_to(inv[:3, :3] @ cam[:3, 3] + inv[:3, 3], d.shape)
    d_local = d @ inv[:3, :3].T  # t stays the world distance along the unit ray
    terms = aref.parse_poly(text, {"A": 1.0, "B": 0.35})
    hit, t = aref.first_root(terms, o_local.reshape(-1, 3), d_local.reshape(-1, 3), 1.5, "SOLID")
    hit = hit.reshape(h, w)
    forward = -cam[:3, 2] / np.linalg.norm(cam[:3, 2])
    depth = np.where(hit, t.reshape(h, w) * (d @ forward), 1e10)
    band = scenes_ref.silhouette_band(hit)
    gpu_hit = result.depth < 1e9
    assert 0.05 < hit.mean() < 0.6
    assert ((gpu_hit != hit) & ~band).mean() == 0.0  # measured: 0
    both = gpu_hit & hit & ~band
    err = np.abs(result.depth - depth)[both]
    assert both.sum() > 500 and np.percentile(err, 99) < 2e-4  # measured p99 6.8e-5 (units; the torus is ~3 across)


def test_a_two_sided_surface_faces_whoever_looks_at_it(builder, ext_mod):
    """A two-sided zero set (the sheet z = 0, Surface mode) seen from above
    and from below: at every hit the normal is the sheet's own, turned to the
    viewer (+Z from above, -Z from below), the depth is the exact ray-plane
    depth, and the sun above lights the top side only (the underside shows
    only the World's light)."""
    import scenes_ref
    import reference as ref
    builder.empty("Sheet", "ALGEBRAIC", polynomial="z", bound_radius=2.0)
    sun = builder.bpy.data.objects.new("Sun", builder.bpy.data.lights.new("Sun", "SUN"))
    builder.scene.collection.objects.link(sun)
    sun.rotation_euler = (0.3, 0.2, 0.0)  # shining down onto the top side
    builder.objects.append(sun)
    seen = {}
    for side, z in (("above", 3.0), ("below", -3.0)):
        tilt = math.atan2(4.0, abs(z))  # looking at the origin from (0, -4, z)
        builder.camera((0, -4, z), (tilt if z > 0 else math.pi - tilt, 0, 0), width=64, height=48)
        builder.update()
        res, _ = ext_mod("addon.blender.bake").render_scene(builder.scene, samples=1)
        origins, dirs = scenes_ref.camera_rays(builder.scene, 64, 48)
        t = -origins[..., 2] / dirs[..., 2]
        point = origins + t[..., None] * dirs
        on = (t > 0) & (np.linalg.norm(point, axis=-1) < 2.0)
        hit = res.depth < 1e9
        band = scenes_ref.silhouette_band(on)
        assert on.mean() > 0.1 and np.array_equal(hit & ~band, on & ~band), side
        inner = on & ~band
        depth = ref.planar_depth(scenes_ref.matrix(builder.scene.camera), point.reshape(-1, 3)).reshape(48, 64)
        np.testing.assert_allclose(res.depth[inner], depth[inner], rtol=1e-4)
        want = 1.0 if z > 0 else -1.0
        np.testing.assert_allclose(res.normal[inner][:, 2], want, atol=1e-4)
        seen[side] = float(np.median(res.color[inner][:, 0]))
    assert seen["above"] > 3.0 * seen["below"], seen
