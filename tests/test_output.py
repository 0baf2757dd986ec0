# SPDX-License-Identifier: GPL-3.0-or-later
"""Baked files: orientation (not flipped or mirrored) for every camera kind,
exact EXR channel list, PNG through colour management, samples and alpha."""
from __future__ import annotations

import math
import os
import stat

import numpy as np
import OpenImageIO as oiio
import pytest

import reference as ref
import scenes_ref

CHANNELS = ["R", "G", "B", "A", "Z", "N.X", "N.Y", "N.Z", "steps", "albedo.R", "albedo.G", "albedo.B"]


def read(path: str) -> tuple[list[str], np.ndarray]:
    """Channel names and pixels, reordered to CHANNELS order when they match
    (OpenEXR stores channels sorted by name, so file order is not ours)."""
    inp = oiio.ImageInput.open(path)
    spec = inp.spec()
    pixels = np.asarray(inp.read_image(oiio.FLOAT)).reshape(spec.height, spec.width, spec.nchannels)
    inp.close()
    names = list(spec.channelnames)
    if sorted(names) == sorted(CHANNELS):
        pixels = pixels[..., [names.index(c) for c in CHANNELS]]
    return names, pixels


def asymmetric(b, width, height, **cam):
    """A big sphere upper left, a small box lower right, a capsule top right,
    seen by a camera looking along +Y with world Z up."""
    sphere = b.empty("Big", "PRIMITIVE", location=(-1.2, 0, 0.7), primitive="SPHERE", radius=0.9)
    box = b.empty("Small", "PRIMITIVE", location=(1.3, 0, -0.8), rotation=(0.3, 0.2, 0.1), primitive="BOX", size=(0.4, 0.4, 0.4))
    cap = b.empty("Bar", "PRIMITIVE", location=(1.4, 0.5, 1.1), rotation=(0, 1.2, 0), primitive="CAPSULE", radius=0.2, height=1.4)
    b.camera((0.2, -8, 0.1), (math.radians(90), 0, 0), width=width, height=height, **cam)
    b.update()
    return ref.Op("UNION", [scenes_ref.prim(o) for o in (sphere, box, cap)])


CAMERAS = {
    "perspective_shift": dict(width=200, height=120, lens=40, shift_x=0.12, shift_y=-0.08),
    "portrait_vertical_fit": dict(width=110, height=180, lens=55, sensor_fit="VERTICAL", sensor_height=30),
    "orthographic_shift": dict(width=160, height=120, ortho_scale=6.0, shift_x=-0.1, shift_y=0.05),
    # non-square pixels (anamorphic): each pixel twice as wide as tall
    "anamorphic_pixels": dict(width=100, height=120, lens=45, pixel_aspect=(2.0, 1.0)),
    "anamorphic_tall_pixels": dict(width=180, height=90, lens=45, pixel_aspect=(1.0, 1.6), shift_x=0.05),
}


@pytest.mark.parametrize("name", list(CAMERAS))
def test_orientation_and_channels(builder, ext_mod, tmp_path, name):
    cam = dict(CAMERAS[name])
    w, h = cam.pop("width"), cam.pop("height")
    builder.scene.render.pixel_aspect_x, builder.scene.render.pixel_aspect_y = cam.pop("pixel_aspect", (1.0, 1.0))
    tree = asymmetric(builder, w, h, **cam)
    out = tmp_path / "frame.exr"
    ext_mod("addon.blender.bake").bake(builder.scene, str(out), samples=2)
    names, px = read(str(out))
    assert sorted(names) == sorted(CHANNELS)
    assert px.shape == (h, w, 12)
    origins, dirs = scenes_ref.camera_rays(builder.scene, w, h)
    hit, t, point, normal = ref.trace(tree, origins.reshape(-1, 3), dirs.reshape(-1, 3), 1000.0, scale=2.0)
    hit = hit.reshape(h, w)
    gpu_hit = px[..., 4] < 1e9
    band = scenes_ref.silhouette_band(hit)
    assert ((gpu_hit != hit) & ~band).mean() <= 5e-4  # measured: 0 for every camera
    # the big sphere is in the upper left: rows from the top, columns from the left
    ys, xs = np.nonzero(hit)
    left_top = hit[: h // 2, : w // 2].sum()
    assert left_top > hit[h // 2:, : w // 2].sum() and left_top > hit[: h // 2, w // 2:].sum()
    assert ys.size > 0
    depth = ref.planar_depth(scenes_ref.matrix(builder.scene.camera), np.nan_to_num(point)).reshape(h, w)
    inner = hit & gpu_hit & ~band
    np.testing.assert_allclose(px[..., 4][inner], depth[inner], atol=2e-3)  # measured: at most 9.4e-4
    assert np.all(px[..., 4][~gpu_hit] == 1e10)
    n = px[..., 5:8]
    np.testing.assert_allclose(np.linalg.norm(n[gpu_hit], axis=-1), 1.0, atol=1e-5)  # measured: 1.2e-7
    # measured p99: 0.058 to 0.083 degrees
    assert np.percentile(ref.angle_deg(n[inner], normal.reshape(h, w, 3)[inner]), 99) < 0.25
    steps = px[..., 8]
    assert np.all(steps >= 1) and np.all(steps == np.round(steps))



def test_png_goes_through_colour_management(builder, ext_mod, tmp_path):
    asymmetric(builder, 64, 48, lens=40)
    bake = ext_mod("addon.blender.bake").bake
    builder.scene.view_settings.view_transform = "Standard"
    builder.scene.view_settings.look = "None"
    bake(builder.scene, [str(tmp_path / "a.exr"), str(tmp_path / "a.png")], samples=1)
    _, exr = read(str(tmp_path / "a.exr"))
    names, png = read(str(tmp_path / "a.png"))
    assert names == ["R", "G", "B", "A"]
    expected = ref.srgb_oetf(exr[..., :3])
    assert np.abs(png[..., :3] - expected).max() <= 1.0 / 255 + 1e-6
    builder.scene.view_settings.view_transform = "AgX"
    bake(builder.scene, str(tmp_path / "b.png"), samples=1)
    _, agx = read(str(tmp_path / "b.png"))
    assert np.abs(agx[..., :3] - png[..., :3]).mean() > 0.01


def test_samples_average_colour_only(builder, ext_mod):
    asymmetric(builder, 80, 60, lens=40)
    render_scene = ext_mod("addon.blender.bake").render_scene
    one, _ = render_scene(builder.scene, samples=1)
    many, _ = render_scene(builder.scene, samples=9)
    np.testing.assert_array_equal(one.depth, many.depth)
    np.testing.assert_array_equal(one.normal, many.normal)
    np.testing.assert_array_equal(one.steps, many.steps)
    diff = np.abs(one.color - many.color).max(axis=-1)
    edge = scenes_ref.silhouette_band(one.depth < 1e9)
    assert diff[edge].mean() > 10 * max(diff[~edge].mean(), 1e-6), "anti-aliasing should change silhouettes most"


def test_transparent_film_alpha_is_coverage(builder, ext_mod):
    asymmetric(builder, 80, 60, lens=40)
    builder.scene.render.film_transparent = True
    res, _ = ext_mod("addon.blender.bake").render_scene(builder.scene, samples=4)
    hit = res.depth < 1e9
    band = scenes_ref.silhouette_band(hit)
    assert np.all(res.color[..., 3][hit & ~band] == 1.0)
    assert np.all(res.color[..., 3][~hit & ~band] == 0.0)
    assert np.all(res.color[..., :3][~hit & ~band] == 0.0)


def test_transparent_png_keeps_coverage_as_alpha(builder, ext_mod, tmp_path):
    """A transparent bake's PNG has an alpha channel: 0 where nothing was
    hit, 255 on the surface, in between only at silhouettes."""
    asymmetric(builder, 80, 60, lens=40)
    builder.scene.render.film_transparent = True
    out = tmp_path / "cut.png"
    ext_mod("addon.blender.bake").bake(builder.scene, str(out), samples=4)
    inp = oiio.ImageInput.open(str(out))
    spec = inp.spec()
    inp.close()
    names, px = read(str(out))
    assert names == ["R", "G", "B", "A"] and spec.alpha_channel == 3
    res, _ = ext_mod("addon.blender.bake").render_scene(builder.scene, samples=4)
    hit = res.depth < 1e9
    band = scenes_ref.silhouette_band(hit)
    assert hit.mean() > 0.1 and (~hit & ~band).mean() > 0.1
    assert np.all(px[..., 3][hit & ~band] == 1.0) and np.all(px[..., 3][~hit & ~band] == 0.0)


def test_sun_lamp_lights_the_scene(builder, ext_mod):
    asymmetric(builder, 80, 60, lens=40)
    render_scene = ext_mod("addon.blender.bake").render_scene
    before, _ = render_scene(builder.scene, samples=1)
    sun = builder.bpy.data.objects.new("KeySun", builder.bpy.data.lights.new("KeySun", "SUN"))
    builder.scene.collection.objects.link(sun)
    builder.objects.append(sun)
    sun.rotation_euler = (math.radians(80), 0, math.radians(-90))  # light from -X: left sides bright
    sun.data.energy = 4.0
    lit, _ = render_scene(builder.scene, samples=1)
    np.testing.assert_array_equal(before.depth, lit.depth)
    hit = lit.depth < 1e9
    facing = hit & (lit.normal[..., 0] < -0.5)
    away = hit & (lit.normal[..., 0] > 0.5)
    assert lit.color[..., 0][facing].mean() > 1.5 * lit.color[..., 0][away].mean()


def _tinted(builder):
    """The asymmetric scene under a strongly tinted sun, so colours are not grey."""
    asymmetric(builder, 64, 48, lens=40)
    sun = builder.bpy.data.objects.new("Tint", builder.bpy.data.lights.new("Tint", "SUN"))
    builder.scene.collection.objects.link(sun)
    builder.objects.append(sun)
    sun.data.color, sun.data.energy = (1.0, 0.35, 0.1), 3.0
    sun.rotation_euler = (math.radians(60), 0.0, math.radians(-30))
    builder.scene.view_settings.view_transform = "Standard"
    builder.scene.view_settings.look = "None"


def test_png_exposure_and_gamma(builder, ext_mod, tmp_path):
    """Exposure scales scene-linear light by 2^exposure before the view
    transform; gamma raises the display values to 1/gamma after it."""
    _tinted(builder)
    bake = ext_mod("addon.blender.bake").bake
    vs = builder.scene.view_settings
    bake(builder.scene, [str(tmp_path / "a.exr"), str(tmp_path / "plain.png")], samples=1)
    _, exr = read(str(tmp_path / "a.exr"))
    linear = exr[..., :3] / np.maximum(exr[..., 3:4], 1e-8)
    vs.exposure, vs.gamma = 1.0, 1.0
    bake(builder.scene, str(tmp_path / "exposed.png"), samples=1)
    vs.exposure, vs.gamma = -0.5, 2.2
    bake(builder.scene, str(tmp_path / "graded.png"), samples=1)
    for name, exposure, gamma in (("plain", 0.0, 1.0), ("exposed", 1.0, 1.0), ("graded", -0.5, 2.2)):
        _, png = read(str(tmp_path / f"{name}.png"))
        expected = ref.srgb_oetf(linear * 2.0 ** exposure) ** (1.0 / gamma)
        assert np.abs(png[..., :3] - expected).max() <= 1.0 / 255 + 1e-3, name
    _, plain = read(str(tmp_path / "plain.png"))
    _, exposed = read(str(tmp_path / "exposed.png"))
    assert exposed[..., :3].mean() > plain[..., :3].mean() + 0.05


def test_png_look(builder, ext_mod, tmp_path):
    """The scene's look is applied: AgX's Greyscale look makes every pixel grey."""
    _tinted(builder)
    bake = ext_mod("addon.blender.bake").bake
    vs = builder.scene.view_settings
    vs.view_transform = "AgX"
    bake(builder.scene, str(tmp_path / "agx.png"), samples=1)
    vs.look = "AgX - Greyscale"
    bake(builder.scene, str(tmp_path / "grey.png"), samples=1)
    _, agx = read(str(tmp_path / "agx.png"))
    _, grey = read(str(tmp_path / "grey.png"))
    assert np.abs(agx[..., 0] - agx[..., 2]).max() > 0.1  # the tint shows without the look
    assert np.abs(grey[..., 0] - grey[..., 1]).max() <= 1.0 / 255 and np.abs(grey[..., 1] - grey[..., 2]).max() <= 1.0 / 255


def test_the_albedo_layer_is_each_pixels_object_colour(builder, ext_mod, tmp_path):
    """EXR albedo.R/G/B: the colour of the object the pixel-centre ray hits
    (its own, or the clay where none is set), zero on a miss."""
    w, h = 160, 120
    tree = asymmetric(builder, w, h)
    big = next(o for o in builder.objects if o.name == "Big")
    big.sdf.color = (0.9, 0.25, 0.05)
    out = tmp_path / "frame.exr"
    ext_mod("addon.blender.bake").bake(builder.scene, str(out), samples=1)
    names, px = read(str(out))
    albedo = px[..., 9:12]
    gpu_hit = px[..., 4] < 1e9
    assert np.all(albedo[~gpu_hit] == 0.0)
    # which object each hit belongs to, from the reference distances at the hit points
    _, dirs = scenes_ref.camera_rays(builder.scene, w, h)
    cam = scenes_ref.matrix(builder.scene.camera)
    forward = -cam[:3, 2] / np.linalg.norm(cam[:3, 2])
    p = cam[:3, 3] + dirs * (px[..., 4] / (dirs @ forward))[..., None]
    dists = np.stack([np.abs(ref.scene_eval(c, p[gpu_hit])[0]) for c in tree.children])
    on_big = np.zeros((h, w), bool)
    on_big[gpu_hit] = np.argmin(dists, axis=0) == 0
    assert on_big.sum() > 1000 and (gpu_hit & ~on_big).sum() > 300
    np.testing.assert_array_equal(albedo[on_big], np.float32([0.9, 0.25, 0.05])[None].repeat(on_big.sum(), 0))
    np.testing.assert_array_equal(albedo[gpu_hit & ~on_big],
                                  np.float32([0.72, 0.70, 0.66])[None].repeat((gpu_hit & ~on_big).sum(), 0))


@pytest.mark.parametrize("umask", [0o022, 0o027, 0o077])
def test_written_files_get_the_users_normal_file_mode(builder, ext_mod, tmp_path, umask):
    """A baked frame is readable as any file the user creates is (0644 under
    umask 022): the atomic write's temporary file is created 0600, and that
    must not survive the rename. A file created with open() is the reference."""
    builder.empty("Ball", "PRIMITIVE", primitive="SPHERE")
    builder.camera((0, -6, 0), (math.radians(90), 0, 0), width=16, height=12)
    bake = ext_mod("addon.blender.bake").bake
    old = os.umask(umask)
    try:
        reference = tmp_path / "reference.txt"
        reference.write_text("x")
        paths = [str(tmp_path / "frame.exr"), str(tmp_path / "frame.png")]
        bake(builder.scene, paths, samples=1)
    finally:
        os.umask(old)
    want = stat.S_IMODE(reference.stat().st_mode)
    assert want == 0o666 & ~umask
    for p in paths:
        assert stat.S_IMODE(os.stat(p).st_mode) == want, (p, oct(os.stat(p).st_mode))
    assert sorted(os.listdir(tmp_path)) == ["frame.exr", "frame.png", "reference.txt"]  # no temporary left


@pytest.mark.parametrize("depth, codec", [("half", "dwaa"), ("half", "none"), ("float", "piz"), ("float", "none")])
def test_exr_depth_and_compression_as_asked(ext_mod, tmp_path, depth, codec):
    """--exr-depth and --exr-codec: the file holds 16-bit floats (depth kept
    32-bit) or 32-bit ones, compressed as asked; the values round-trip to the
    format's precision (DWAA is lossy: its colour within 1 %)."""
    image_io = ext_mod("addon.output.image_io")
    h, w = 24, 40
    y, x = np.mgrid[0:h, 0:w]
    channels = {"R": (x / w).astype(np.float32), "G": (y / h).astype(np.float32), "B": np.full((h, w), 0.25, np.float32),
                "A": np.ones((h, w), np.float32), "Z": (3.0 + x * 1e-4 + y).astype(np.float32)}
    path = str(tmp_path / "out.exr")
    image_io.write_image(path, channels, None, depth, codec)
    inp = oiio.ImageInput.open(path)
    spec = inp.spec()
    formats = [str(f) for f in (spec.channelformats or [spec.format] * spec.nchannels)]
    px = np.asarray(inp.read_image(0, 0, 0, spec.nchannels, oiio.FLOAT))
    inp.close()
    assert spec.get_string_attribute("compression") == codec
    names = list(spec.channelnames)
    want = {n: ("float" if depth == "float" or n == "Z" else "half") for n in names}
    assert dict(zip(names, formats)) == want
    z = px[..., names.index("Z")]
    np.testing.assert_array_equal(z, channels["Z"])  # 32-bit always: depth needs it
    tol = 1e-2 if codec == "dwaa" else (1e-3 if depth == "half" else 0.0)
    np.testing.assert_allclose(px[..., names.index("R")], channels["R"], atol=tol)
    with pytest.raises(image_io.OutputError, match="unknown EXR compression 'b44'"):
        image_io.write_image(path, channels, None, depth, "b44")


@pytest.mark.parametrize("ortho", [False, True], ids=["perspective", "orthographic"])
def test_exr_header_carries_the_camera_as_openexr_defines_it(builder, ext_mod, tmp_path, ortho):
    """worldToCamera and worldToNDC (OpenEXR's standard attributes, row
    vectors) agree with Blender's own world_to_camera_view on points across
    the view, through a shifted, off-axis camera with non-square pixels, and
    put a small ball's centre on the centre of the ball the bake drew; the
    header also carries Blender's stamp fields."""
    from bpy_extras.object_utils import world_to_camera_view
    import mathutils
    ball_at = (1.1, 0.6, -0.4)
    builder.empty("Dot", "PRIMITIVE", location=ball_at, primitive="SPHERE", radius=0.2)
    cam = builder.camera((0.7, -7.5, 1.2), (math.radians(84), 0.0, math.radians(4)), width=160, height=100,
                         **({"type": "ORTHO", "ortho_scale": 6.0} if ortho else {"lens": 40.0}))
    cam.data.shift_x, cam.data.shift_y = 0.06, -0.03
    builder.scene.render.pixel_aspect_x = 1.25
    builder.update()
    path = str(tmp_path / "cam.exr")
    ext_mod("addon.blender.bake").bake(builder.scene, path, samples=1)
    spec = oiio.ImageInput.open(path).spec()
    to_cam = np.array(spec.getattribute("worldToCamera"), dtype=np.float64).reshape(4, 4)
    to_ndc = np.array(spec.getattribute("worldToNDC"), dtype=np.float64).reshape(4, 4)
    assert spec.getattribute("Camera") == cam.name and spec.getattribute("Scene") == builder.scene.name
    assert spec.getattribute("Frame") == f"{builder.scene.frame_current:03d}" and "SDF" in spec.getattribute("Software")
    rng = np.random.default_rng(3)
    points = rng.uniform(-3.0, 3.0, (40, 3)) + np.array([0.0, 0.0, 0.5])
    for p in points:
        ref_v = world_to_camera_view(builder.scene, cam, mathutils.Vector(p))  # x, y from the bottom left; z depth
        cam_p = np.append(p, 1.0) @ to_cam
        ndc = np.append(p, 1.0) @ to_ndc
        ndc = ndc[:2] / ndc[3]
        np.testing.assert_allclose(cam_p[2], ref_v.z, rtol=1e-5, atol=1e-5)  # in front: positive planar depth
        np.testing.assert_allclose(ndc, [ref_v.x, 1.0 - ref_v.y], atol=2e-5)
    np.testing.assert_allclose(np.append(np.array(cam.matrix_world.translation), 1.0) @ to_cam, [0, 0, 0, 1],
                               atol=1e-5)
    # +x right and +y up in camera space: the camera's own axes
    right, up = np.array(cam.matrix_world.to_3x3().col[0]), np.array(cam.matrix_world.to_3x3().col[1])
    np.testing.assert_allclose(np.append(right, 0.0) @ to_cam, [1, 0, 0, 0], atol=1e-5)
    np.testing.assert_allclose(np.append(up, 0.0) @ to_cam, [0, 1, 0, 0], atol=1e-5)
    # the pixels: the drawn ball's centroid where worldToNDC puts its centre
    depth = np.array(oiio.ImageBuf(path).get_pixels(oiio.FLOAT))[..., spec.channelnames.index("Z")]
    rows, cols = np.nonzero(depth < 1e9)
    assert 40 < rows.size < 400  # 83 pixels perspective, 120 orthographic when written
    centre = np.append(np.array(ball_at), 1.0) @ to_ndc
    centre = centre[:2] / centre[3] * [spec.width, spec.height]
    np.testing.assert_allclose([cols.mean() + 0.5, rows.mean() + 0.5], centre, atol=0.2)  # 0.075 px measured


def test_a_far_object_is_drawn_at_its_depth_and_misses_are_a_finite_1e10(builder, ext_mod, tmp_path):
    """A ball 700 units away (within the default Max Distance of 1000) is
    drawn where its exact roots put it, at their planar depth to 1e-4
    relative, and every pixel that misses holds exactly 1e10 in Z: finite,
    so compositing arithmetic on the EXR stays finite."""
    builder.empty("Far ball", "PRIMITIVE", location=(40.0, 700.0, 25.0), primitive="SPHERE", radius=60.0)
    builder.camera((0, 0, 0), (math.radians(90), 0, 0), width=64, height=48, lens=50.0)
    builder.update()
    out = tmp_path / "far.exr"
    ext_mod("addon.blender.bake").bake(builder.scene, str(out), samples=1)
    names, px = read(str(out))
    z = px[..., names.index("Z")]
    origins, dirs = scenes_ref.camera_rays(builder.scene, 64, 48)
    hit, t, point, _ = ref.trace_balls(np.array([[40.0, 700.0, 25.0]]), np.array([60.0]), origins.reshape(-1, 3),
                                       dirs.reshape(-1, 3), 1000.0)
    hit = hit.reshape(48, 64)
    band = scenes_ref.silhouette_band(hit)
    assert 0.05 < hit.mean() < 0.6  # the ball covers part of the frame
    assert np.array_equal((z < 1e9) & ~band, hit & ~band)
    depth = ref.planar_depth(scenes_ref.matrix(builder.scene.camera), np.nan_to_num(point)).reshape(48, 64)
    inner = hit & ~band
    assert np.abs(z[inner] / depth[inner] - 1.0).max() < 1e-4  # measured 4.6e-5: a hundredth of the hit tolerance, 7 units a pixel there
    assert np.all(np.isfinite(z)) and np.all(z[~hit & ~band] == 1e10)
