# SPDX-License-Identifier: GPL-3.0-or-later
"""Renderer plumbing: read-back layout, tiling, shader cache, compile counts."""
from __future__ import annotations

import math

import numpy as np
import pytest

import reference as ref
import scenes_ref


def _ball_scene(builder, x=0.0):
    builder.empty("Ball", "PRIMITIVE", location=(x, 0, 0), primitive="SPHERE", radius=1.0)
    builder.empty("Floor", "PRIMITIVE", location=(0, 0, -1), primitive="PLANE")
    builder.camera((0, -6, 1), (math.radians(80), 0, 0), width=96, height=64)


def test_readback_matches_to_list(ext_mod):
    import gpu

    ext_mod("addon.gpu.context").ensure_gpu()
    buffer_to_array = ext_mod("addon.gpu.readback").buffer_to_array
    w, h = 7, 5
    ref = np.arange(h * w * 4, dtype=np.float32).reshape(h, w, 4) / 10.0
    tex = gpu.types.GPUTexture((w, h), format="RGBA32F", data=gpu.types.Buffer("FLOAT", h * w * 4, ref.ravel().tolist()))
    fb = gpu.types.GPUFrameBuffer(color_slots=(tex,))
    with fb.bind():
        buf = fb.read_color(0, 0, w, h, 4, 0, "FLOAT")
    slow = np.array(buf.to_list(), dtype=np.float32).reshape(h, w, 4)
    np.testing.assert_array_equal(slow, ref)
    np.testing.assert_array_equal(buffer_to_array(buf, h, w, 4), ref)


def test_tiled_equals_untiled(builder, ext_mod):
    _ball_scene(builder)
    builder.scene.sdf.samples = 3
    render_scene = ext_mod("addon.blender.bake").render_scene
    builder.scene.sdf.tile_size = 4096
    whole, _ = render_scene(builder.scene)
    builder.scene.sdf.tile_size = 23  # 23-pixel tiles: ragged edges on a 96x64 frame
    tiled, _ = render_scene(builder.scene)
    for a, b in ((whole.color, tiled.color), (whole.depth, tiled.depth), (whole.normal, tiled.normal), (whole.steps, tiled.steps)):
        np.testing.assert_array_equal(a, b)
    assert (whole.depth < 1e9).mean() > 0.3


def test_samples_split_over_draws_equal_one_draw(builder, ext_mod, monkeypatch):
    """A bake whose samples take several draws per tile (each draw traces
    the pixel centre again for its late starts, counting its colour only in
    the draw of sample 0) renders what one draw of all samples renders, to
    the rounding of the sums."""
    _ball_scene(builder)
    builder.scene.sdf.samples = 5
    renderer = ext_mod("addon.gpu.renderer")
    render_scene = ext_mod("addon.blender.bake").render_scene
    whole, _ = render_scene(builder.scene)
    monkeypatch.setattr(renderer, "RAYS_PER_DRAW", 96 * 64 * 2)  # draws of 2, 2 and 1 samples
    assert renderer.samples_per_draw(96 * 64, 5) == 2
    split, _ = render_scene(builder.scene)
    assert (whole.depth < 1e9).mean() > 0.3
    np.testing.assert_array_equal(whole.depth, split.depth)
    np.testing.assert_allclose(split.color, whole.color, atol=2e-6)


def test_tiles_cover_the_image_once(ext_mod):
    tiles = ext_mod("addon.gpu.renderer").tiles
    cover = np.zeros((37, 53), int)
    for x, y, w, h in tiles(53, 37, 16):
        cover[y:y + h, x:x + w] += 1
    assert np.all(cover == 1)


def _render_variant(ext_mod, scene, variant, cull=True, samples=2, **options):
    rs = ext_mod("addon.blender.read_scene")
    codegen = ext_mod("addon.core.codegen")
    rebase = ext_mod("addon.core.rebase")
    dg = rs.depsgraph_for(scene)
    w, h = rs.render_size(scene, None, None)
    tree = rs.read_tree(scene, dg, for_render=True)
    view = rs.camera_view(scene, dg, w, h)
    view.focus = rebase.focus_on_content(view.cam_to_world, tree.roots)  # as a bake does
    program = codegen.generate(tree, values=variant, shadows=scene.sdf.shadows, step_method=scene.sdf.step_method,
                               cull=cull, origin=view.origin, **options)
    return ext_mod("addon.gpu.renderer").get_renderer().render(
        program, view, rs.trace_settings(scene), rs.lighting(scene, dg), samples=samples)


def _many_primitives(builder, count=24):
    rng = np.random.default_rng(5)
    shapes = ["SPHERE", "BOX", "TORUS", "CYLINDER", "CAPSULE"]
    objs = []
    for i in range(count):
        objs.append(builder.empty(f"P{i:02d}", "PRIMITIVE", location=(*rng.uniform(-5, 5, 2), rng.uniform(0.3, 1.5)),
                                  rotation=tuple(rng.uniform(0, 3, 3)), primitive=shapes[i % 5], radius=0.35,
                                  size=(0.3, 0.25, 0.35), minor_radius=0.1, height=0.6))
    objs.append(builder.empty("Floor", "PRIMITIVE", primitive="PLANE"))
    builder.camera((0, -12, 7), (math.radians(58), 0, 0), width=128, height=96)
    builder.scene.sdf.shadows = True
    builder.update()
    return objs


@pytest.mark.parametrize("variant", ["uniform", "constant", "data"])
def test_culling_keeps_the_image(builder, ext_mod, variant):
    """Twenty-four primitives of every bounded kind over a floor, shadows
    on, rigid placements (the fields are true distances): the culled image is
    the unculled one, bit for bit, and meets the bars against the float64
    reference (measured: mismatch outside the silhouette band 0, depth p99
    5.2e-5 of the scene's size, normal p99 0.08 degrees). Forty-eight took
    twice as long to compile on llvmpipe."""
    from test_accuracy import compare

    objs = _many_primitives(builder)
    tree = ref.Op("UNION", [scenes_ref.prim(o) for o in objs])
    culled = _render_variant(ext_mod, builder.scene, variant, cull=True, samples=1)
    plain = _render_variant(ext_mod, builder.scene, variant, cull=False, samples=1)
    mc, mp = (compare(builder.scene, tree, 10.0, r) for r in (culled, plain))
    print(variant, {k: v for k, v in mc.items() if not k.startswith("ref_")},
          {k: v for k, v in mp.items() if not k.startswith("ref_")})
    for a, b in ((culled.color, plain.color), (culled.depth, plain.depth), (culled.normal, plain.normal),
                 (culled.steps, plain.steps)):
        np.testing.assert_array_equal(a, b)
    assert mp["hit_fraction"] > 0.5 and mc["compared"] > 5000
    assert mc["mismatch"] <= 5e-4 and mc["depth_p99"] <= 1.5e-4 and mc["normal_p99"] <= 0.25
    assert mc["inside_px"] <= 1.1e-4 and mc["past_px"] <= 5e-4


def test_the_evaluators_render_the_same_image(builder, ext_mod):
    """The data-driven evaluator combines the same bounds in the same order
    as the generated program (measured: depth, normals and colour equal to
    float32 rounding, 1e-6 or better; steps identical)."""
    _many_primitives(builder)
    constant = _render_variant(ext_mod, builder.scene, "constant", cull=True, samples=1)
    data = _render_variant(ext_mod, builder.scene, "data", cull=True, samples=1)
    hit = constant.depth < 1e9
    assert hit.mean() > 0.5 and np.array_equal(hit, data.depth < 1e9)
    np.testing.assert_allclose(data.depth[hit], constant.depth[hit], rtol=3e-6)
    np.testing.assert_allclose(data.normal, constant.normal, atol=3e-5)
    np.testing.assert_allclose(data.color, constant.color, atol=3e-5)
    assert (data.steps != constant.steps).mean() <= 1e-3


def test_a_large_scene_bakes_with_the_data_evaluator(builder, ext_mod):
    """300 spheres seen from above at 96x72: the cost model picks the
    data-driven evaluator (no generated map to compile), and the image meets
    the accuracy bars against the balls' exact roots (measured: mismatch 0,
    depth p99 2.2e-5 of the scene's size, normal p99 0.13 degrees)."""
    from test_accuracy import compare

    objs = []
    for i in range(300):
        objs.append(builder.empty(f"S{i:03d}", "PRIMITIVE", location=(0.6 * (i % 20) - 5.7, 0.6 * (i // 20) - 4.2, 0.0),
                                  primitive="SPHERE", radius=0.25))
    builder.camera((0, -3, 12), (math.radians(15), 0, 0), width=96, height=72)
    builder.update()
    res, _ = ext_mod("addon.blender.bake").render_scene(builder.scene, samples=1)
    assert res.variant == "data"
    m = compare(builder.scene, ref.Op("UNION", [scenes_ref.prim(o) for o in objs]), 10.0, res)
    print({k: v for k, v in m.items() if not k.startswith("ref_")})
    assert m["hit_fraction"] > 0.5 and m["compared"] > 900
    assert m["mismatch"] <= 5e-4 and m["depth_p99"] <= 7e-5 and m["normal_p99"] <= 0.4 and m["inside_px"] <= 1e-5


def test_the_culling_setting_reaches_the_bake(builder, ext_mod):
    """scene.sdf.culling compiles the culled program for a large union, and
    its bake is the unculled one bit for bit."""
    for i in range(20):
        builder.empty(f"B{i:02d}", "PRIMITIVE", location=(1.2 * (i % 5) - 2.4, 1.2 * (i // 5) - 1.8, 0.0),
                      primitive="SPHERE", radius=0.5)
    builder.camera((0, -9, 6), (math.radians(56), 0, 0), width=64, height=48)
    render_scene = ext_mod("addon.blender.bake").render_scene
    renderer = ext_mod("addon.gpu.renderer").get_renderer()
    plain, _ = render_scene(builder.scene, samples=1)
    n = renderer.compile_count
    builder.scene.sdf.culling = True
    culled, _ = render_scene(builder.scene, samples=1)
    assert renderer.compile_count == n + 1, "the culled program is another program"
    assert (plain.depth < 1e9).mean() > 0.2
    np.testing.assert_array_equal(culled.depth, plain.depth)
    np.testing.assert_array_equal(culled.color, plain.color)


def test_bakes_fold_the_values_and_render_the_same_image(builder, ext_mod):
    """A bake compiles the constant-folded variant: once per set of values,
    and its image equals the uniform variant's of the same structure (float32
    values either way)."""
    _ball_scene(builder)
    renderer = ext_mod("addon.gpu.renderer").get_renderer()
    render_scene = ext_mod("addon.blender.bake").render_scene
    builder.scene.sdf.samples = 2
    baked, _ = render_scene(builder.scene)
    uniform = _render_variant(ext_mod, builder.scene, "uniform", shared_start=True)
    n = renderer.compile_count
    render_scene(builder.scene)
    assert renderer.compile_count == n, "the same values compiled again"
    hit = baked.depth < 1e9
    assert hit.mean() > 0.3 and np.array_equal(hit, uniform.depth < 1e9)
    # the bake also folds its camera and settings (frame), which the
    # compiler rounds differently: measured depth 8.8e-5 relative (3 %
    # of the hit tolerance there), normal 1.2e-4, colour 7.9e-5
    np.testing.assert_allclose(baked.depth[hit], uniform.depth[hit], rtol=1.5e-4)
    np.testing.assert_allclose(baked.normal, uniform.normal, atol=2e-4)
    np.testing.assert_allclose(baked.color, uniform.color, atol=1.5e-4)
    builder.scene.objects["Ball"].location.x = 0.8
    moved, _ = render_scene(builder.scene)
    assert renderer.compile_count == n + 1
    assert (np.abs(moved.depth - baked.depth) > 1e-3).mean() > 0.05


def test_block_and_shared_starts_keep_the_image_and_save_steps(builder, ext_mod):
    """The bakes' tracer (a ray per 4x4 block first; pixel rays start where
    their block is proven clear, samples where their pixel is) keeps the
    oracle's accuracy bars and never lands inside a solid or past the first
    root, silhouettes included, in fewer evaluations than rays that all start
    at the camera; colour is unbiased away from silhouettes."""
    from test_accuracy import compare

    tree, size = scenes_ref.build_csg(builder)
    scene = builder.scene
    scene.sdf.samples = 4
    plain = _render_variant(ext_mod, scene, "constant", samples=4)
    shared, problems = ext_mod("addon.blender.bake").render_scene(scene)
    assert problems == []
    m = compare(scene, tree, size, shared)
    # measured (llvmpipe): mismatch 0, depth p99 2.7e-5 of the scene size,
    # normal p99 0.17 degrees, deepest inside 4.6e-5 px, past 2.0e-4 px;
    # steps 7.6 against 11.4 (0.66x)
    assert m["mismatch"] <= 5e-4 and m["depth_p99"] <= 7.5e-5 and m["normal_p99"] <= 0.55
    assert m["inside_px"] <= 1.1e-4 and m["past_px"] <= 5e-4
    assert shared.mean_steps() <= 0.7 * plain.mean_steps()
    away = ~scenes_ref.silhouette_band(m["ref_hit"]) & ~scenes_ref.depth_edges(m["ref_depth"], m["ref_hit"], 0.05 * size)
    diff = (shared.color - plain.color)[away]
    # the jittered samples stop within the (unrefined) hit tolerance at other
    # points, which moves the normal stencil across creases: measured p99
    # 0.0026, mean 1.4e-4, signed mean 3.9e-5 (no bias), worst 0.14 at a crease
    assert away.mean() > 0.8 and np.percentile(np.abs(diff), 99) <= 0.004
    assert np.abs(diff).mean() <= 3e-4 and abs(diff.mean()) <= 1e-4



@pytest.mark.parametrize("shared_start", [False, True])
def test_one_inlined_copy_of_the_tracer_draws_what_two_draw(builder, ext_mod, monkeypatch, shared_start):
    """The viewport's and small bakes' programs trace every sample with one
    inlined copy of the tracer (codegen.first_apart): the same image, depth,
    normals, step counts and block starts as two copies, over draws that
    hold sample 0 and draws that do not, with shadows."""
    scenes_ref.build_csg(builder)
    scene = builder.scene
    scene.sdf.shadows = True
    renderer_mod = ext_mod("addon.gpu.renderer")
    w, h = ext_mod("addon.blender.read_scene").render_size(scene, None, None)
    monkeypatch.setattr(renderer_mod, "RAYS_PER_DRAW", 2 * w * h)  # 5 samples: draws of 2, 2 and 1
    one, two = (_render_variant(ext_mod, scene, "constant", samples=5, shared_start=shared_start, first_apart=apart)
                for apart in (False, True))
    assert (one.depth < 1e9).mean() > 0.3 and (one.steps > 1).mean() > 0.5
    for name in ("color", "depth", "normal", "steps"):
        np.testing.assert_array_equal(getattr(one, name), getattr(two, name), err_msg=name)

def test_a_program_folded_for_one_view_refuses_another(builder, ext_mod):
    """A bake's program carries its camera and settings as constants: drawn
    for another view or budget it refuses instead of drawing the wrong
    picture; the same view in other tiles and sample counts draws."""
    _ball_scene(builder)
    rs, codegen = ext_mod("addon.blender.read_scene"), ext_mod("addon.core.codegen")
    frame = ext_mod("addon.core.frame")
    renderer = ext_mod("addon.gpu.renderer").get_renderer()
    scene = builder.scene
    dg = rs.depsgraph_for(scene)
    view, trace, light = rs.camera_view(scene, dg, 96, 64), rs.trace_settings(scene), rs.lighting(scene, dg)
    program = codegen.generate(rs.read_tree(scene, dg, for_render=True), values="constant",
                               frame=frame.pack_frame(view, trace, light), origin=view.origin)
    res = renderer.render(program, view, trace, light, samples=3, tile_size=32)
    assert (res.depth < 1e9).mean() > 0.3
    for other in (rs.camera_view(scene, dg, 48, 32), view):
        bad_trace = frame.TraceSettings(trace.max_steps + 1, trace.hit_threshold, trace.max_distance)
        with pytest.raises(ValueError, match="another camera"):
            renderer.render(program, other, trace if other is not view else bad_trace, light)


def test_empty_scene_renders_background(builder, ext_mod):
    builder.camera((0, -6, 0), (math.radians(90), 0, 0), width=32, height=24)
    res, problems = ext_mod("addon.blender.bake").render_scene(builder.scene)
    assert problems == []
    # one evaluation per pixel and a sixteenth of its block's
    assert np.all(res.depth == 1e10) and np.all(res.steps == 1) and res.mean_steps() == 1 + 1 / 16
    assert np.all(res.color[..., 3] == 1.0) and res.color[..., :3].min() > 0.0  # sky


def test_culling_keeps_the_image_of_a_union_of_every_kind_of_member(builder, ext_mod):
    """A culled union whose members are not all primitives: an intersection,
    a soft union, an algebraic surface, a Mandelbulb and coloured
    primitives, twenty in all. Culling skips only what cannot lower the
    union, so albedo, depth, normals and steps equal the unculled image's,
    bit for bit, and the shaded colour to float32 rounding."""
    rng = np.random.default_rng(11)
    top = builder.empty("All", "OPERATION", operation="UNION")
    cut = builder.empty("Cut", "OPERATION", location=(-3.0, 0.0, 0.6), operation="INTERSECTION", parent=top,
                        color=(0.9, 0.2, 0.1))
    builder.empty("Cut box", "PRIMITIVE", primitive="BOX", size=(0.6, 0.6, 0.6), parent=cut)
    builder.empty("Cut ball", "PRIMITIVE", primitive="SPHERE", radius=0.8, parent=cut)
    soft = builder.empty("Soft", "OPERATION", location=(-1.0, 0.0, 0.6), operation="UNION", blend=0.3, parent=top,
                         color=(0.1, 0.8, 0.2))
    builder.empty("Soft a", "PRIMITIVE", location=(-0.3, 0, 0), primitive="SPHERE", radius=0.4, parent=soft)
    builder.empty("Soft b", "PRIMITIVE", location=(0.3, 0, 0), primitive="BOX", size=(0.3, 0.3, 0.3), parent=soft,
                  color=(0.2, 0.3, 0.9))
    builder.empty("Quartic", "ALGEBRAIC", location=(1.0, 0.0, 0.7), parent=top,
                  polynomial="x^4 + y^4 + z^4 - 0.2", bound_radius=1.0, mode="SOLID")
    builder.empty("Bulb", "FRACTAL", location=(3.0, 0.0, 0.7), scale=(0.5, 0.5, 0.5), parent=top, iterations=6)
    for i in range(16):
        builder.empty(f"Dot{i:02d}", "PRIMITIVE", location=(*rng.uniform(-4.5, 4.5, 2), rng.uniform(0.2, 1.6)),
                      primitive="SPHERE", radius=0.25, parent=top, color=tuple(rng.uniform(0.1, 0.9, 3)))
    builder.empty("Floor", "PRIMITIVE", location=(0, 0, -0.2), primitive="PLANE")
    builder.camera((0, -9, 3.5), (math.radians(72), 0, 0), width=96, height=64)
    builder.update()
    culled = _render_variant(ext_mod, builder.scene, "constant", cull=True, samples=1, albedo_out=True)
    plain = _render_variant(ext_mod, builder.scene, "constant", cull=False, samples=1, albedo_out=True)
    assert (plain.depth < 1e9).mean() > 0.5 and len(np.unique(plain.albedo.reshape(-1, 3), axis=0)) > 10
    for a, b in ((culled.albedo, plain.albedo), (culled.depth, plain.depth), (culled.normal, plain.normal),
                 (culled.steps, plain.steps)):
        np.testing.assert_array_equal(a, b)
    # the shadow rays' soft-shadow minimum folds the members in another order: float32 rounding (measured
    # 2.4e-7 at most, in 1.2 % of the values)
    np.testing.assert_allclose(culled.color, plain.color, rtol=0, atol=1e-6)


def test_software_renderers_read_uniform_values_from_a_private_copy(builder, ext_mod):
    """renderer.software_renderer tells the CPU rasterisers from GPU drivers
    by name, and on this machine's llvmpipe the renderer takes the private
    copy (codegen.with_private_values) and draws what the constant program
    draws."""
    import gpu

    r = ext_mod("addon.gpu.renderer")
    assert r.software_renderer("llvmpipe (LLVM 15.0.6, 256 bits)") and r.software_renderer("SwiftShader Device")
    assert not r.software_renderer("NVIDIA GeForce RTX 4090/PCIe/SSE2") and not r.software_renderer("AMD Radeon Pro")
    assert r.software_renderer(gpu.platform.renderer_get())
    builder.empty("Ball", "PRIMITIVE", location=(0.0, 0.0, 0.5), primitive="SPHERE", radius=0.7)
    builder.empty("Floor", "PRIMITIVE", primitive="PLANE")
    builder.camera((0, -6, 3), (math.radians(65), 0, 0), width=48, height=36)
    uniform = _render_variant(ext_mod, builder.scene, "uniform", samples=1)
    constant = _render_variant(ext_mod, builder.scene, "constant", samples=1)
    assert r.get_renderer()._software is True
    hit = constant.depth < 1e9
    assert hit.mean() > 0.3 and np.array_equal(hit, uniform.depth < 1e9)
    np.testing.assert_allclose(uniform.depth[hit], constant.depth[hit], rtol=3e-6)
    np.testing.assert_allclose(uniform.normal, constant.normal, atol=3e-5)
