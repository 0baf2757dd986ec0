# SPDX-License-Identifier: GPL-3.0-or-later
"""The default look, against what it documents: the key light is the first
Sun lamp with its colour and strength (Lambertian), and shadows fall where
the geometry says: an analytic umbra behind a sphere on a plane."""
from __future__ import annotations

import math

import numpy as np
import pytest
import bpy
from mathutils import Vector

import scenes_ref


def _ball_on_floor(builder, width=120, height=90):
    builder.empty("Ball", "PRIMITIVE", location=(0.0, 0.0, 1.0), primitive="SPHERE", radius=1.0)
    builder.empty("Floor", "PRIMITIVE", primitive="PLANE")
    builder.camera((0.0, -7.0, 6.0), scenes_ref.look_at((0.0, -7.0, 6.0), (0.0, 0.5, 0.3)), lens=35,
                   width=width, height=height)
    sun = builder.bpy.data.objects.new("Key", builder.bpy.data.lights.new("Key", "SUN"))
    builder.scene.collection.objects.link(sun)
    builder.objects.append(sun)
    # towards the light: behind the ball and above, so its shadow falls towards the camera
    sun.rotation_euler = Vector((0.3, 0.6, 0.74)).to_track_quat("Z", "Y").to_euler()
    builder.update()
    return sun


def _points(scene, result):
    """World hit points of the pixel-centre rays (NaN on a miss)."""
    h, w = result.depth.shape
    _, d = scenes_ref.camera_rays(scene, w, h)
    cam = scenes_ref.matrix(scene.camera)
    forward = -cam[:3, 2] / np.linalg.norm(cam[:3, 2])
    t = result.depth / (d @ forward)  # planar depth counts from the camera's position
    return np.where((result.depth < 1e9)[..., None], cam[:3, 3] + d * t[..., None], np.nan)


def _light(sun):
    z = np.array(sun.matrix_world.to_3x3().col[2], dtype=np.float64)
    return z / np.linalg.norm(z)


def test_sun_colour_and_strength_scale_the_key_light(builder, ext_mod):
    """colour(C, E) - colour(sun off) = E * C * K(n): linear in the strength,
    channel by channel the lamp's colour, and Lambertian in n . l."""
    sun = _ball_on_floor(builder)
    builder.scene.sdf.shadows = False
    render = ext_mod("addon.blender.bake").render_scene

    def lit(color, energy):
        sun.data.color, sun.data.energy = color, energy
        return render(builder.scene, samples=1)[0]

    dark = lit((1.0, 1.0, 1.0), 0.0)
    white = lit((1.0, 1.0, 1.0), 2.0).color[..., :3] - dark.color[..., :3]
    white2 = lit((1.0, 1.0, 1.0), 4.0).color[..., :3] - dark.color[..., :3]
    tint = np.array([1.0, 0.45, 0.1])
    tinted = lit(tuple(tint), 2.0).color[..., :3] - dark.color[..., :3]
    hit = dark.depth < 1e9
    ndotl = dark.normal @ _light(sun)
    facing = hit & (ndotl > 0.2)
    assert facing.mean() > 0.2
    assert white[facing].min() > 0.0, "the sun adds light where it faces the surface"
    np.testing.assert_allclose(white2[facing], 2.0 * white[facing], rtol=1e-3, atol=1e-5)  # linear in strength
    np.testing.assert_allclose(tinted[facing], tint * white[facing], rtol=1e-3, atol=1e-5)  # the lamp's colour
    away = hit & (ndotl < -0.05)
    assert np.abs(white[away]).max() < 1e-5, "the key light reaches surfaces facing away"
    # Lambert: away from the highlight, the added light is proportional to n . l
    view = -(_points(builder.scene, dark) - scenes_ref.matrix(builder.scene.camera)[:3, 3])
    view /= np.linalg.norm(view, axis=-1, keepdims=True)
    half = _light(sun) + view
    half /= np.linalg.norm(half, axis=-1, keepdims=True)
    matte = facing & (np.sum(dark.normal * half, axis=-1) < 0.9)
    ratio = white[..., 1][matte] / ndotl[matte]
    assert np.std(ratio) / np.mean(ratio) < 0.01, "the key light is not Lambertian"
    # irradiance in W/m^2 as Blender's Sun strength: albedo * E * cos / pi,
    # with the documented clay albedo (0.72, 0.70, 0.66)
    np.testing.assert_allclose(np.mean(ratio), 0.70 * 2.0 / math.pi, rtol=1e-3)


@pytest.fixture
def shadow_scene(builder, ext_mod):
    sun = _ball_on_floor(builder, 160, 120)
    render = ext_mod("addon.blender.bake").render_scene
    sun.data.energy = 3.0
    builder.scene.sdf.shadows = True
    shadowed, _ = render(builder.scene, samples=1)
    builder.scene.sdf.shadows = False
    unshadowed, _ = render(builder.scene, samples=1)
    sun.data.energy = 0.0
    ambient, _ = render(builder.scene, samples=1)
    return builder.scene, _light(sun), shadowed, unshadowed, ambient


def test_shadows_land_where_the_sphere_blocks_the_sun(shadow_scene):
    scene, light, shadowed, unshadowed, ambient = shadow_scene
    p = _points(scene, shadowed)
    floor = (shadowed.depth < 1e9) & (np.abs(p[..., 2]) < 1e-3)
    # the ray from a floor point towards the sun passes the ball's centre at this distance
    c = np.array([0.0, 0.0, 1.0])
    s = np.sum((c - p) * light, axis=-1)
    miss = np.linalg.norm(p + s[..., None] * light - c, axis=-1)
    umbra = floor & (s > 0) & (miss < 0.8)
    clear = floor & ((s < 0) | (miss > 1.0 + 0.25 * s))  # well outside any penumbra
    assert umbra.sum() > 100 and clear.sum() > 1000
    # in the umbra only the ambient light remains; in the clear, nothing changed
    np.testing.assert_allclose(shadowed.color[umbra][:, :3], ambient.color[umbra][:, :3], atol=2e-3)
    np.testing.assert_allclose(shadowed.color[clear][:, :3], unshadowed.color[clear][:, :3], atol=2e-3)
    # and the shadow does not reach the lit side of the ball (silhouette rays
    # that stop within the hit threshold of it are left out)
    on_ball = np.abs(np.linalg.norm(p - c, axis=-1) - 1.0) < 1e-3
    ball = on_ball & (p[..., 2] > 0.05) & (np.sum(shadowed.normal * light, axis=-1) > 0.3)
    assert ball.sum() > 200
    np.testing.assert_allclose(shadowed.color[ball][:, :3], unshadowed.color[ball][:, :3], atol=2e-3)


def test_no_shadow_code_without_shadows(ext_mod):
    codegen, ir = ext_mod("addon.core.codegen"), ext_mod("addon.core.ir")
    tree = ir.SceneTree([ir.Primitive("s", "SPHERE", np.eye(4))])
    off, on = codegen.generate(tree, shadows=False), codegen.generate(tree, shadows=True)
    assert "shadow_soft.glsl" not in off.includes and "float softShadow(" not in off.fragment_source
    assert "#define SDF_SHADOWS 0" in off.fragment_source
    assert "shadow_soft.glsl" in on.includes and "#define SDF_SHADOWS 1" in on.fragment_source


def test_ambient_is_a_sky_ground_hemisphere(builder, ext_mod):
    """With the sun at zero strength only the ambient term is left: linear in
    the normal's z, the sky's zenith colour facing up and the ground colour
    facing down (Lighting's defaults), times the clay albedo."""
    sun = _ball_on_floor(builder)
    sun.data.energy = 0.0
    builder.scene.sdf.shadows = False
    res, _ = ext_mod("addon.blender.bake").render_scene(builder.scene, samples=1)
    hit = res.depth < 1e9
    nz, rgb = res.normal[..., 2][hit], res.color[..., :3][hit]
    A = np.stack([np.ones_like(nz), nz], 1)
    coef, *_ = np.linalg.lstsq(A, rgb, rcond=None)
    assert np.abs(A @ coef - rgb).max() < 1e-4, "ambient light is not linear in n.z"
    up, down = coef[0] + coef[1], coef[0] - coef[1]
    albedo = np.array([0.72, 0.70, 0.66])
    zenith, ground = np.array([0.32, 0.45, 0.7]), np.array([0.28, 0.26, 0.24])
    np.testing.assert_allclose(up / (albedo * zenith), (up / (albedo * zenith))[0], rtol=1e-3)
    np.testing.assert_allclose(down / (albedo * ground), (down / (albedo * ground))[0], rtol=1e-3)
    assert np.ptp(nz) > 1.5  # normals facing up and down were both seen


def test_object_colours_are_the_albedo_and_inherit(builder, ext_mod):
    """obj.sdf.color is the albedo of the Lambertian key light (the sun's
    added light on matte pixels is albedo * E * cos / pi, channel by
    channel); an operand without its own colour takes its operation's, and
    sdf.inherit_color gives it back."""
    sun = _ball_on_floor(builder, 200, 150)
    scene = builder.scene
    scene.sdf.shadows = False
    ball, floor = (next(o for o in builder.objects if o.name == n) for n in ("Ball", "Floor"))
    group = builder.empty("Group", "OPERATION", operation="UNION")
    ball.parent = floor.parent = group
    group.sdf.color = (0.1, 0.8, 0.3)
    ball.sdf.color = (0.9, 0.25, 0.05)
    builder.update()
    render = ext_mod("addon.blender.bake").render_scene

    def added_light():
        sun.data.energy = 0.0
        dark = render(scene, samples=1)[0]
        sun.data.energy = 2.0
        lit = render(scene, samples=1)[0]
        return lit.color[..., :3] - dark.color[..., :3], dark

    light, dark = added_light()
    p = _points(scene, dark)
    ndotl = dark.normal @ _light(sun)
    view = -(p - scenes_ref.matrix(scene.camera)[:3, 3])
    view /= np.linalg.norm(view, axis=-1, keepdims=True)
    half = _light(sun) + view
    half /= np.linalg.norm(half, axis=-1, keepdims=True)
    matte = (dark.depth < 1e9) & (ndotl > 0.2) & (np.sum(dark.normal * half, axis=-1) < 0.9)
    on_ball = matte & (np.linalg.norm(np.nan_to_num(p) - (0.0, 0.0, 1.0), axis=-1) < 1.01)
    on_floor = matte & (np.abs(np.nan_to_num(p, nan=9.0)[..., 2]) < 1e-2)
    assert on_ball.sum() > 300 and on_floor.sum() > 1000

    def check(mask, albedo):
        # the highlight adds the same to every channel (it is white): the
        # differences between channels are the albedo's alone
        k = light[mask] / ndotl[mask][:, None]
        albedo = np.array(albedo) * 2.0 / math.pi
        np.testing.assert_allclose(np.median(k - k[:, 1:2], axis=0), albedo - albedo[1], atol=2e-4)
        np.testing.assert_allclose(np.median(k, axis=0).max(), albedo.max(), rtol=2e-3)

    check(on_ball, (0.9, 0.25, 0.05))
    check(on_floor, (0.1, 0.8, 0.3))
    with bpy.context.temp_override(object=ball):
        assert bpy.ops.sdf.inherit_color() == {"FINISHED"}
    assert not ball.sdf.is_property_set("color")
    light, _ = added_light()
    check(on_ball, (0.1, 0.8, 0.3))
