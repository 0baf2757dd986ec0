# SPDX-License-Identifier: GPL-3.0-or-later
"""``./sdf bench mesh-figure``: docs/mesh_cycles.png, the bracket scene
(scenes/bracket.py) as the SDF renderer bakes it beside its converted mesh
(Convert to Mesh at 192 cells, smooth by angle, with its colour material)
rendered by Cycles on the CPU with the same camera, sun and World, with
four bounces. The table stays an SDF plane on the left; on the right it is a
mesh square of the same clay."""
from __future__ import annotations

import importlib
import os
import runpy
import sys
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "tests"))
import cycles_ref  # noqa: E402  (the tests' Cycles twin)
from reference import srgb_oetf  # noqa: E402

WIDTH, HEIGHT = 480, 360
RESOLUTION = 192


def run(root: str, module: str) -> int:
    import bpy
    import OpenImageIO as oiio

    bake = importlib.import_module(module + ".addon.blender.bake")
    meshing = importlib.import_module(module + ".addon.blender.meshing")
    ir = importlib.import_module(module + ".addon.core.ir")
    scene = bpy.data.scenes.new("mesh figure")
    with bpy.context.temp_override(scene=scene):
        runpy.run_path(os.path.join(root, "scenes", "bracket.py"), run_name="__main__")
    scene.render.resolution_x, scene.render.resolution_y = WIDTH, HEIGHT
    world = bpy.data.worlds.new("mesh figure")
    world.color = (0.45, 0.5, 0.55)
    if world.node_tree is not None:
        bg = next(n for n in world.node_tree.nodes if n.type == "BACKGROUND")
        bg.inputs["Color"].default_value = (0.45, 0.5, 0.55, 1.0)
        bg.inputs["Strength"].default_value = 1.0
    scene.world = world
    scene.sdf.ambient_occlusion, scene.sdf.ao_distance = True, 100.0
    layer = scene.view_layers[0]
    with bpy.context.temp_override(scene=scene, view_layer=layer):
        layer.update()
        t0 = time.perf_counter()
        ours, problems = bake.render_scene(scene, samples=32)
        t_bake = time.perf_counter() - t0
        t0 = time.perf_counter()
        mesh = meshing.mesh_scene(scene, resolution=RESOLUTION, object_name="Bracket")
        t_mesh = time.perf_counter() - t0
    clay = tuple(ir.DEFAULT_SURFACE[:3])
    twin = cycles_ref.Twin(scene, [("PLANE", np.eye(4), clay, ir.DEFAULT_SURFACE[3], ir.DEFAULT_SURFACE[4])],
                           samples=128)
    c = twin.twin.cycles
    c.max_bounces = c.diffuse_bounces = c.glossy_bounces = 4
    obj = meshing.mesh_object(mesh, "Bracket Mesh", twin.twin.collection, smooth=True)
    try:
        t0 = time.perf_counter()
        cycles = twin.render()
        t_cycles = time.perf_counter() - t0
    finally:
        bpy.data.batch_remove([obj, obj.data])
        twin.remove()
        bpy.data.scenes.remove(scene)
        bpy.data.worlds.remove(world)
    left = np.clip(srgb_oetf(ours.color[..., :3].astype(np.float64)), 0.0, 1.0)
    right = np.clip(srgb_oetf(cycles[..., :3]), 0.0, 1.0)
    gap = np.ones((HEIGHT, 8, 3))
    image = np.concatenate([left, gap, right], axis=1)
    path = os.path.join(root, "docs", "mesh_cycles.png")
    out = oiio.ImageOutput.create(path)
    spec = oiio.ImageSpec(image.shape[1], image.shape[0], 3, oiio.UINT8)
    out.open(path, spec)
    out.write_image(np.round(image * 255.0).astype(np.uint8))
    out.close()
    print(f"mesh figure: {path}; SDF bake {t_bake:.1f} s (32 samples), mesh {len(mesh.triangles)} triangles in "
          f"{t_mesh:.1f} s, Cycles {t_cycles:.1f} s (128 samples, 4 bounces); problems: {problems or 'none'}")
    return 0
