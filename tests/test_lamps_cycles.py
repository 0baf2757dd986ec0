# SPDX-License-Identifier: GPL-3.0-or-later
"""Every lamp type, the World and the Principled highlight against Cycles:
the same scene (a matte floor and ball, the same camera, lamps and World)
rendered by Cycles with no bounces (cycles_ref.py), and the analytic
inverse-square law."""
from __future__ import annotations

import math

import bpy
import numpy as np
import pytest
from mathutils import Vector

import cycles_ref
import scenes_ref

W, H = 80, 60
ALBEDO = (0.8, 0.8, 0.8)


def _world(builder, color=(0.0, 0.0, 0.0), strength=1.0):
    world = bpy.data.worlds.new(f"{builder.scene.name} world")
    world.color = color if strength else (0.0, 0.0, 0.0)
    if world.node_tree is None:  # 4.x: a World uses nodes only when asked (then world.color is its colour)
        world.color = tuple(c * strength for c in color)
    else:
        bg = next(n for n in world.node_tree.nodes if n.type == "BACKGROUND")
        bg.inputs["Color"].default_value = (*color, 1.0)
        bg.inputs["Strength"].default_value = strength
    builder.scene.world = world
    _WORLDS.append(world)
    return world


_WORLDS: list = []


@pytest.fixture(autouse=True)
def _forget_worlds():
    yield
    while _WORLDS:
        bpy.data.worlds.remove(_WORLDS.pop())


def _floor_and_ball(builder, ball=True, specular=0.0, roughness=0.5, albedo=ALBEDO):
    builder.empty("Floor", "PRIMITIVE", primitive="PLANE", color=albedo, specular=specular, roughness=roughness)
    shapes = [("PLANE", np.eye(4), albedo, specular, roughness)]
    if ball:
        builder.empty("Ball", "PRIMITIVE", location=(0.0, 0.0, 1.0), primitive="SPHERE", radius=1.0, color=albedo,
                      specular=specular, roughness=roughness)
        m = np.eye(4)
        m[2, 3] = 1.0
        shapes.append(("SPHERE", m, albedo, specular, roughness))
    eye = (0.5, -7.5, 5.5)
    builder.camera(eye, scenes_ref.look_at(eye, (0.4, 0.8, 0.2)), lens=30, width=W, height=H)
    return shapes


def _lamp(builder, kind, location, target=(0.0, 0.0, 0.5), **data):
    lamp = builder.bpy.data.objects.new(f"Lamp {kind}", builder.bpy.data.lights.new(f"Lamp {kind}", kind))
    builder.scene.collection.objects.link(lamp)
    builder.objects.append(lamp)
    lamp.location = location
    lamp.rotation_euler = (Vector(location) - Vector(target)).to_track_quat("Z", "Y").to_euler()
    for k, v in data.items():
        setattr(lamp.data, k, v)
    return lamp


LAMPS = {
    "sun": ("SUN", (3.0, -2.0, 6.0), dict(energy=3.0, angle=math.radians(10))),
    "point": ("POINT", (2.0, -1.0, 4.0), dict(energy=600.0, shadow_soft_size=0.0)),
    "point radius": ("POINT", (1.8, -1.2, 3.2), dict(energy=500.0, shadow_soft_size=0.6)),
    "point sphere": ("POINT", (1.8, -1.2, 3.2), dict(energy=500.0, shadow_soft_size=0.6, use_soft_falloff=False)),
    "spot": ("SPOT", (2.0, -2.5, 4.0), dict(energy=2500.0, shadow_soft_size=0.15, spot_size=math.radians(80),
                                           spot_blend=0.3)),
    "square": ("AREA", (1.6, -1.0, 3.4), dict(energy=400.0, shape="SQUARE", size=1.5)),
    "rectangle": ("AREA", (1.6, -1.0, 3.4), dict(energy=400.0, shape="RECTANGLE", size=2.0, size_y=0.6)),
    "disk": ("AREA", (1.6, -1.0, 3.4), dict(energy=400.0, shape="DISK", size=1.4)),
    "ellipse": ("AREA", (1.6, -1.0, 3.4), dict(energy=400.0, shape="ELLIPSE", size=1.8, size_y=0.8)),
}


def _points(builder, result):
    """World hit points of the pixel-centre rays (planar depth counts from the camera's position)."""
    h, w = result.depth.shape
    _, dirs = scenes_ref.camera_rays(builder.scene, w, h)
    cam = scenes_ref.matrix(builder.scene.camera)
    forward = -cam[:3, 2] / np.linalg.norm(cam[:3, 2])
    return cam[:3, 3] + dirs * (result.depth / (dirs @ forward))[..., None]


def _floor_mask(builder, result):
    return (result.depth < 1e9) & (np.abs(_points(builder, result)[..., 2]) < 1e-3)


def _agreement(builder, ext_mod, shapes, samples=32, cycles_samples=128):
    """(ours, Cycles, floor mask away from edges) for the builder's scene."""
    builder.update()
    ours, problems = ext_mod("addon.blender.bake").render_scene(builder.scene, samples=samples)
    assert problems == []
    twin = cycles_ref.Twin(builder.scene, shapes, samples=cycles_samples)
    try:
        cycles = twin.render()
    finally:
        twin.remove()
    floor = _floor_mask(builder, ours) & ~cycles_ref.edges(cycles) & ~cycles_ref.edges(ours.color)
    return ours.color[..., :3].astype(np.float64), cycles[..., :3], floor


def _errors(ours, cycles, mask):
    peak = cycles[mask].max()
    lit = mask & (cycles.mean(-1) > 0.05 * peak)
    rel = np.abs(ours[lit] - cycles[lit]).mean(-1) / cycles[lit].mean(-1)
    dark = mask & (cycles.max(-1) < 2e-3 * peak)
    return rel, lit, dark, peak


@pytest.mark.parametrize("name", list(LAMPS))
def test_each_lamp_lights_the_floor_as_cycles_does(builder, ext_mod, name):
    """A matte floor and ball (specular 0) under one lamp and a black World:
    the floor's radiance, away from shadow edges, within a median 3 % and a
    90th percentile 10 % of Cycles'; no light where Cycles has none."""
    kind, location, data = LAMPS[name]
    shapes = _floor_and_ball(builder)
    _world(builder, strength=0.0)
    _lamp(builder, kind, location, **data)
    ours, cycles, floor = _agreement(builder, ext_mod, shapes)
    rel, lit, dark, peak = _errors(ours, cycles, floor)
    print(name, "median", np.median(rel), "p90", np.percentile(rel, 90), "lit", lit.sum(), "dark", dark.sum(),
          "ours in the dark", ours[dark].max() / peak if dark.any() else None)
    assert lit.sum() > 600
    # measured (llvmpipe, 80 x 60, Cycles 128 samples, ours 32), median / p90
    # of the relative error: sun 4e-5 / 1e-4, point 0.0036 / 0.016, point
    # with a radius 0.0042 / 0.015 (disk) and 0.0042 / 0.016 (sphere), spot
    # 0.0089 / 0.012, square 0.0040 / 0.012, rectangle 0.0036 / 0.010, disk
    # 0.0079 / 0.018, ellipse 0.0075 / 0.018; the bars:
    assert np.median(rel) <= 0.03 and np.percentile(rel, 90) <= 0.10
    if dark.any():
        assert ours[dark].max() <= 0.01 * peak


def test_the_world_lights_as_a_uniform_environment(builder, ext_mod):
    """A uniform World and no lamp, ambient occlusion on with a reach past
    the scene: the floor (darker near the ball, which hides part of the sky)
    as Cycles renders it; the background is the World's colour."""
    shapes = _floor_and_ball(builder)
    _world(builder, (0.4, 0.45, 0.5), 1.5)
    s = builder.scene.sdf
    s.ambient_occlusion, s.ao_distance, s.ao_samples = True, 100.0, 8
    ours, cycles, floor = _agreement(builder, ext_mod, shapes)
    rel, lit, _, _ = _errors(ours, cycles, floor)
    print("world median", np.median(rel), "p90", np.percentile(rel, 90))
    # measured: median 0.0039, p90 0.012
    assert lit.sum() > 1000
    assert np.median(rel) <= 0.03 and np.percentile(rel, 90) <= 0.10
    sky = np.array([0.4, 0.45, 0.5]) * 1.5
    cam = builder.scene.camera
    cam.rotation_euler = scenes_ref.look_at(cam.location, (0.0, 10.0, 6.0))  # up at the sky
    builder.update()
    result, _ = ext_mod("addon.blender.bake").render_scene(builder.scene, samples=1)
    miss = result.depth >= 1e9
    assert miss.sum() > 100
    np.testing.assert_allclose(result.color[miss][:, :3], np.broadcast_to(sky, (miss.sum(), 3)), rtol=1e-6)


def _highlight(image, mask):
    """The peak of a highlight and its width at half the peak, in pixels,
    along the row and the column through it (linear between pixels)."""
    y = np.where(mask, image.mean(-1), 0.0)
    r, c = np.unravel_index(np.argmax(y), y.shape)
    peak = y[r, c]

    def width(line, i):
        half = 0.5 * peak
        lo = i
        while lo > 0 and line[lo - 1] >= half:
            lo -= 1
        hi = i
        while hi < len(line) - 1 and line[hi + 1] >= half:
            hi += 1
        left = lo - (line[lo] - half) / max(line[lo] - line[lo - 1], 1e-12) if lo > 0 else lo
        right = hi + (line[hi] - half) / max(line[hi] - line[hi + 1], 1e-12) if hi < len(line) - 1 else hi
        return right - left

    return peak, width(y[r], c), width(y[:, c], r)


@pytest.mark.parametrize("roughness", [0.3, 0.7])
def test_the_highlight_is_the_principled_bsdfs(builder, ext_mod, roughness):
    """A ball of specular 0.5 under a Sun: with a black base colour (the
    lobe alone) its highlight's peak and width match Cycles' Principled BSDF
    to 10 %; with a grey base, the whole ball (the base under the lobe
    included) to a median of 3 %."""
    builder.empty("Ball", "PRIMITIVE", location=(0.0, 0.0, 1.0), primitive="SPHERE", radius=1.0,
                  color=(0.0, 0.0, 0.0), specular=0.5, roughness=roughness)
    m = np.eye(4)
    m[2, 3] = 1.0
    eye = (0.0, -6.0, 1.5)
    builder.camera(eye, scenes_ref.look_at(eye, (0.0, 0.0, 1.0)), lens=110, width=120, height=120)
    _world(builder, strength=0.0)
    _lamp(builder, "SUN", (2.0, -4.0, 3.0), energy=4.0, angle=0.0)
    shapes = [("SPHERE", m, (0.0, 0.0, 0.0), 0.5, roughness)]
    builder.update()
    bake = ext_mod("addon.blender.bake")
    ours, _ = bake.render_scene(builder.scene, samples=16)
    twin = cycles_ref.Twin(builder.scene, shapes, samples=128)
    try:
        cycles = twin.render()
        ball = (ours.depth < 1e9) & ~cycles_ref.edges(cycles, 0.5)
        mine = _highlight(ours.color[..., :3], ball)
        theirs = _highlight(cycles[..., :3], ball)
        print(roughness, "ours", mine, "Cycles", theirs)
        # measured (llvmpipe): peak, width along the row and the column, ours
        # against Cycles: 0.3: 1.674 / 1.654, 7.59 / 7.58, 7.57 / 7.55 px;
        # 0.7: 0.0578 / 0.0575, 49.1 / 49.0, 48.9 / 48.9 px
        for a, b in zip(mine, theirs):
            assert abs(a / b - 1.0) <= 0.10, (mine, theirs)
        grey = (0.8, 0.8, 0.8)
        builder.scene.objects["Ball"].sdf.color = grey
        twin.made[0].data.materials[0].node_tree.nodes["Principled BSDF"].inputs["Base Color"].default_value = (*grey, 1)
        ours, _ = bake.render_scene(builder.scene, samples=16)
        cycles = twin.render()
    finally:
        twin.remove()
    lit = (ours.depth < 1e9) & ~cycles_ref.edges(cycles, 0.5) & (cycles[..., :3].mean(-1) > 0.02)
    rel = np.abs(ours.color[..., :3][lit] - cycles[..., :3][lit]).mean(-1) / cycles[..., :3][lit].mean(-1)
    print(roughness, "grey ball median", np.median(rel), "p90", np.percentile(rel, 90))
    # measured: median 0.0072 (0.3), 0.0081 (0.7)
    assert lit.sum() > 5000 and np.median(rel) <= 0.03


@pytest.mark.parametrize("off", ["visible_diffuse", "visible_glossy"])
def test_a_lamps_ray_visibility_turns_off_its_diffuse_or_its_glossy_light(builder, ext_mod, off):
    """A grey ball of specular 0.5 under a Sun whose object has Diffuse or
    Glossy ray visibility off: it lights only the other part, as in Cycles
    (the same scene, the same flag), and the image differs from the lamp's
    full light."""
    builder.empty("Ball", "PRIMITIVE", location=(0.0, 0.0, 1.0), primitive="SPHERE", radius=1.0,
                  color=(0.8, 0.8, 0.8), specular=0.5, roughness=0.3)
    m = np.eye(4)
    m[2, 3] = 1.0
    eye = (0.0, -6.0, 1.5)
    builder.camera(eye, scenes_ref.look_at(eye, (0.0, 0.0, 1.0)), lens=110, width=80, height=80)
    _world(builder, strength=0.0)
    sun = _lamp(builder, "SUN", (2.0, -4.0, 3.0), energy=4.0, angle=0.0)
    builder.update()
    bake = ext_mod("addon.blender.bake")
    full, _ = bake.render_scene(builder.scene, samples=16)
    setattr(sun, off, False)
    builder.update()
    ours, _ = bake.render_scene(builder.scene, samples=16)
    twin = cycles_ref.Twin(builder.scene, [("SPHERE", m, (0.8, 0.8, 0.8), 0.5, 0.3)], samples=128)
    try:
        cycles = twin.render()
    finally:
        twin.remove()
    ball = (ours.depth < 1e9) & ~cycles_ref.edges(cycles, 0.5)
    lit = ball & (cycles[..., :3].mean(-1) > 0.01 * cycles[..., :3][ball].mean(-1).max())
    rel = np.abs(ours.color[..., :3][lit] - cycles[..., :3][lit]).mean(-1) / cycles[..., :3][lit].mean(-1)
    changed = np.abs(full.color[..., :3] - ours.color[..., :3]).mean(-1)[ball]
    print(off, "lit", lit.sum(), "median", np.median(rel), "p90", np.percentile(rel, 90), "changed by", changed.max())
    # measured (llvmpipe): median 0.023 over the 347 pixels the lobe lights
    # (diffuse off), 0.0073 (glossy off); the image changes by up to 0.98 and 1.6
    assert lit.sum() > 100 and np.median(rel) <= (0.035 if off == "visible_diffuse" else 0.015)
    assert changed.max() > 0.5


def test_a_point_lamp_falls_off_with_the_inverse_square(builder, ext_mod):
    """A point lamp of power P over a matte floor, radius 0: radiance is
    albedo / pi * P / (4 pi) * cos / r^2 at every floor pixel (analytic)."""
    _floor_and_ball(builder, ball=False)
    _world(builder, strength=0.0)
    lamp = _lamp(builder, "POINT", (0.7, 0.4, 2.5), energy=300.0, shadow_soft_size=0.0)
    builder.update()
    result, _ = ext_mod("addon.blender.bake").render_scene(builder.scene, samples=1)
    floor = _floor_mask(builder, result)
    to = np.array(lamp.location) - _points(builder, result)
    r2 = np.sum(to * to, -1)
    expected = ALBEDO[0] / math.pi * 300.0 / (4 * math.pi) * (to[..., 2] / np.sqrt(r2)) / r2
    assert floor.sum() > 2000
    np.testing.assert_allclose(result.color[..., 0][floor], expected[floor], rtol=2e-4)


def test_a_converted_mesh_renders_in_cycles_as_the_sdf_bake(builder, ext_mod):
    """Convert to Mesh carries colour, specular and roughness: the mesh and
    its material, rendered by Cycles under the scene's sun and World, agree
    with the SDF bake of the scene pixel by pixel, away from edges."""
    cut = builder.empty("Cut", "OPERATION", operation="DIFFERENCE")
    builder.empty("Block", "PRIMITIVE", parent=cut, rotation=(0.0, 0.0, 0.5), primitive="BOX", size=(0.6, 0.6, 0.6),
                  color=(0.2, 0.6, 0.3))
    builder.empty("Hole", "PRIMITIVE", parent=cut, location=(0.25, -0.3, 0.55), primitive="SPHERE", radius=0.5)
    builder.empty("Ball", "PRIMITIVE", location=(1.3, 0.2, -0.1), primitive="SPHERE", radius=0.5,
                  color=(0.8, 0.15, 0.1), specular=0.8, roughness=0.3)
    eye = (1.5, -5.0, 2.6)
    builder.camera(eye, scenes_ref.look_at(eye, (0.6, 0.0, 0.0)), lens=60, width=2 * W, height=2 * H)
    _world(builder, color=(0.3, 0.35, 0.4), strength=0.5)
    _lamp(builder, "SUN", (3.0, -2.0, 6.0), target=(0.0, 0.0, 0.0), energy=3.0, angle=math.radians(5))
    s = builder.scene.sdf
    s.ambient_occlusion, s.ao_distance, s.ao_samples = True, 100.0, 8  # the bowl hides part of the sky, as in Cycles
    builder.update()
    ours, problems = ext_mod("addon.blender.bake").render_scene(builder.scene, samples=32)
    assert problems == []
    meshing = ext_mod("addon.blender.meshing")
    mesh = meshing.mesh_scene(builder.scene, resolution=128)
    twin = cycles_ref.Twin(builder.scene, [], samples=128)
    obj = meshing.mesh_object(mesh, "Converted", twin.twin.collection, smooth=True)
    try:
        cycles = twin.render()
    finally:
        mat = obj.data.materials[0]
        bpy.data.batch_remove([obj, obj.data, mat])
        twin.remove()
    ours_rgb, cyc = ours.color[..., :3].astype(np.float64), cycles[..., :3]
    both = (ours.depth < 1e9) & (cycles[..., 3] > 0.999)
    mask = both & ~cycles_ref.edges(cycles) & ~cycles_ref.edges(ours.color)
    rel = np.abs(ours_rgb[mask] - cyc[mask]).mean(-1) / np.maximum(cyc[mask].mean(-1), 1e-3)
    print("converted mesh", mask.sum(), "median", np.median(rel), "p90", np.percentile(rel, 90))
    # measured (160 x 120, Cycles 128 samples, ours 32, mesh at 128 cells): 3,571
    # pixels, median 0.005, p90 0.014 (without the mesh's specular and roughness: 0.015, 0.053)
    assert mask.sum() > 3000
    assert np.median(rel) < 0.015 and np.percentile(rel, 90) < 0.03
