# SPDX-License-Identifier: GPL-3.0-or-later
"""The SDF render engine: F12 and Render Animation through Blender's own
render operator, the passes the compositor reads, the output settings, and
the Rendered viewport through the overlay's renderer."""
from __future__ import annotations

import math
import types
import os

import bpy
import numpy as np
import OpenImageIO as oiio
import pytest

import reference as ref

RADIUS = 1.0
CENTRE = np.array([-0.8, 0.0, 0.5])  # upper left of the frame: a flipped or mirrored pass misses it
COLOUR = (0.8, 0.25, 0.1)


def _ball(b, width=96, height=64):
    ball = b.empty("Ball", "PRIMITIVE", location=tuple(CENTRE), primitive="SPHERE", radius=RADIUS)
    ball.sdf.color = COLOUR
    cam = b.camera((0.0, -6.0, 0.0), (math.radians(90), 0, 0), width=width, height=height)
    scene = b.scene
    scene.render.engine = "SDF_RENDER"
    scene.render.film_transparent = True
    scene.sdf.samples = 1
    b.update()
    return cam


def _multilayer(scene, path):
    ims = scene.render.image_settings
    if hasattr(ims, "media_type"):  # Blender 5.0
        ims.media_type = "MULTI_LAYER_IMAGE"
    else:
        ims.file_format = "OPEN_EXR_MULTILAYER"
    ims.color_depth = "32"
    scene.render.filepath = str(path)


def _layers(path) -> dict[str, np.ndarray]:
    """Each pass of a multilayer EXR by name ('Combined', 'Depth', ...),
    rows top to bottom, channels in the pass's order (R G B A, X Y Z).
    Blender 5.0 writes a part per pass, 4.5 one part of 'Layer.Pass.C'
    channels."""
    groups: dict[str, list[tuple[str, np.ndarray]]] = {}
    inp = oiio.ImageInput.open(str(path))
    try:
        index = 0
        while inp.seek_subimage(index, 0):
            spec = inp.spec()
            pixels = np.asarray(inp.read_image(index, 0, 0, spec.nchannels, oiio.FLOAT)).reshape(
                spec.height, spec.width, spec.nchannels)
            for i, channel in enumerate(spec.channelnames):
                _, name, c = channel.rsplit(".", 2)
                groups.setdefault(name, []).append((c, pixels[..., i]))
            index += 1
    finally:
        inp.close()
    order = "RGBAXYZ"
    return {name: np.stack([p for _, p in sorted(chans, key=lambda cp: order.index(cp[0]))], axis=-1)
            for name, chans in groups.items()}


def _sphere_hits(cam, width, height):
    """Analytic ray-sphere hits of the pixel-centre rays: planar depth,
    normal, and a mask of pixels whose ray clearly hits (or clearly misses)."""
    origins, dirs = ref.camera_rays(np.array(cam.matrix_world), width, height, lens_mm=cam.data.lens,
                                    sensor_width=cam.data.sensor_width)
    oc = origins - CENTRE
    b = (oc * dirs).sum(-1)
    disc = b * b - ((oc * oc).sum(-1) - RADIUS ** 2)
    t = -b - np.sqrt(np.maximum(disc, 0.0))
    points = origins + t[..., None] * dirs
    depth = ref.planar_depth(np.array(cam.matrix_world), points.reshape(-1, 3)).reshape(height, width)
    normal = (points - CENTRE) / RADIUS
    # half a pixel's worth of discriminant either side of the silhouette is left out
    margin = 0.05 * RADIUS
    return depth, normal, disc > margin, disc < -margin


def test_f12_hands_the_compositor_every_pass(builder, ext_mod, tmp_path):
    """Combined, Depth, Normal, the albedo (DiffCol) and SDF Steps, against
    the analytic sphere: right place (not flipped), right values; and
    Combined is the bake's own image, pixel for pixel (one renderer)."""
    cam = _ball(builder)
    scene = builder.scene
    layer = scene.view_layers[0]
    layer.use_pass_z = layer.use_pass_normal = layer.use_pass_diffuse_color = True
    layer.sdf.use_pass_steps = True
    _multilayer(scene, tmp_path / "still.exr")
    assert bpy.ops.render.render(write_still=True, scene=scene.name) == {"FINISHED"}
    passes = _layers(tmp_path / "still.exr")
    assert sorted(passes) == ["Combined", "Depth", "DiffCol", "Normal", "SDF Steps"]

    depth, normal, hit, miss = _sphere_hits(cam, 96, 64)
    assert hit.sum() > 1200 and miss.sum() > 3500  # measured: 1519 and 4483
    combined = passes["Combined"]
    assert np.all(combined[hit][:, 3] > 0.999) and np.all(combined[miss][:, 3] == 0.0)
    # measured: 2.5e-4 (depth, the hit threshold's share), 0.024 degrees (normal)
    assert np.abs(passes["Depth"][..., 0][hit] - depth[hit]).max() < 1e-3
    assert np.all(passes["Depth"][..., 0][miss] >= 1e9)
    assert ref.angle_deg(passes["Normal"][hit], normal[hit]).max() < 0.1
    assert np.allclose(passes["DiffCol"][hit], COLOUR, atol=1e-6)
    assert np.all(passes["DiffCol"][miss] == 0.0)
    steps = passes["SDF Steps"][..., 0]
    assert np.all(steps[hit] >= 1) and np.array_equal(steps, np.round(steps))

    bake = ext_mod("addon.blender.bake")
    result, _ = bake.render_scene(scene)
    assert np.array_equal(combined, result.color)


def test_passes_follow_the_view_layer_and_reach_the_render_layers_node(builder, tmp_path):
    """Switched-off passes are not rendered; switched-on ones appear as
    sockets of the compositor's Render Layers node."""
    _ball(builder, 32, 24)
    scene = builder.scene
    layer = scene.view_layers[0]
    layer.use_pass_z = layer.use_pass_normal = layer.use_pass_diffuse_color = False
    layer.sdf.use_pass_steps = False
    _multilayer(scene, tmp_path / "plain.exr")
    bpy.ops.render.render(write_still=True, scene=scene.name)
    assert sorted(_layers(tmp_path / "plain.exr")) == ["Combined"]

    if hasattr(scene, "compositing_node_group"):  # Blender 5.0
        tree = scene.compositing_node_group = bpy.data.node_groups.new("SDF passes", "CompositorNodeTree")
    else:
        scene.use_nodes = True
        tree = scene.node_tree
    try:
        node = tree.nodes.new("CompositorNodeRLayers")
        node.scene = scene

        def shown():
            return {s.name for s in node.outputs if s.enabled} - {"Image", "Alpha"}

        assert shown() == set()
        layer.sdf.use_pass_steps = True
        layer.use_pass_z = True
        with bpy.context.temp_override(scene=scene, view_layer=layer):
            layer.update_render_passes()
        assert shown() == {"Depth", "SDF Steps"}
    finally:
        if hasattr(scene, "compositing_node_group"):
            bpy.data.node_groups.remove(tree)


def test_render_animation_writes_the_frames_the_output_settings_ask_for(builder, ext_mod, tmp_path):
    """Render Animation: the frame range, the file path's #### numbering,
    the resolution percentage and the PNG format; the camera flies in, so
    each frame shows more ball; the PNG goes through Blender's own colour
    management (AgX here), which agrees with the bake's PNG."""
    cam = _ball(builder, 128, 96)
    scene = builder.scene
    scene.render.resolution_percentage = 50
    scene.view_settings.view_transform = "AgX"
    scene.render.dither_intensity = 0.0  # Blender's 8-bit output adds noise otherwise; the bake's PNG has none
    for frame, y in ((2, -7.0), (4, -4.0)):
        cam.location.y = y
        cam.keyframe_insert("location", index=1, frame=frame)
    scene.frame_start, scene.frame_end, scene.frame_step = 2, 4, 1
    scene.render.image_settings.file_format = "PNG"
    scene.render.image_settings.color_mode = "RGBA"
    scene.render.filepath = str(tmp_path / "anim_####")
    assert bpy.ops.render.render(animation=True, scene=scene.name) == {"FINISHED"}
    assert sorted(os.listdir(tmp_path)) == ["anim_0002.png", "anim_0003.png", "anim_0004.png"]

    coverage = []
    for f in (2, 3, 4):
        inp = oiio.ImageInput.open(str(tmp_path / f"anim_{f:04d}.png"))
        spec = inp.spec()
        assert (spec.width, spec.height, spec.nchannels) == (64, 48, 4)
        pixels = np.asarray(inp.read_image(oiio.FLOAT))
        inp.close()
        coverage.append(float(pixels[..., 3].mean()))
        if f == 2:
            frame2 = pixels
    assert coverage[0] < coverage[1] < coverage[2], coverage

    scene.frame_set(2)
    bake = ext_mod("addon.blender.bake")
    bake.bake(scene, str(tmp_path / "baked.png"))
    inp = oiio.ImageInput.open(str(tmp_path / "baked.png"))
    baked = np.asarray(inp.read_image(oiio.FLOAT))
    inp.close()
    covered = frame2[..., 3] > 0.999
    assert covered.sum() > 400  # measured: 545
    # measured: identical under 5.0 and 4.5, one 8-bit step apart under 4.2
    assert np.abs(frame2[covered] - baked[covered]).max() <= 1.0 / 255 + 1e-6


def test_a_camera_disabled_partway_fails_that_frame_and_stops_the_animation(builder, tmp_path):
    cam = _ball(builder, 32, 24)
    scene = builder.scene
    for frame, hidden in ((1, False), (2, True)):
        cam.hide_render = hidden
        cam.keyframe_insert("hide_render", frame=frame)
    scene.frame_start, scene.frame_end = 1, 3
    scene.render.image_settings.file_format = "PNG"
    scene.render.filepath = str(tmp_path / "f_##")
    with pytest.raises(RuntimeError) as info:
        bpy.ops.render.render(animation=True, scene=scene.name)
    assert f"SDF: frame 2: camera '{cam.name}' is disabled in renders" in str(info.value)
    assert sorted(os.listdir(tmp_path)) == ["f_01.png"]


def test_a_scene_that_cannot_render_reports_why_and_writes_nothing(builder, tmp_path):
    _ball(builder, 32, 24)
    broken = builder.empty("Broken", "ALGEBRAIC", polynomial="x^2 + ")
    scene = builder.scene
    scene.render.filepath = str(tmp_path / "still.png")
    scene.render.image_settings.file_format = "PNG"
    with pytest.raises(RuntimeError, match="SDF: frame 1: object 'Broken': polynomial: "):
        bpy.ops.render.render(write_still=True, scene=scene.name)
    broken.sdf.kind = "NONE"
    scene.render.use_border = True
    with pytest.raises(RuntimeError, match="SDF: frame 1: Render Region is not supported"):
        bpy.ops.render.render(write_still=True, scene=scene.name)
    assert not os.listdir(tmp_path)


class _Engine:
    """Stands in for the render engine instance Blender makes during a
    render: what the engine calls on itself, recorded; Esc pressed once
    ``cancel_after`` tiles are done."""

    def __init__(self, width, height, cancel_after=None):
        self.is_preview, self.resolution_x, self.resolution_y = False, width, height
        self.cancel_after, self.progress, self.reports, self.results = cancel_after, [], [], []

    def update_progress(self, f):
        self.progress.append(f)

    def test_break(self):
        return self.cancel_after is not None and len(self.progress) >= self.cancel_after

    def update_stats(self, *a):
        pass

    def report(self, kind, text):
        self.reports.append((set(kind), text))

    def begin_result(self, *a, **k):
        self.results.append(a)
        raise AssertionError("a cancelled render must not hand Blender a result")


def test_esc_stops_the_engine_between_tiles_and_warnings_are_reported(builder, ext_mod):
    """Esc (test_break) stops an F12 render after the tile it is in, with
    no result handed to Blender and nothing reported; a render that finishes
    reports each scene warning once as a WARNING (here an object beyond Max
    Distance), not as an error."""
    engine = ext_mod("addon.blender.engine")
    builder.empty("Ball", "PRIMITIVE", primitive="SPHERE")
    builder.empty("Far", "PRIMITIVE", location=(0, 80, 0), primitive="SPHERE", radius=0.5)
    builder.camera((0, -6, 0), (math.radians(90), 0, 0), width=96, height=64)
    builder.scene.sdf.tile_size = 32  # 3 x 2 tiles
    builder.scene.sdf.max_distance = 40.0
    builder.update()
    dg = builder.scene.view_layers[0].depsgraph
    stopped = _Engine(96, 64, cancel_after=2)
    engine.SDFRenderEngine.render(stopped, dg)
    assert stopped.progress == [1 / 6, 2 / 6] and stopped.results == [] and stopped.reports == []

    class Finishing(_Engine):
        def begin_result(self, x, y, w, h, layer=""):
            self.results.append((w, h))
            return types.SimpleNamespace(layers=[types.SimpleNamespace(passes={})])

        def end_result(self, out):
            pass

    done = Finishing(96, 64)
    engine.SDFRenderEngine.render(done, dg)
    assert done.progress[-1] == 1.0 and done.results == [(96, 64)]
    warnings = [text for kind, text in done.reports if kind == {"WARNING"}]
    assert len(warnings) == 1 and "Far" in warnings[0] and warnings[0].startswith("SDF: ")
    assert not any(kind == {"ERROR"} for kind, _ in done.reports)
