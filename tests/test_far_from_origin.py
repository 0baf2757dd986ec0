# SPDX-License-Identifier: GPL-3.0-or-later
"""Scenes far from the world origin render as they do at it: placements are
re-based on the view in float64 before they become float32 (core/rebase.py),
so precision follows the distance from the camera, not from the origin."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import reference as ref
import scenes_ref
import test_accuracy
from test_viewport import camera_matrices
from viewport_util import matrix_rays, overlay_frame, planar_from_view, window_to_planar

OFFSETS = (0.0, 1e3, 1e4, 1e5)


def _owners(node, scene) -> dict:
    """Each reference primitive's object, by its matrix at the origin."""
    out = {}
    if isinstance(node, ref.Op):
        for c in node.children:
            out.update(_owners(c, scene))
        return out
    (obj,) = [o for o in scene.objects if o.sdf.kind == "PRIMITIVE" and np.allclose(scenes_ref.matrix(o), node.matrix)]
    out[id(node)] = obj
    return out


def _moved(node, owners):
    """The reference tree with each primitive where Blender placed its
    object: Blender holds matrix_world in float32, so far from the origin the
    scene itself is rounded (to 0.008 at 1e5), and the oracle must see the
    scene Blender renders, not the exact translation."""
    if isinstance(node, ref.Op):
        return dataclasses.replace(node, children=[_moved(c, owners) for c in node.children])
    return dataclasses.replace(node, matrix=scenes_ref.matrix(owners[id(node)]))


def _move_all(builder, dx):
    """Move the scene's roots and its camera along X by ``dx``."""
    for o in builder.scene.objects:
        if o.parent is None:
            o.location.x += dx
    builder.update()


def test_bakes_far_from_the_origin_keep_their_accuracy(builder, ext_mod):
    """The thirteen-primitive CSG scene, camera and objects together, at
    1e3, 1e4 and 1e5 units along X: depth and normals against the float64
    oracle of the moved scene stay what they are at the origin. (In world
    coordinates, measured before: normal p99 0.06 degrees at the origin,
    32 at 1,000 units and 67 at 10,000.)"""
    tree, size = scenes_ref.build_csg(builder)
    scene = builder.scene
    scene.sdf.samples = 1
    scene.render.resolution_x, scene.render.resolution_y = 200, 150
    bake = ext_mod("addon.blender.bake")
    owners = _owners(tree, scene)
    at, figures = 0.0, {}
    for x in OFFSETS:
        _move_all(builder, x - at)
        at = x
        result, problems = bake.render_scene(scene)
        m = test_accuracy.compare(scene, _moved(tree, owners), size, result)
        figures[x] = m
        print(x, {k: v for k, v in m.items() if not k.startswith("ref_")})
        assert m["compared"] > 8000 and m["mismatch"] <= 5e-4
    base = figures[0.0]
    # measured (llvmpipe, 200x150): the same at every offset: normal p99
    # 0.244-0.246 degrees, depth p99 4.4e-5 of the scene size
    for x in OFFSETS[1:]:
        assert figures[x]["normal_p99"] <= max(2.0 * base["normal_p99"], 0.05) and figures[x]["normal_p99"] <= 1.0
        assert figures[x]["depth_p99"] <= 2.0 * base["depth_p99"]
        assert figures[x]["inside_px"] <= 1.1e-4 and figures[x]["past_px"] <= 5e-4


def test_the_viewport_far_from_the_origin_draws_what_it_draws_at_the_origin(builder, ext_mod):
    """The same scene and view moved 1e4 and 1e5 units: the overlay (its
    uniform program, re-based per draw) keeps its depth and its normals (the
    pixel-centre pass's geometry target) against the oracle of the moved
    scene as they are at the origin."""
    overlay = ext_mod("addon.blender.overlay")
    tree, size = scenes_ref.build_csg(builder)
    scene = builder.scene
    scene.sdf.viewport_samples = 1
    owners = _owners(tree, scene)
    w, h = 160, 120
    at, normal_p99 = 0.0, {}
    for x in (0.0, 1e4, 1e5):
        _move_all(builder, x - at)
        at = x
        vm, pm = camera_matrices(scene, w, h)
        state = overlay.ViewState()
        _, depth = overlay_frame(overlay, scene, vm, pm, w, h, state, passes=2)
        assert state.schedule.converged and not state.error
        geometry = np.array(state.target.first.textures[1].read().to_list(), dtype=np.float64).reshape(h, w, 4)[::-1]
        origins, dirs = matrix_rays(vm, pm, w, h)
        hit, t, point, normal = ref.trace(_moved(tree, owners), origins.reshape(-1, 3), dirs.reshape(-1, 3), 3000.0,
                                          scale=size)
        hit, normal = hit.reshape(h, w), normal.reshape(h, w, 3)
        ref_depth = planar_from_view(vm, np.nan_to_num(point).reshape(h, w, 3))
        band = scenes_ref.silhouette_band(hit)
        got = depth < 1.0
        assert 0.2 < hit.mean() and ((got != hit) & ~band).mean() <= 5e-4
        both = got & hit & ~band & ~scenes_ref.depth_edges(ref_depth, hit, 0.05 * size)
        rel = np.abs(window_to_planar(depth, pm) - ref_depth) / (2.0 / (pm[1, 1] * h) * ref_depth)
        # measured p99: 0.02 px at every offset
        assert np.percentile(rel[both], 99) < 0.17, x
        normal_p99[x] = scenes_ref.p99(ref.angle_deg(geometry[..., 1:4][both], normal[both]), "normals")
    print(normal_p99)
    # measured (llvmpipe, 160x120): normal p99 0.304 degrees at the origin, 0.305 at 1e4 and 1e5
    for x in (1e4, 1e5):
        assert normal_p99[x] <= max(2.0 * normal_p99[0.0], 0.05) and normal_p99[x] <= 1.0, normal_p99


@pytest.mark.parametrize("variant", ["uniform", "data"])
def test_rebased_values_equal_the_values_generated_around_the_origin(ext_mod, variant):
    """A program's placements re-based on an origin o (core/rebase.py) equal
    those of the same tree moved by -o, generated afresh: the rows and points
    it marks are exactly the ones that depend on the frame."""
    codegen, ir, rebase = (ext_mod(f"addon.core.{m}") for m in ("codegen", "ir", "rebase"))
    rng = np.random.default_rng(3)

    def tree(offset):
        prims = []
        for i in range(24):
            m = np.eye(4)
            m[:3, :3] = np.linalg.qr(rng.normal(size=(3, 3)))[0] * rng.uniform(0.5, 1.5)
            m[:3, 3] = rng.uniform(-5, 5, 3) + offset
            prims.append(ir.Primitive(f"p{i}", ("SPHERE", "BOX", "TORUS")[i % 3], m, radius=0.4))
        return ir.SceneTree([ir.Operation("u", "UNION", 0.0, prims)])

    o = np.array([1e4, -2.5e3, 7e2])
    rng = np.random.default_rng(3)
    far = codegen.generate(tree(o), values=variant, cull=True)
    rng = np.random.default_rng(3)
    near = codegen.generate(tree(np.zeros(3)), values=variant, cull=True)
    assert far.key == near.key
    got = far.texels_at(o) if variant == "data" else far.uniform_values_at(o)
    want = near.texels_at(np.zeros(3)) if variant == "data" else near.uniform_values
    # the far tree's float64 values lose ~1e4 * 2^-52 to the offset: far below float32's
    np.testing.assert_allclose(got, want, rtol=2e-6, atol=2e-6)
    assert not np.allclose(far.texels_at(np.zeros(3)) if variant == "data" else far.uniform_values, want, atol=1.0)
