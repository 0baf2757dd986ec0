# SPDX-License-Identifier: GPL-3.0-or-later
"""The viewport overlay, driven through the same draw_view the draw handler
calls: agreement with the bake and with an oracle on real RegionView3D
matrices, progressive accumulation, depth compositing with meshes, state per
viewport, bad input and extreme sizes."""
from __future__ import annotations

import math
import time

import bpy
import numpy as np
import pytest
from mathutils import Quaternion

import reference as ref
import scenes_ref
from viewport_util import (matrix_rays, overlay_frame, planar_from_view, to_np, view3d, window_to_planar)


@pytest.fixture
def overlay(ext_mod):
    return ext_mod("addon.blender.overlay")


def camera_matrices(scene, width, height):
    dg = scene.view_layers[0].depsgraph
    with bpy.context.temp_override(scene=scene, view_layer=scene.view_layers[0]):
        dg = bpy.context.evaluated_depsgraph_get()
    cam = scene.camera.evaluated_get(dg)
    pm = to_np(cam.calc_matrix_camera(dg, x=width, y=height))
    vm = np.linalg.inv(to_np(cam.matrix_world))
    return vm, pm


def test_camera_view_agrees_with_bake(builder, ext_mod, overlay):
    tree, size = scenes_ref.build_csg(builder)
    scene = builder.scene
    scene.sdf.viewport_samples = 1
    w, h = 320, 240
    vm, pm = camera_matrices(scene, w, h)
    state = overlay.ViewState()
    color, depth = overlay_frame(overlay, scene, vm, pm, w, h, state, passes=2)
    assert state.schedule.converged and not state.error
    bake, _ = ext_mod("addon.blender.bake").render_scene(scene, w, h, samples=1)
    hit_v, hit_b = depth < 1.0, bake.depth < 1e9
    band = scenes_ref.silhouette_band(hit_b)
    assert ((hit_v != hit_b) & ~band).mean() <= 5e-4  # measured: 0
    both = hit_v & hit_b & ~band
    planar = window_to_planar(depth, pm)
    footprint = 2.0 / (pm[1, 1] * h) * bake.depth
    # the same rays, but the viewport's uniform program and the bake's
    # constant one group the scene differently for culling, so their steps
    # differ: a ray that grazes an edge within the hit tolerance may hit it
    # in one and pass it in the other. Measured: 13 of 34,373 pixels more
    # than a footprint apart in depth (median 1e-3 footprints), 3 hit/miss
    # differences, all in the silhouette band.
    apart = np.abs(planar - bake.depth)[both] > footprint[both]
    assert apart.mean() <= 1e-3
    assert (hit_v != hit_b).sum() <= 10


@pytest.fixture
def window_camera():
    """A camera in the window's scene, which camera views of the startup 3D view look through."""
    scene = bpy.context.scene
    cam = bpy.data.objects.new("viewport test camera", bpy.data.cameras.new("viewport test camera"))
    scene.collection.objects.link(cam)
    cam.location = (7.0, -8.5, 6.0)
    cam.rotation_euler = scenes_ref.look_at(cam.location, (0.0, 0.0, -0.3))
    old = scene.camera
    scene.camera = cam
    bpy.context.view_layer.update()
    yield cam
    scene.camera = old
    data = cam.data
    bpy.data.objects.remove(cam)
    bpy.data.cameras.remove(data)


@pytest.mark.parametrize("perspective", ["PERSP", "ORTHO", "CAMERA"])
def test_region_view_matches_oracle(builder, overlay, window_camera, perspective):
    tree, size = scenes_ref.build_csg(builder)
    scene = builder.scene
    scene.sdf.viewport_samples = 1
    space, region, rv3d = view3d()
    rv3d.view_perspective = perspective
    rv3d.view_location = (0.0, 0.0, -0.3)
    rv3d.view_distance = 11.0
    rv3d.view_rotation = Quaternion((0.82, 0.42, 0.17, 0.35)).normalized()
    rv3d.view_camera_zoom = -5.0
    rv3d.view_camera_offset = (0.08, -0.05)
    rv3d.update()
    vm, pm = to_np(rv3d.view_matrix), to_np(rv3d.window_matrix)
    if perspective == "CAMERA":  # the region looks through the camera, with its zoom and offset
        np.testing.assert_allclose(np.linalg.inv(vm), scenes_ref.matrix(window_camera), atol=1e-5)
        assert abs(pm[0, 2]) > 1e-3 or abs(pm[1, 2]) > 1e-3, "the camera offset should shift the projection"
    # a quarter of the real region size, with the region's own matrices
    w, h = region.width // 4, region.height // 4
    state = overlay.ViewState()
    _, depth = overlay_frame(overlay, scene, vm, pm, w, h, state, passes=2)
    origins, dirs = matrix_rays(vm, pm, w, h)
    hit, t, point, _ = ref.trace(tree, origins.reshape(-1, 3), dirs.reshape(-1, 3), 3000.0, scale=size)
    hit = hit.reshape(h, w)
    ref_depth = planar_from_view(vm, np.nan_to_num(point).reshape(h, w, 3))
    band = scenes_ref.silhouette_band(hit)
    got = depth < 1.0
    assert 0.05 < hit.mean() < 0.95
    assert ((got != hit) & ~band).mean() <= 5e-4  # measured: 0 in all three views
    planar = window_to_planar(depth, pm)
    both = got & hit & ~band
    pixel = 2.0 / (pm[1, 1] * h) * (ref_depth if perspective == "PERSP" else np.ones_like(ref_depth))
    # rays that graze a nearer object's silhouette within the hit threshold
    # stop there, the exact ray passes on: those depth-edge pixels are left out
    both &= ~scenes_ref.depth_edges(ref_depth, hit, 0.05 * size)
    rel = np.abs(planar - ref_depth) / pixel
    # measured p99: 0.022 px (perspective), 0.0047 (ortho), 0.057 (camera view)
    assert np.percentile(rel[both], 99) < 0.17


def _read_accum(state):
    tex = state.target.accum
    w, h = state.target.size
    a = np.array(tex.read().to_list(), dtype=np.float64).reshape(h, w, 4)[::-1]
    return a / max(state.schedule.samples_done, 1)


def test_accumulation_converges_and_first_pass_is_cheap(builder, ext_mod, overlay):
    scenes_ref.build_csg(builder)
    scene = builder.scene
    scene.render.film_transparent = True  # the viewport composites over Blender's own background
    w, h = 160, 120
    reference, _ = ext_mod("addon.blender.bake").render_scene(scene, w, h, samples=129)
    vm, pm = camera_matrices(scene, w, h)
    scene.sdf.viewport_samples = 15
    state = overlay.ViewState()
    errors, times = {}, {}
    for n in range(10):  # preview, the centre sample, seven pairs, one converged draw
        overlay_frame(overlay, scene, vm, pm, w, h, state, passes=1)
        done = state.schedule.samples_done
        if done not in times:
            times[done] = state.schedule.last_pass_seconds
            if done:
                errors[done] = np.abs(_read_accum(state) - reference.color).mean()
    assert state.schedule.converged and state.passes_drawn == 9
    assert sorted(errors) == [1, 3, 5, 7, 9, 11, 13, 15]
    # quasi-Monte Carlo error has small bumps from one pass to the next (an
    # unlucky pair near the pixel corners); over doubling pass counts it falls
    errs = [errors[k] for k in (1, 3, 7, 15)]  # after 1, 2, 4 and 8 full-quality passes
    assert all(a > b for a, b in zip(errs, errs[1:])), errors
    assert errs[-1] < 0.3 * errs[0]
    print(f"preview / full-quality one-sample pass time: {times[0] / times[1]:.3f}")
    # the preview is cheap by construction: a sixteenth of the rays (divisor
    # 4), at most 96 steps each, no shadows (timings belong to ./sdf bench)
    (pw, ph), (fw, fh) = state.target.preview_size, state.target.size
    assert pw * ph * 16 <= fw * fh * 1.05
    pw_, ph_ = state.target.preview.size
    steps = np.array(state.target.preview.stats.read().to_list(), dtype=np.float64).reshape(ph_, pw_, 4)[..., 0]
    assert steps.max() <= ext_mod("addon.blender.overlay").PREVIEW_MAX_STEPS + 8  # 96 steps + refinement


def _texture(tex, size):
    w, h = size
    return np.array(tex.read().to_list(), dtype=np.float64).reshape(h, w, 4)[::-1]


def test_later_samples_start_where_the_centre_pass_proved_them_clear(builder, ext_mod, overlay, monkeypatch):
    """The viewport's shared start: the centre pass starts from its block's
    ray and keeps each pixel's clear start, and every later pass starts its
    samples at those starts (its stats echo the start it read). Converged,
    the image equals that of the same passes traced from the camera, and the
    centre pass takes fewer steps."""
    _, size = scenes_ref.build_csg(builder)
    scene = builder.scene
    scene.render.film_transparent = True
    w, h = 160, 120
    vm, pm = camera_matrices(scene, w, h)
    scene.sdf.viewport_samples = 7
    chosen = overlay.generate_chosen
    out = {}
    for shared in (True, False):
        monkeypatch.setattr(overlay, "generate_chosen", lambda *a, **k: chosen(*a, **{**k, "shared_start": shared}))
        overlay._prepared.clear()
        state = overlay.ViewState()
        for _ in range(6):  # preview, the centre, three pairs
            overlay_frame(overlay, scene, vm, pm, w, h, state, passes=1)
        assert state.schedule.converged and state.schedule.samples_done == 7
        t = state.target
        out[shared] = (_read_accum(state), _texture(t.first.stats, t.size), _texture(t.first.textures[1], t.size),
                       _texture(t.scratch.stats, t.size))
    (c1, s1, g1, later1), (c0, s0, g0, _) = out[True], out[False]
    hit = g1[..., 0] < 1e9
    assert hit.mean() > 0.3 and (~hit).mean() > 0.1
    starts = s1[..., 3]
    assert np.all(starts[hit] > 0.0) and np.array_equal(later1[..., 3], starts)
    steps1, steps0 = (s1[..., 0] + s1[..., 1]).mean(), s0[..., 0].mean()
    hit0 = g0[..., 0] < 1e9
    away = ~scenes_ref.silhouette_band(hit0) & ~scenes_ref.depth_edges(g0[..., 0], hit0, 0.05 * size)
    diff = (c1 - c0)[..., :3][away]
    print(f"viewport shared start: centre steps {steps1:.2f} against {steps0:.2f}; away from silhouettes "
          f"({away.mean():.2f} of the pixels) colour p99 {np.percentile(np.abs(diff), 99):.4f}, "
          f"mean {np.abs(diff).mean():.2e}, signed {diff.mean():.1e}")
    # measured (llvmpipe): centre steps 6.52 against 11.06 (0.59x); away from
    # silhouettes (0.88 of the pixels) colour p99 0.0054, mean 2.9e-4, signed
    # 7.3e-5: samples stop within the unrefined hit tolerance at other points
    # (as in the bake, test_block_and_shared_starts_keep_the_image_and_save_steps)
    assert steps1 < 0.7 * steps0
    assert away.mean() > 0.8 and np.percentile(np.abs(diff), 99) <= 0.007
    assert np.abs(diff).mean() <= 4e-4 and abs(diff.mean()) <= 1.5e-4


def test_preview_is_capped_in_steps(builder, overlay):
    """Rays along a floor need hundreds of steps at full quality; the preview
    stops at its budget (96, plus the refinement's few)."""
    builder.empty("Floor", "PRIMITIVE", primitive="PLANE")
    builder.camera((0.0, -6.0, 0.6), (math.radians(86), 0, 0), width=128, height=96)
    scene = builder.scene
    scene.sdf.viewport_samples = 1
    vm, pm = camera_matrices(scene, 128, 96)
    state = overlay.ViewState()
    overlay_frame(overlay, scene, vm, pm, 128, 96, state, passes=2)
    (pw, ph), (fw, fh) = state.target.preview_size, state.target.size

    def steps(buffers, w, h):
        return np.array(buffers.stats.read().to_list(), dtype=np.float64).reshape(h, w, 4)[..., 0]

    cap = overlay.PREVIEW_MAX_STEPS
    assert steps(state.target.preview, pw, ph).max() <= cap + 8
    assert steps(state.target.first, fw, fh).max() > cap + 8, "the full-quality pass should need more"


def test_changes_reset_and_convergence_stops_redraws(builder, overlay):
    scenes_ref.build_csg(builder)
    scene = builder.scene
    scene.sdf.viewport_samples = 3
    w, h = 80, 60
    vm, pm = camera_matrices(scene, w, h)
    state = overlay.ViewState()
    overlay_frame(overlay, scene, vm, pm, w, h, state, passes=5)
    assert state.schedule.converged and not state.work_remaining
    drawn = state.passes_drawn
    overlay_frame(overlay, scene, vm, pm, w, h, state, passes=2)
    assert state.passes_drawn == drawn, "a converged viewport traced again"
    resets = state.schedule.resets
    vm2 = vm.copy()
    vm2[0, 3] += 0.05  # the view moved
    overlay_frame(overlay, scene, vm2, pm, w, h, state, passes=1)
    assert state.schedule.resets == resets + 1 and state.schedule.samples_done == 0
    overlay_frame(overlay, scene, vm2, pm, w, h, state, passes=4)
    assert state.schedule.converged
    # what accumulated after the reset is the new view's alone
    fresh = overlay.ViewState()
    overlay_frame(overlay, scene, vm2, pm, w, h, fresh, passes=5)
    np.testing.assert_array_equal(_read_accum(state), _read_accum(fresh))
    scene.objects["Lens.2 Sphere"].sdf.radius = 0.8  # an object value changed
    overlay_frame(overlay, scene, vm2, pm, w, h, state, passes=1)
    assert state.schedule.resets == resets + 2
    # so do the tracing settings and the light
    for change in (lambda: setattr(scene.sdf, "max_steps", 200), lambda: setattr(scene.sdf, "hit_threshold", 0.3),
                   lambda: setattr(scene.sdf, "max_distance", 500.0), lambda: setattr(scene.sdf, "shadows", False)):
        overlay_frame(overlay, scene, vm2, pm, w, h, state, passes=4)
        before = state.schedule.resets
        change()
        overlay_frame(overlay, scene, vm2, pm, w, h, state, passes=1)
        assert state.schedule.resets == before + 1 and state.schedule.samples_done == 0
    # the timer asks for redraws only while a shown viewport has work
    overlay.reset_states()
    st = overlay.state_for(12345)
    overlay_frame(overlay, scene, vm2, pm, w, h, st, passes=1)
    assert st.work_remaining and overlay._timer() is not None
    overlay_frame(overlay, scene, vm2, pm, w, h, st, passes=4)
    assert not st.work_remaining and overlay._timer() is None
    overlay.reset_states()


def test_a_redraw_reads_the_scene_only_after_a_change(builder, overlay):
    """The tree, the light and the programs are read and generated once per
    change: redraws of an unchanged scene reuse them (at 1,000 objects a
    read costs 11 ms and generating 50 ms), and every kind of change is seen:
    a transform, an SDF value, visibility, the frame, an algebraic object's
    custom property, a lamp."""
    lens = builder.empty("Lens", "OPERATION", location=(0.9, 1.3, 0.0), operation="INTERSECTION")
    builder.empty("Lens.1 Cylinder", "PRIMITIVE", parent=lens, primitive="CYLINDER", radius=0.7, height=1.6)
    builder.empty("Lens.2 Sphere", "PRIMITIVE", parent=lens, primitive="SPHERE", radius=0.85)
    builder.empty("Ground", "PRIMITIVE", location=(0, 0, -1.2), primitive="BOX", size=(3.2, 3.0, 0.2))
    builder.camera((5.5, -7.0, 6.5), scenes_ref.look_at((5.5, -7.0, 6.5), (0, 0, -0.3)), lens=45)
    builder.update()
    scene = builder.scene
    alg = builder.empty("Quadric", "ALGEBRAIC", location=(0, 0, 2), polynomial="x^2 + y^2 + z^2 - r", bound_radius=1.5)
    alg["r"] = 0.25
    scene.sdf.viewport_samples = 2
    w, h = 64, 48
    vm, pm = camera_matrices(scene, w, h)
    state = overlay.ViewState()
    overlay_frame(overlay, scene, vm, pm, w, h, state, passes=3)
    reads, resets = overlay.reads, state.schedule.resets
    overlay_frame(overlay, scene, vm, pm, w, h, state, passes=3)
    assert overlay.reads == reads and state.schedule.resets == resets, "an unchanged redraw read the scene"
    sun = builder.bpy.data.objects.new("Sun", builder.bpy.data.lights.new("Sun", "SUN"))
    scene.collection.objects.link(sun)
    builder.objects.append(sun)
    tree = builder.bpy.data.node_groups.new("Redraw nodes", "SDFNodeTree")
    out, ball = tree.nodes.new("SDFNodeOutput"), tree.nodes.new("SDFNodeSphere")
    tree.links.new(ball.outputs[0], out.inputs[0])
    surface = tree.nodes.new("SDFNodeAlgebraic")
    surface.polynomial, surface.bound_radius = "x^2 + y^2 + z^2 - q", 0.6
    tree["q"] = 0.1
    node_obj = builder.empty("Node user", "NODES", location=(0.0, 0.0, -2.0))
    node_obj.sdf.node_tree = tree
    overlay_frame(overlay, scene, vm, pm, w, h, state, passes=3)
    changes = [
        lambda: setattr(scene.objects["Lens.2 Sphere"], "location", (0.3, 0.0, 0.0)),
        lambda: setattr(scene.objects["Lens.2 Sphere"].sdf, "radius", 0.7),
        lambda: setattr(scene.objects["Lens.2 Sphere"], "hide_viewport", True),
        lambda: alg.__setitem__("r", 0.5),
        lambda: setattr(sun, "rotation_euler", (0.4, 0.2, 0.0)),
        lambda: scene.frame_set(scene.frame_current + 1),
        lambda: setattr(ball, "radius", 0.6),  # a node value
        lambda: tree.links.new(surface.outputs[0], out.inputs[0]),  # a link (the output now draws the surface)
        lambda: tree.__setitem__("q", 0.2),  # a name the tree's polynomial reads
    ]
    for i, change in enumerate(changes):
        reads, resets = overlay.reads, state.schedule.resets
        change()
        overlay_frame(overlay, scene, vm, pm, w, h, state, passes=1)
        assert overlay.reads == reads + 1, f"change {i} was not seen"
        if i != 5:  # the frame change alters nothing drawn
            assert state.schedule.resets == resets + 1, f"change {i} did not restart the passes"
        overlay_frame(overlay, scene, vm, pm, w, h, state, passes=2)
        assert overlay.reads == reads + 1, f"redraws after change {i} read again"
    builder.bpy.data.node_groups.remove(tree)


@pytest.mark.parametrize("preview", ["SPHERE", "RELAXED"])
def test_the_preview_pass_steps_with_its_own_method(builder, overlay, preview):
    """scene.sdf.preview_step_method: the first pass after a change steps
    with it, the full passes with step_method; the converged image is that
    of the full passes alone, whatever the preview used."""
    scenes_ref.build_csg(builder)
    scene = builder.scene
    scene.sdf.viewport_samples = 2
    w, h = 64, 48
    vm, pm = camera_matrices(scene, w, h)
    same = overlay.ViewState()
    color_same, depth_same = overlay_frame(overlay, scene, vm, pm, w, h, same, passes=4)
    assert overlay.prepare(scene, scene.view_layers[0].depsgraph).preview.step_method == "ACCELERATED"
    scene.sdf.preview_step_method = preview
    prep = overlay.prepare(scene, scene.view_layers[0].depsgraph)
    assert prep.preview.step_method == preview and prep.full.step_method == "ACCELERATED"
    state = overlay.ViewState()
    overlay_frame(overlay, scene, vm, pm, w, h, state, passes=1)
    assert state.schedule.samples_done == 0 and not state.error  # the preview pass drew
    color, depth = overlay_frame(overlay, scene, vm, pm, w, h, state, passes=3)
    assert same.schedule.converged and state.schedule.converged
    np.testing.assert_array_equal(depth, depth_same)
    np.testing.assert_array_equal(color, color_same)


def test_slow_passes_spread_over_redraws(builder, overlay):
    """With a tiny time budget a full-quality pass takes several redraws,
    shows the previous result meanwhile, and ends bit-identical."""
    scenes_ref.build_csg(builder)
    scene = builder.scene
    scene.sdf.viewport_samples = 3
    w, h = 300, 200  # 3 x 2 viewport tiles
    vm, pm = camera_matrices(scene, w, h)
    fast = overlay.ViewState()
    overlay_frame(overlay, scene, vm, pm, w, h, fast, passes=3)
    slow = overlay.ViewState()
    draws = 0
    while not slow.schedule.converged:
        overlay_frame(overlay, scene, vm, pm, w, h, slow, passes=1, budget=0.0)
        draws += 1
        assert draws < 50
    assert draws == 1 + 6 + 2 * 6  # preview, then one tile of one sample per redraw: 1 + 2 samples
    assert slow.passes_drawn == 3
    np.testing.assert_array_equal(_read_accum(slow), _read_accum(fast))
    # an edit half-way through a pass starts over cleanly
    mid = overlay.ViewState()
    overlay_frame(overlay, scene, vm, pm, w, h, mid, passes=3, budget=0.0)
    vm2 = vm.copy()
    vm2[0, 3] += 0.02
    overlay_frame(overlay, scene, vm2, pm, w, h, mid, passes=1, budget=0.0)
    assert mid.schedule.samples_done == 0 and mid.target._pending is None


def test_two_viewports_keep_their_own_state(builder, overlay):
    scenes_ref.build_csg(builder)
    scene = builder.scene
    scene.sdf.viewport_samples = 2
    vm, pm = camera_matrices(scene, 64, 48)
    vm2 = vm.copy()
    vm2[1, 3] += 0.3
    a, b = overlay.ViewState(), overlay.ViewState()
    for _ in range(3):
        overlay_frame(overlay, scene, vm, pm, 64, 48, a)
        overlay_frame(overlay, scene, vm2, pm, 64, 48, b)
    assert a.schedule.converged and b.schedule.converged
    assert a.schedule.resets == 1 and b.schedule.resets == 1


def _cube_into_ball(builder, scene):
    builder.empty("Ball", "PRIMITIVE", primitive="SPHERE", radius=1.0)
    mesh = bpy.data.meshes.new("Cube")
    s = 0.6
    verts = [(x, y, z) for x in (-s, s) for y in (-s, s) for z in (-s, s)]
    faces = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    mesh.from_pydata(verts, [], faces)
    cube = bpy.data.objects.new("Cube", mesh)
    scene.collection.objects.link(cube)
    builder.objects.append(cube)
    cube.location = (0.9, -0.2, 0.3)
    return cube, s


def _ray_nearest(vm, pm, w, h, cube, s):
    """Analytic ray-sphere and ray-box (slabs) distances per pixel."""
    origins, dirs = matrix_rays(vm, pm, w, h)
    o, d = origins.reshape(-1, 3), dirs.reshape(-1, 3)
    b = (o * d).sum(-1)
    c = (o * o).sum(-1) - 1.0
    disc = b * b - c
    t_s = np.where(disc >= 0, -b - np.sqrt(np.maximum(disc, 0)), np.inf)
    lo, hi = np.array(cube.location) - s, np.array(cube.location) + s
    with np.errstate(divide="ignore", invalid="ignore"):
        t1, t2 = (lo - o) / d, (hi - o) / d
    tn, tf = np.minimum(t1, t2).max(-1), np.maximum(t1, t2).min(-1)
    t_b = np.where((tn <= tf) & (tf > 0), np.maximum(tn, 0.0), np.inf)
    return o, d, t_s.reshape(h, w), t_b.reshape(h, w)


# Material Preview (EEVEE) is left out: GPUOffScreen.draw_view3d under EEVEE
# leaves 0 in the offscreen's depth buffer, so headless Blender cannot give
# the depth a real viewport's draw handler sees. The overlay does not read the
# shading mode; Rendered shading here is the Workbench engine's.
@pytest.mark.parametrize("shading,view", [("SOLID", "PERSP"), ("SOLID", "ORTHO"), ("SOLID", "CAMERA"),
                                          ("RENDERED", "PERSP"), ("RENDERED", "CAMERA")])
def test_mesh_intersection_line(builder, overlay, window_camera, shading, view):
    """A mesh cube pushed half into an SDF sphere, drawn by Blender in each
    shading mode and kind of view: each pixel shows whichever surface is
    nearer (an analytic ray-box / ray-sphere reference), with the nearer depth."""
    scene = builder.scene
    cube, s = _cube_into_ball(builder, scene)
    scene.sdf.viewport_samples = 1
    scene.render.engine = "BLENDER_WORKBENCH"
    window_camera.location = (2.6, -4.2, 2.2)
    window_camera.rotation_euler = scenes_ref.look_at(window_camera.location, (0.4, 0.0, 0.0))
    bpy.context.view_layer.update()
    space, region, rv3d = view3d()
    space.overlay.show_overlays = False
    space.shading.type = shading
    if shading == "SOLID":
        space.shading.light = "FLAT"
        space.shading.color_type = "SINGLE"
        space.shading.single_color = (1.0, 0.0, 0.0)
        space.shading.background_type = "VIEWPORT"
        space.shading.background_color = (0.0, 0.0, 1.0)
    rv3d.view_perspective = view
    rv3d.view_location = (0.4, 0.0, 0.0)
    rv3d.view_distance = 5.0
    rv3d.view_rotation = Quaternion((0.85, 0.45, 0.12, 0.22)).normalized()
    rv3d.view_camera_zoom = 0.0
    rv3d.view_camera_offset = (0.0, 0.0)
    rv3d.update()
    vm, pm = to_np(rv3d.view_matrix), to_np(rv3d.window_matrix)
    w, h = 200, 120
    try:
        mesh_only = overlay_frame(overlay, scene, vm, pm, w, h, overlay.ViewState(), passes=1, meshes=True,
                                  space=space, region=region, sdf=False)[0]
        sdf_only = overlay_frame(overlay, scene, vm, pm, w, h, overlay.ViewState(), passes=2)[0]
        state = overlay.ViewState()
        color, depth = overlay_frame(overlay, scene, vm, pm, w, h, state, passes=2, meshes=True, space=space,
                                     region=region)
    finally:
        space.overlay.show_overlays = True
        space.shading.type = "SOLID"
    assert not state.error
    o, d, t_s, t_b = _ray_nearest(vm, pm, w, h, cube, s)
    sdf_front, mesh_front = t_s < t_b, t_b < t_s
    band = scenes_ref.silhouette_band(sdf_front) | scenes_ref.silhouette_band(mesh_front)
    assert sdf_front[~band].sum() > 500 and mesh_front[~band].sum() > 500
    # SDF pixels are the SDF's own composite; mesh pixels are Blender's drawing
    sdf_px = sdf_front & ~band
    assert np.abs(color - sdf_only)[sdf_px].max() <= 1.0 / 255  # measured: 0, in every mode and view
    mesh_px = mesh_front & ~band
    assert np.median(np.abs(color - mesh_only)[mesh_px][:, :3]) <= 1.0 / 255  # measured: 0
    assert np.mean(np.abs(color - sdf_only)[mesh_px & (t_s < np.inf)][:, :3]) > 0.05
    if shading == "SOLID":
        red = (color[..., 0] > 0.6) & (color[..., 1] < 0.2) & (color[..., 2] < 0.2)
        assert np.mean(red[mesh_px]) > 0.99
    # the depth buffer holds the nearer surface
    nearest = np.minimum(t_s, t_b)
    hit = np.isfinite(nearest) & ~band
    p = o.reshape(h, w, 3) + d.reshape(h, w, 3) * np.where(np.isfinite(nearest), nearest, 0)[..., None]
    ref_planar = planar_from_view(vm, p)
    got_planar = window_to_planar(depth, pm)
    assert np.percentile(np.abs(got_planar - ref_planar)[hit], 99) < 6e-4  # measured: at most 1.7e-4


def test_shader_failure_is_reported_once(builder, overlay, monkeypatch, ext_mod, capfd):
    builder.empty("Ball", "PRIMITIVE", primitive="SPHERE")
    builder.camera((0, -6, 0), (math.radians(90), 0, 0))
    scene = builder.scene
    codegen = ext_mod("addon.core.codegen")
    real = codegen.generate

    def broken(tree, entry="trace", shadows=False, **kwargs):
        p = real(tree, entry, shadows, **kwargs)
        p.fragment_source = p.fragment_source.replace("float map(vec3 p)\n{", "float map(vec3 p)\n{\n  this is not glsl;")
        p.key = "broken-" + p.key
        return p

    monkeypatch.setattr(overlay, "generate", broken)
    vm, pm = camera_matrices(scene, 64, 48)
    renderer = ext_mod("addon.gpu.renderer").get_renderer()
    state = overlay.ViewState()
    capfd.readouterr()
    compiles = renderer.compile_count
    color, depth = overlay_frame(overlay, scene, vm, pm, 64, 48, state, passes=3)
    assert "failed to compile" in state.error and "see console" not in state.error
    assert not state.work_remaining
    assert np.all(depth == 1.0) and np.all(color == 0.0), "a failed shader must draw nothing"
    overlay_frame(overlay, scene, vm, pm, 64, 48, state, passes=3)
    assert renderer.compile_count == compiles + 1, "a known failure was compiled again"
    log = "".join(capfd.readouterr())
    assert log.count("pyGPU_Shader") == 1 and "Traceback" not in log
    monkeypatch.setattr(overlay, "generate", real)
    overlay.reset_states()  # what reloading the fixed add-on does
    color, depth = overlay_frame(overlay, scene, vm, pm, 64, 48, state, passes=2)
    assert state.error == "" and (depth < 1.0).mean() > 0.05, "the fixed scene draws again"


def test_an_oversized_shader_names_the_limit(ext_mod):
    """A compile failure of a huge generated shader says what to do, not
    Blender's "see console"."""
    renderer_mod = ext_mod("addon.gpu.renderer")
    codegen = ext_mod("addon.core.codegen")
    ir = ext_mod("addon.core.ir")
    program = codegen.generate(ir.SceneTree([ir.Primitive("s", "SPHERE", np.eye(4))]))
    raw = Exception("Shader Compile Error, see console for more details")
    small = renderer_mod.compile_failure_message(program, raw)
    assert small.startswith("SDF shader failed to compile (") and "KiB of GLSL): Shader Compile Error" in small
    program.fragment_source += "//" + "x" * renderer_mod.LARGE_SOURCE_BYTES
    big = renderer_mod.compile_failure_message(program, raw)
    assert "more than this GPU driver's compiler accepts" in big and "fewer SDF objects" in big
    assert "see console" not in small + big


@pytest.mark.parametrize("size", [(1, 1), (7680, 4320)])
def test_extreme_viewport_sizes(builder, overlay, size):
    builder.empty("Ball", "PRIMITIVE", primitive="SPHERE")
    builder.camera((0, -6, 0), (math.radians(90), 0, 0))
    scene = builder.scene
    scene.sdf.viewport_samples = 1
    w, h = size
    vm, pm = camera_matrices(scene, w, h)
    state = overlay.ViewState()
    import gpu
    off = gpu.types.GPUOffScreen(w, h)
    try:
        for _ in range(2):
            with off.bind():
                gpu.state.active_framebuffer_get().clear(color=(0, 0, 0, 0), depth=1.0)
                overlay.draw_view(scene, vm, pm, w, h, state, budget=float("inf"))
        with off.bind():
            fb = gpu.state.active_framebuffer_get()
            centre = np.array(fb.read_color(w // 2, h // 2, 1, 1, 4, 0, "FLOAT").to_list()).ravel()
    finally:
        off.free()
    assert not state.error and state.schedule.converged
    assert state.target.size[0] * state.target.size[1] <= 3840 * 2160
    assert state.target.preview_size[0] * state.target.preview_size[1] <= 640 * 360 * 1.01  # the preview's cap
    assert centre[3] > 0.99  # the sphere covers the centre


def test_the_screenshot_composite_covers_the_whole_region(builder, overlay):
    """docs/viewport.png's path (tools/bench.py composited_shot): a floor
    seen from above, drawn by Blender with its overlays, then the SDF result
    composited over it, has the floor in every pixel. Blender's drawing of
    the scene camera, seen from itself, left a 1-pixel black column down the
    right edge of docs/viewport.png (its frame along the view's border)."""
    import importlib.util
    import os

    spec = importlib.util.spec_from_file_location(
        "sdf_bench", os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "tools", "bench.py"))
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    # the plane is infinite: its empty (whose axes Blender draws) sits out of view
    builder.empty("Floor", "PRIMITIVE", location=(60.0, 60.0, 0.0), primitive="PLANE", specular=0.0)
    space, region, rv3d = view3d()
    rv3d.view_perspective = "PERSP"  # as the bench's screen has it (a camera view draws no camera frame)
    # the camera's own frame at the region's aspect: seen from it, along the view's border
    builder.camera((0.3, -0.2, 6.0), (0.05, 0.0, 0.0), lens=35, width=region.width, height=region.height)
    scene = builder.scene
    scene.sdf.viewport_samples = 1
    builder.update()
    space.shading.type = "SOLID"
    space.shading.light, space.shading.color_type, space.shading.background_type = "STUDIO", "MATERIAL", "WORLD"
    space.overlay.show_overlays = True
    from mathutils import Matrix

    vm, pm = (Matrix(m.tolist()) for m in camera_matrices(scene, region.width, region.height))
    pixels = bench.composited_shot(overlay, scene, space, region, vm, pm, overlay.ViewState())
    assert pixels.shape[:2] == (region.height, region.width)
    dark = pixels[..., :3].max(axis=-1) < 0.2
    print("region", region.width, region.height, "dark pixels", dark.sum(), "by column", np.where(dark.any(axis=0))[0][:5])
    assert dark.sum() == 0


def test_value_edits_patch_the_last_read_and_draw_what_a_fresh_read_draws(builder, overlay):
    """300 balls (the data evaluator): moving one and resizing another
    patches the last read (no scene read, the groups' boxes grown), and the
    viewport then draws what a fresh read draws; a structural edit (a
    primitive's shape, a new parent), a colour, and a move of a ball a
    collection instance also draws still read the scene afresh."""
    for i in range(300):
        builder.empty(f"Patch ball {i:03d}", "PRIMITIVE", location=(1.2 * (i % 20) - 12.0, 1.2 * (i // 20) - 9.0, 0.0),
                      primitive="SPHERE", radius=0.4)
    builder.camera((0.0, -18.0, 14.0), scenes_ref.look_at((0.0, -18.0, 14.0), (0, 0, 0)), lens=35, width=96, height=72)
    builder.update()
    scene = builder.scene
    scene.sdf.viewport_samples = 1
    vm, pm = camera_matrices(scene, 96, 72)
    with bpy.context.temp_override(scene=scene, view_layer=scene.view_layers[0]):
        _, before = overlay_frame(overlay, scene, vm, pm, 96, 72, overlay.ViewState(), passes=2)
        assert overlay.prepare(scene, overlay.read_scene.depsgraph_for(scene)).full.variant == "data"
        moved, grown = builder.objects[37], builder.objects[150]
        moved.location = (3.0, 4.0, 2.5)  # out of its group, far
        grown.sdf.radius = 1.1
        reads, patches = overlay.reads, overlay.patches
        _, patched = overlay_frame(overlay, scene, vm, pm, 96, 72, overlay.ViewState(), passes=2)
        assert (overlay.reads, overlay.patches) == (reads, patches + 1)
        overlay._changed()  # anything else changed: the next redraw reads the scene
        _, fresh = overlay_frame(overlay, scene, vm, pm, 96, 72, overlay.ViewState(), passes=2)
        assert overlay.reads == reads + 1
        assert (np.abs(patched - before) > 1e-3).sum() > 30  # the edit shows (measured 42 pixels)
        np.testing.assert_allclose(patched, fresh, atol=1e-6)
        # a ball also drawn by a collection instance: its copy would keep the old place
        coll = bpy.data.collections.new("Patch shown and instanced")
        scene.collection.children.link(coll)
        coll.objects.link(builder.objects[9])
        inst = builder.empty("Patch instancer", "NONE", location=(0.0, 0.0, 3.0))
        inst.instance_type, inst.instance_collection = "COLLECTION", coll
        overlay_frame(overlay, scene, vm, pm, 96, 72, overlay.ViewState())
        for edit in (lambda: setattr(builder.objects[9], "location", (2.0, 2.0, 1.0)),
                     lambda: setattr(builder.objects[5].sdf, "primitive", "BOX"),
                     lambda: setattr(builder.objects[6].sdf, "color", (1.0, 0.0, 0.0)),
                     lambda: setattr(builder.objects[7], "parent", builder.objects[8])):
            edit()
            reads = overlay.reads
            overlay_frame(overlay, scene, vm, pm, 96, 72, overlay.ViewState())
            assert overlay.reads == reads + 1
        bpy.data.collections.remove(coll)
