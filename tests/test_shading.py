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


def _ball_on_floor(builder, width=120, height=90, specular=0.0):
    """A unit ball on the floor under a Sun; matte (specular 0: Lambertian)
    unless ``specular`` says otherwise."""
    builder.empty("Ball", "PRIMITIVE", location=(0.0, 0.0, 1.0), primitive="SPHERE", radius=1.0, specular=specular)
    builder.empty("Floor", "PRIMITIVE", primitive="PLANE", specular=specular)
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


def test_no_shadow_or_occlusion_code_when_they_are_off(ext_mod):
    codegen, ir = ext_mod("addon.core.codegen"), ext_mod("addon.core.ir")
    tree = ir.SceneTree([ir.Primitive("s", "SPHERE", np.eye(4))])
    off, on = codegen.generate(tree, shadows=False), codegen.generate(tree, shadows=True)
    assert "shadow_ray.glsl" not in off.includes and "float shadowVisible(" not in off.fragment_source
    assert "#define SDF_SHADOWS 0" in off.fragment_source
    assert "shadow_ray.glsl" in on.includes and "#define SDF_SHADOWS 1" in on.fragment_source
    # nor ambient-occlusion code without ambient occlusion, in either evaluator
    for values in ("constant", "data"):
        off, on = codegen.generate(tree, values=values), codegen.generate(tree, values=values, ao=True)
        assert "ambient_occlusion.glsl" not in off.includes and "float ambientOcclusion(" not in off.fragment_source
        assert "#define SDF_AO 0" in off.fragment_source and "#define SDF_AO 1" in on.fragment_source
        assert "ambient_occlusion.glsl" in on.includes and "float ambientOcclusion(" in on.fragment_source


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


def _cap_overlap(a, b, d):
    """Solid angle shared by two caps of the unit sphere of directions with
    angular radii a and b whose centres are d apart (spherical geometry,
    Tovchigrechko and Vakser 2001)."""
    a, b, d = np.broadcast_arrays(np.asarray(a, float), np.asarray(b, float), np.asarray(d, float))
    out = np.zeros(a.shape)
    small = np.minimum(a, b)
    inner = d <= np.abs(a - b)
    out[inner] = 2.0 * np.pi * (1.0 - np.cos(small[inner]))
    part = (d < a + b) & ~inner
    a, b, d = a[part], b[part], d[part]
    t0 = np.arccos(np.clip((np.cos(d) - np.cos(a) * np.cos(b)) / (np.sin(a) * np.sin(b)), -1, 1))
    t1 = np.arccos(np.clip((np.cos(b) - np.cos(d) * np.cos(a)) / (np.sin(d) * np.sin(a)), -1, 1))
    t2 = np.arccos(np.clip((np.cos(a) - np.cos(d) * np.cos(b)) / (np.sin(d) * np.sin(b)), -1, 1))
    out[part] = 2.0 * (np.pi - t0 - t1 * np.cos(a) - t2 * np.cos(b))
    return out


def _visible_share(points, light, angle, centre=(0.0, 0.0, 1.0), radius=1.0):
    """Exact share of a lamp's disc (angular diameter ``angle`` around
    ``light``) that a ball hides from each point, from the caps' overlap."""
    to_ball = np.asarray(centre) - points
    dist = np.linalg.norm(to_ball, axis=-1)
    if angle == 0.0:  # a point lamp: the ray meets the ball or not
        along = np.sum(to_ball * light, axis=-1)
        miss = np.linalg.norm(points + along[..., None] * light - np.asarray(centre), axis=-1)
        return ((miss > radius) | (along < 0.0)).astype(float)
    ball = np.arcsin(np.clip(radius / dist, 0.0, 1.0))
    apart = np.arccos(np.clip(np.sum(to_ball * light, axis=-1) / dist, -1.0, 1.0))
    disc = 0.5 * angle
    return 1.0 - _cap_overlap(disc, ball, apart) / (2.0 * np.pi * (1.0 - np.cos(disc)))


def _irradiance_share(points, light, angle, centre=(0.0, 0.0, 1.0), radius=1.0, n=512):
    """The share of a Sun's irradiance on the floor (normal +Z) that the ball
    leaves: over the cone of directions the lamp's disc spans, weighted by
    their cosine at the floor, as light arrives (Cycles' sun); by quadrature
    over n directions (uniform in solid angle, a Fibonacci spiral), each an
    exact ray-ball test."""
    a = np.cross(light, (1.0, 0.0, 0.0))
    a /= np.linalg.norm(a)
    b = np.cross(light, a)
    k = (np.arange(n) + 0.5) / n * (1.0 - math.cos(0.5 * angle))
    phi = np.arange(n) * math.pi * (3.0 - math.sqrt(5.0))
    dirs = ((1.0 - k)[:, None] * light
            + np.sqrt(k * (2.0 - k))[:, None] * (np.cos(phi)[:, None] * a + np.sin(phi)[:, None] * b))
    oc = points[:, None, :] - np.asarray(centre)
    along = np.einsum("pnk,nk->pn", oc, dirs)
    blocked = (along < 0.0) & (along * along - (oc * oc).sum(axis=-1) + radius * radius > 0.0)
    weight = np.maximum(dirs[:, 2], 0.0)
    return (~blocked * weight).sum(axis=1) / weight.sum()


def _floor_lit_share(builder, render, sun, angle, samples=1, box=False):
    """The lamp's visibility on the floor as rendered: what the shadow leaves
    of the sun's light, (shadowed - ambient) / (unshadowed - ambient); with
    the floor points and the exact share there (``box``: the share of the
    irradiance, as light arrives, meaned over 4 x 4 points of the pixel's
    square on the floor z = 0, as the samples' box filter sees it)."""
    sun.data.angle = angle
    scene = builder.scene
    scene.sdf.shadows = True
    shadowed, _ = render(scene, samples=samples)
    scene.sdf.shadows = False
    unshadowed, _ = render(scene, samples=samples)
    energy, sun.data.energy = sun.data.energy, 0.0
    ambient, _ = render(scene, samples=samples)
    sun.data.energy = energy
    p = _points(scene, shadowed)
    added = unshadowed.color[..., 1] - ambient.color[..., 1]
    floor = (shadowed.depth < 1e9) & (np.abs(np.nan_to_num(p, nan=9.0)[..., 2]) < 1e-3) & (added > 1e-2)
    got = (shadowed.color[..., 1] - ambient.color[..., 1])[floor] / added[floor]
    if not box:
        return got, _visible_share(p[floor], _light(sun), angle), p[floor]
    h, w = floor.shape
    o, d = scenes_ref.camera_rays(scene, 4 * w, 4 * h)
    q = o - d * (o[..., 2] / d[..., 2])[..., None]  # on z = 0
    q = q.reshape(h, 4, w, 4, 3).transpose(0, 2, 1, 3, 4)[floor].reshape(-1, 3)
    exact = _visible_share(q, _light(sun), angle)
    partial = (exact > 0.0) & (exact < 1.0)
    exact[partial] = _irradiance_share(q[partial], _light(sun), angle)
    return got, exact.reshape(-1, 16).mean(axis=1), p[floor]


def _edge_distance(points, light, centre=(0.0, 0.0, 1.0), radius=1.0):
    """How far the ray from each point towards the lamp passes from the ball's surface."""
    c = np.asarray(centre)
    s = np.sum((c - points) * light, axis=-1)
    return np.abs(np.linalg.norm(points + s[..., None] * light - c, axis=-1) - radius)


def test_hard_shadows_are_where_the_ray_to_the_lamp_meets_the_ball(builder, ext_mod):
    """Sun Angle 0: every floor pixel is fully lit or fully shadowed, as the
    exact ray-ball test says, but for a band at the shadow's edge."""
    sun = _ball_on_floor(builder, 160, 120)
    sun.data.energy = 3.0
    got, exact, p = _floor_lit_share(builder, ext_mod("addon.blender.bake").render_scene, sun, 0.0)
    assert np.all((exact == 0.0) | (exact == 1.0))  # a point lamp: the ray meets the ball or not
    wrong = (np.abs(got - exact) > 1e-3) & (_edge_distance(p, _light(sun)) > 0.01)
    print("pixels", got.size, "shadowed", (exact == 0).sum(), "off by more than 1e-3", (np.abs(got - exact) > 1e-3).sum(),
          "of them away from the edge", wrong.sum())
    # measured (llvmpipe): none of the 18,128 floor pixels is off, 834 in shadow
    assert wrong.sum() == 0 and (np.abs(got - exact) > 1e-3).sum() <= 2
    assert (exact == 0.0).sum() > 300 and (exact == 1.0).sum() > 3000


def test_soft_shadows_are_the_visible_share_of_the_lamps_disc(builder, ext_mod):
    """Sun Angle 10 degrees: each sample's shadow ray aims at its own point of
    the lamp's disc, so the penumbra converges to the exact share of the disc
    the ball leaves visible (the caps' overlap on the sphere of directions),
    umbra and full light included, as samples accumulate."""
    sun = _ball_on_floor(builder, 160, 120)
    sun.data.energy = 3.0
    render = ext_mod("addon.blender.bake").render_scene
    errors = {}
    for samples in (16, 64):
        got, exact, _ = _floor_lit_share(builder, render, sun, math.radians(10.0), samples, box=True)
        err = np.abs(got - exact)
        penumbra = (exact > 0.02) & (exact < 0.98)
        errors[samples] = err[penumbra].mean()
        print(samples, "samples: penumbra pixels", penumbra.sum(), "error mean", err[penumbra].mean(),
              "signed", (got - exact)[penumbra].mean(), "p95", np.percentile(err[penumbra], 95),
              "outside the penumbra max", err[~penumbra].max())
        assert penumbra.sum() > 300 and (exact <= 0.02).sum() > 100
        assert abs((got - exact)[penumbra].mean()) <= 0.01
        assert err[~penumbra].max() <= 0.08
    # measured (llvmpipe): mean error 0.046 at 16 samples, 0.022 at 64 (0.0165
    # at 256), signed 0.007 and 0.006; outside the penumbra at most 0.065 and
    # 0.031, at its rim. The cone estimate this replaced measured 0.0106 here
    # at any count, but see the next test
    assert errors[16] <= 0.055 and errors[64] <= 0.027 and errors[64] <= 0.6 * errors[16]


def test_soft_shadows_through_holes_and_thin_walls_converge(builder, ext_mod):
    """A box with a ball carved out of it (holes through four faces, walls
    thinning to nothing at their rims) under a Sun of Angle 10 degrees: the
    floor's light against a float64 Monte Carlo of the disc's visible share
    (96 stratified directions, each traced through the exact fields). The
    cone estimate this replaced treated each shadow ray's nearest edge as a
    straight one: it banded in rings through the holes and lit streaks
    inside the walls' shadow (docs/viewport.png, figure2a), mean error 0.107
    here at any sample count."""
    import reference as ref

    carved = builder.empty("Carved", "OPERATION", location=(0.0, 0.0, 1.0), operation="DIFFERENCE")
    box = builder.empty("Carved.a Box", "PRIMITIVE", parent=carved, primitive="BOX", size=(0.9, 0.9, 0.9),
                        rounding=0.1, specular=0.0)
    ball = builder.empty("Carved.b Ball", "PRIMITIVE", parent=carved, primitive="SPHERE", radius=1.15, specular=0.0)
    builder.empty("Floor", "PRIMITIVE", primitive="PLANE", specular=0.0)
    builder.camera((0.0, -6.0, 7.0), scenes_ref.look_at((0.0, -6.0, 7.0), (-1.5, 1.0, 0.0)), lens=35,
                   width=160, height=120)
    sun = builder.bpy.data.objects.new("Key", builder.bpy.data.lights.new("Key", "SUN"))
    builder.scene.collection.objects.link(sun)
    builder.objects.append(sun)
    sun.rotation_euler = Vector((0.5, -0.35, 0.55)).to_track_quat("Z", "Y").to_euler()
    sun.data.energy = 3.0
    builder.update()
    angle = math.radians(10.0)
    render = ext_mod("addon.blender.bake").render_scene
    occluder = ref.Op("DIFFERENCE", [scenes_ref.prim(box), scenes_ref.prim(ball)])
    light = _light(sun)
    a = np.cross(light, (1.0, 0.0, 0.0))
    a /= np.linalg.norm(a)
    b = np.cross(light, a)
    n = 96
    k = np.arange(n) + 0.5
    r = math.tan(0.5 * angle) * np.sqrt(k / n)
    phi = k * math.pi * (3.0 - math.sqrt(5.0))
    dirs = light + r[:, None] * (np.cos(phi)[:, None] * a + np.sin(phi)[:, None] * b)
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    errors = {}
    for samples in (16, 64):
        got, _, p = _floor_lit_share(builder, render, sun, angle, samples)
        if samples == 16:
            exact = np.ones(len(p))
            near = ref.scene_eval(occluder, p)[0] < 3.0
            origins = np.repeat(p[near], n, axis=0)
            rays = np.tile(dirs, (near.sum(), 1))
            hit, *_ = ref.trace(occluder, origins + 1e-6 * rays, rays, 10.0)
            exact[near] = 1.0 - hit.reshape(-1, n).mean(axis=1)
        err = np.abs(got - exact)
        penumbra = (exact > 0.02) & (exact < 0.98)
        errors[samples] = err[penumbra].mean()
        print(samples, "samples: penumbra pixels", penumbra.sum(), "error mean", errors[samples],
              "signed", (got - exact)[penumbra].mean(), "p95", np.percentile(err[penumbra], 95))
        assert penumbra.sum() > 600 and (exact <= 0.02).sum() > 100  # 870 and 134
        assert abs((got - exact)[penumbra].mean()) <= 0.02
    # measured (llvmpipe): mean error 0.057 at 16 samples, 0.030 at 64
    # (what remains is the pixels' anti-aliasing against the centre's exact
    # share, and the reference's own 96 directions)
    assert errors[16] <= 0.068 and errors[64] <= 0.036 and errors[64] <= 0.65 * errors[16]


def test_every_visible_sun_lights_and_casts_its_own_shadow(builder, ext_mod):
    """Two Sun lamps of different colours: the image is the ambient plus
    each lamp's own light, each shadowed where its own ray meets the ball;
    a lamp hidden for render adds nothing; past eight lamps the rest are
    reported by name."""
    first = _ball_on_floor(builder, 120, 90)
    first.data.color, first.data.energy, first.data.angle = (1.0, 0.3, 0.2), 2.0, 0.0
    second = builder.bpy.data.objects.new("Rim", builder.bpy.data.lights.new("Rim", "SUN"))
    builder.scene.collection.objects.link(second)
    builder.objects.append(second)
    second.rotation_euler = Vector((-0.5, 0.2, 0.8)).to_track_quat("Z", "Y").to_euler()
    second.data.color, second.data.energy, second.data.angle = (0.2, 0.4, 1.0), 3.0, 0.0
    builder.update()
    scene = builder.scene
    scene.sdf.shadows = True
    render = ext_mod("addon.blender.bake").render_scene

    def with_lamps(*shown):
        for lamp in (first, second):
            lamp.hide_render = lamp not in shown
        return render(scene, samples=1)

    (both, problems), (one, _), (two, _) = with_lamps(first, second), with_lamps(first), with_lamps(second)
    assert problems == []
    first.data.energy = second.data.energy = 0.0
    none, _ = with_lamps(first, second)
    first.data.energy, second.data.energy = 2.0, 3.0
    rgb = lambda r: r.color[..., :3]  # noqa: E731
    np.testing.assert_allclose(rgb(both) - rgb(none), (rgb(one) - rgb(none)) + (rgb(two) - rgb(none)), atol=2e-5)
    p = _points(scene, both)
    floor = (both.depth < 1e9) & (np.abs(np.nan_to_num(p, nan=9.0)[..., 2]) < 1e-3)
    for lamp, alone in ((first, one), (second, two)):
        light = _light(lamp)
        share = _visible_share(p[floor], light, 0.0)
        away = _edge_distance(p[floor], light) > 0.02  # (a third of a pixel)
        added = (rgb(alone) - rgb(none))[floor]
        assert (share[away] == 0.0).sum() > 100 and (share[away] == 1.0).sum() > 1000
        assert np.abs(added[away & (share == 0.0)]).max() < 1e-5, f"{lamp.name} lights its own shadow"
        colour = np.array(lamp.data.color) * (0.72, 0.70, 0.66)  # times the clay albedo
        view = scenes_ref.matrix(scene.camera)[:3, 3] - p[floor]
        half = light + view / np.linalg.norm(view, axis=-1, keepdims=True)
        matte = half[:, 2] / np.linalg.norm(half, axis=-1) < 0.9  # clear of the (white) highlight
        lit = added[away & (share == 1.0) & matte]
        np.testing.assert_allclose(lit / lit[:, 1:2], np.broadcast_to(colour / colour[1], lit.shape), rtol=1e-3)
    # nine lamps: the ninth by name is left out, and said so
    extra = []
    for i in range(7):
        lamp = builder.bpy.data.objects.new(f"Z{i}", builder.bpy.data.lights.new(f"Z{i}", "SUN"))
        scene.collection.objects.link(lamp)
        builder.objects.append(lamp)
        extra.append(lamp)
    first.hide_render = second.hide_render = False
    _, problems = render(scene, samples=1)
    assert [(p.name, p.message) for p in problems] == [
        ("Z6", "does not light the SDF scene: it takes the first 8 lamps in the Outliner's order")]


def _ambient_share(builder, render, samples, **settings):
    """What the ambient light keeps with ambient occlusion on: (AO on) /
    (AO off), with the sun off, per pixel; and the floor points."""
    scene = builder.scene
    scene.sdf.shadows = False
    for k, v in settings.items():
        setattr(scene.sdf, k, v)
    scene.sdf.ambient_occlusion = True
    on, _ = render(scene, samples=samples)
    scene.sdf.ambient_occlusion = False
    off, _ = render(scene, samples=samples)
    p = _points(scene, off)
    floor = (off.depth < 1e9) & (np.abs(np.nan_to_num(p, nan=9.0)[..., 2]) < 1e-3)
    # pixels whose neighbours are floor too: no silhouette inside the pixel
    inner = floor.copy()
    inner[1:-1, 1:-1] &= floor[:-2, 1:-1] & floor[2:, 1:-1] & floor[1:-1, :-2] & floor[1:-1, 2:]
    inner[[0, -1], :] = inner[:, [0, -1]] = False
    return on.color[..., 1][inner] / off.color[..., 1][inner], p[inner]


@pytest.mark.parametrize("kind", ["PRIMITIVE", "ALGEBRAIC"])
def test_ambient_occlusion_is_the_open_share_of_the_hemisphere(builder, ext_mod, kind):
    """Beside a unit ball resting on the floor, the cosine-weighted share of
    the sky the ball leaves open is 1 - (R/d)^2 cos(theta) = 1 - 1/d^3 (d
    from the point to the ball's centre; the ball lies wholly above every
    floor point's horizon). The bake's AO converges to it, the ball a
    primitive or an algebraic surface (whose AO rays take its directional
    steps); past AO Distance the ball darkens nothing."""
    sun = _ball_on_floor(builder, 120, 90)
    sun.data.energy = 0.0
    if kind == "ALGEBRAIC":
        ball = next(o for o in builder.objects if o.name == "Ball")
        ball.sdf.kind, ball.sdf.polynomial, ball.sdf.mode, ball.sdf.bound_radius = \
            "ALGEBRAIC", "x^2 + y^2 + z^2 - 1", "SOLID", 1.2
    render = ext_mod("addon.blender.bake").render_scene
    share, p = _ambient_share(builder, render, 32, ao_distance=8.0, ao_samples=8)
    d = np.linalg.norm(p - (0.0, 0.0, 1.0), axis=-1)
    exact = 1.0 - 1.0 / d ** 3
    err = share - exact
    near = d < 2.0
    print("floor pixels", share.size, "near", near.sum(), "mean signed error", err.mean(), "mean abs", np.abs(err).mean(),
          "near mean signed", err[near].mean(), "p99 abs", np.percentile(np.abs(err), 99))
    # measured (llvmpipe, 32 samples of 8 rays; primitive, algebraic): mean
    # signed error 0.0006, 0.0004; mean abs 0.0033, 0.0034; within d < 2
    # mean signed -0.0004, -0.0016; p99 abs 0.015, 0.015
    assert near.sum() > 300 and share.size > 5000
    assert abs(err.mean()) <= 0.003 and np.abs(err).mean() <= 0.005 and abs(err[near].mean()) <= 0.005
    assert np.percentile(np.abs(err), 99) <= 0.025
    # a short AO distance: points farther than it from the ball keep all the sky
    share, p = _ambient_share(builder, render, 4, ao_distance=0.5, ao_samples=4)
    gap = np.linalg.norm(p - (0.0, 0.0, 1.0), axis=-1) - 1.0
    far, close = gap > 0.55, gap < 0.3
    assert far.sum() > 3000 and close.sum() > 30
    np.testing.assert_array_equal(share[far], 1.0)
    assert share[close].mean() < 0.9


def test_the_viewport_accumulates_ambient_occlusion_as_the_bake_does(builder, ext_mod):
    """The viewport's progressive passes refine AO as they refine edges:
    after one full pass the floor's AO is noisy, after 15 samples it is
    within the bake's error of the exact share, and it got there steadily."""
    from test_viewport import _read_accum, camera_matrices
    from viewport_util import overlay_frame

    overlay = ext_mod("addon.blender.overlay")
    sun = _ball_on_floor(builder, 96, 72)
    sun.data.energy = 0.0
    scene = builder.scene
    scene.sdf.shadows, scene.sdf.ao_distance, scene.sdf.ao_samples = False, 8.0, 4
    scene.render.film_transparent = True
    scene.sdf.viewport_samples = 15
    vm, pm = camera_matrices(scene, 96, 72)
    accum = {}
    for ao in (False, True):
        scene.sdf.ambient_occlusion = ao
        state = overlay.ViewState()
        seen = {}
        for _ in range(10):
            overlay_frame(overlay, scene, vm, pm, 96, 72, state, passes=1)
            if state.schedule.samples_done and state.schedule.samples_done not in seen:
                seen[state.schedule.samples_done] = _read_accum(state)[..., 1]
        assert state.schedule.converged
        accum[ao] = seen
    off = accum[False][15]
    bake_off, _ = ext_mod("addon.blender.bake").render_scene(scene, samples=1)
    p = _points(scene, bake_off)
    floor = (bake_off.depth < 1e9) & (np.abs(np.nan_to_num(p, nan=9.0)[..., 2]) < 1e-3)
    floor[1:-1, 1:-1] &= floor[:-2, 1:-1] & floor[2:, 1:-1] & floor[1:-1, :-2] & floor[1:-1, 2:]
    exact = 1.0 - 1.0 / np.linalg.norm(p[floor] - (0.0, 0.0, 1.0), axis=-1) ** 3
    errs = {n: np.abs(accum[True][n][floor] / off[floor] - exact).mean() for n in (1, 3, 7, 15)}
    print("mean abs AO error after n samples", errs)
    # measured (llvmpipe, 4 rays a sample): 0.037 after 1 sample, 0.027
    # after 3, 0.020 after 7, 0.0093 after 15
    assert errs[1] > errs[3] > errs[7] > errs[15] and errs[15] <= 0.5 * errs[1] and errs[15] <= 0.012


@pytest.mark.parametrize("angle", [0.0, 10.0])
def test_algebraic_surfaces_cast_shadows_with_their_safe_steps(builder, ext_mod, angle):
    """The ball as an algebraic surface (x^2 + y^2 + z^2 - 1, solid): its
    shadow rays step with its directional estimator, which never passes a
    root, and sample the lamp's disc. At Angle 0 the floor is lit or not as
    the ray-ball test says; at 10 degrees the mean over 32 samples follows
    the exact visible share of the disc."""
    sun = _ball_on_floor(builder, 120, 90)
    ball = next(o for o in builder.objects if o.name == "Ball")
    ball.sdf.kind, ball.sdf.polynomial, ball.sdf.mode, ball.sdf.bound_radius = \
        "ALGEBRAIC", "x^2 + y^2 + z^2 - 1", "SOLID", 1.2
    sun.data.energy = 3.0
    render = ext_mod("addon.blender.bake").render_scene
    samples = 1 if angle == 0.0 else 32
    got, exact, p = _floor_lit_share(builder, render, sun, math.radians(angle), samples)
    err = np.abs(got - exact)
    if angle == 0.0:
        wrong = (err > 1e-3) & (_edge_distance(p, _light(sun)) > 0.02)
        print("pixels", got.size, "shadowed", (exact == 0).sum(), "wrong away from the edge", wrong.sum())
        # measured (llvmpipe): 0 pixels wrong more than a third of a pixel off the edge
        assert wrong.sum() == 0 and (exact == 0.0).sum() > 200
        return
    penumbra = (exact > 0.02) & (exact < 0.98)
    print("penumbra pixels", penumbra.sum(), "error mean", err[penumbra].mean(), "signed", (got - exact)[penumbra].mean(),
          "p95", np.percentile(err[penumbra], 95), "outside the penumbra max", err[~penumbra].max())
    # measured (llvmpipe, 32 samples): error mean 0.034, signed 0.011, p95
    # 0.082 (sampling noise); outside the penumbra at most 0.11, at its rim
    assert penumbra.sum() > 150
    assert err[penumbra].mean() <= 0.05 and abs((got - exact)[penumbra].mean()) <= 0.02
    assert err[~penumbra].max() <= 0.15


_GYROID = """
float map(vec3 p)
{
    vec3 q = p * 5.0;
    return abs(dot(sin(q), cos(q.yzx))) / 5.0 - 0.06;
}

float sdf(vec3 p)
{
    return max(map(p), length(p) - 1.0);
}
"""


def _gyroid_ball(p):
    """The field of _GYROID in float64 (a gyroid sheet clipped to the unit ball)."""
    q = 5.0 * p
    sheet = np.abs(np.sum(np.sin(q) * np.cos(q[..., [1, 2, 0]]), axis=-1)) / 5.0 - 0.06
    return np.maximum(sheet, np.linalg.norm(p, axis=-1) - 1.0)


def test_shadow_rays_that_run_out_of_steps_do_not_leak_light(builder, ext_mod):
    """The gyroid shell of scenes/custom_glsl.py (a field with Lipschitz 2.5,
    thin sheets) under a Sun of Angle 0: every floor pixel is lit exactly
    where a float64 march of the same field from it towards the lamp meets
    nothing, but for a band where that ray passes within 0.004 of the sheet.
    Shadow rays that ran out of their 256 steps along the sheets counted as
    clear and lit specks inside the shadow (16 of them in the demo scene's
    bake)."""
    text = builder.bpy.data.texts.new("gyroid test")
    text.from_string(_GYROID)
    centre = np.array([0.0, 0.0, 1.05])
    builder.empty("Gyroid", "CUSTOM", location=tuple(centre), text=text, lipschitz=2.5, specular=0.0)
    builder.empty("Floor", "PRIMITIVE", primitive="PLANE", specular=0.0)
    eye = (3.2, -3.6, 2.6)
    builder.camera(eye, scenes_ref.look_at(eye, (0.0, 0.0, 0.9)), lens=50, width=320, height=240)
    sun = builder.bpy.data.objects.new("Key", builder.bpy.data.lights.new("Key", "SUN"))
    builder.scene.collection.objects.link(sun)
    builder.objects.append(sun)
    sun.rotation_euler = (math.radians(35), math.radians(15), math.radians(-40))
    sun.data.energy = 3.0
    builder.update()
    got, _, p = _floor_lit_share(builder, ext_mod("addon.blender.bake").render_scene, sun, 0.0)
    light = _light(sun)
    def march(points):
        """Whether the ray from each point towards the lamp meets the field
        marched over its Lipschitz bound in float64, and how near it passes."""
        t = np.full(len(points), 1e-3)
        closest = np.full(len(points), np.inf)
        active = np.ones(len(points), bool)
        blocked = np.zeros(len(points), bool)
        for _ in range(4000):
            idx = np.flatnonzero(active)
            if not len(idx):
                break
            q = points[idx] + light * t[idx, None] - centre
            h = _gyroid_ball(q) / 2.5
            hit = h < 1e-7
            closest[idx] = np.minimum(closest[idx], np.where(hit, closest[idx], h))
            gone = (np.linalg.norm(q, axis=-1) > 1.1) & (q @ light > 0.0)
            blocked[idx[hit]] = True
            active[idx[hit | gone]] = False
            t[idx] += np.maximum(h, 1e-6)
        assert not active.any()
        return blocked, closest

    blocked, closest = march(p)
    clear = ~blocked & (closest > 0.004)
    # shadowed well inside: the rays from four points 0.004 aside are blocked too
    a = np.cross(light, (1.0, 0.0, 0.0))
    a /= np.linalg.norm(a)
    b = np.cross(light, a)
    shadowed = blocked.copy()
    for offset in (a, -a, b, -b):
        shadowed[blocked] &= march(p[blocked] + 0.004 * offset)[0]
    wrong_lit = shadowed & (got > 0.5)
    wrong_dark = clear & (got < 0.5)
    print("floor", len(p), "shadowed", shadowed.sum(), "clear", clear.sum(), "lit in shadow", wrong_lit.sum(),
          "dark in light", wrong_dark.sum())
    assert shadowed.sum() > 2000 and clear.sum() > 10000
    # measured (llvmpipe): none either way (2 lit in shadow before, at 320x240)
    assert wrong_lit.sum() == 0 and wrong_dark.sum() <= 2


def test_the_highlight_sits_at_the_half_vector_and_is_gated_by_the_light(builder, ext_mod):
    """Shading against its formulas: the glossy part of a ball (its image at
    specular 0.5 less the matte one, shadows off) peaks where the surface
    normal is the half vector of the sun and the view (within a pixel's
    turn of the normal), and is zero wherever the sun is below the horizon
    of the surface (n . l < 0): the lobe is gated by the light."""
    sun = _ball_on_floor(builder, width=160, height=120)
    builder.scene.objects["Floor"].hide_render = True  # the ball alone: its normals are analytic
    builder.scene.sdf.shadows = False
    builder.scene.sdf.samples = 1
    bake = ext_mod("addon.blender.bake")
    builder.scene.objects["Ball"].sdf.roughness = 0.3
    matte, _ = bake.render_scene(builder.scene, samples=1)
    builder.scene.objects["Ball"].sdf.specular = 0.5
    glossy, _ = bake.render_scene(builder.scene, samples=1)
    hit = (matte.depth < 1e9) & (glossy.depth < 1e9)
    assert hit.mean() > 0.05
    p = _points(builder.scene, glossy)
    n = np.where(hit[..., None], p - np.array([0.0, 0.0, 1.0]), np.nan)  # the unit ball's analytic normal
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    l = _light(sun)
    eye = scenes_ref.matrix(builder.scene.camera)[:3, 3]
    v = eye - p
    v /= np.linalg.norm(v, axis=-1, keepdims=True)
    extra = (glossy.color[..., :3] - matte.color[..., :3]).sum(axis=-1)
    # the gate: no glossy light where the sun is below the surface's horizon (away from the terminator,
    # and from the limb, where a normal from the depth is not the pixel's)
    dark = hit & ~scenes_ref.silhouette_band(hit) & (np.einsum("hwi,i->hw", np.nan_to_num(n), l) < -0.05)
    assert dark.sum() > 100 and np.abs(extra[dark]).max() < 1e-6
    # the peak: at the half vector
    half = l + v
    half /= np.linalg.norm(half, axis=-1, keepdims=True)
    peak = np.unravel_index(np.nanargmax(np.where(hit, extra, -np.inf)), extra.shape)
    off = np.degrees(np.arccos(np.clip(float(n[peak] @ half[peak]), -1.0, 1.0)))
    # a pixel's turn of the unit ball's normal: its footprint at the ball's distance (35 mm on 36 mm, 160 px)
    per_pixel = np.degrees(36.0 / 35.0 / 160 * np.linalg.norm(eye - np.array([0.0, 0.0, 1.0])))
    print(f"highlight peak {off:.2f} degrees from the half vector; a pixel turns the normal {per_pixel:.2f}")
    assert extra[peak] > 0.05 and off < per_pixel, (off, per_pixel)
