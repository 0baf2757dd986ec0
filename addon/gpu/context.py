# SPDX-License-Identifier: GPL-3.0-or-later
"""Making Blender's GPU module usable in background mode.

Under ``blender -b`` or the bpy wheel, Blender creates its GPU context lazily
on the first draw-manager render; until then every drawing call raises. One
tiny Workbench render of a throw-away scene creates it (about 0.5 s).
"""
from __future__ import annotations

import bpy
import gpu

_ready = False


def _gpu_usable() -> bool:
    try:
        gpu.types.GPUOffScreen(1, 1).free()
        return True
    except SystemError:
        return False


def ensure_gpu() -> None:
    """Make sure the gpu module can draw; idempotent and cheap after the first call."""
    global _ready
    if _ready:
        return
    if not _gpu_usable():
        scene = bpy.data.scenes.new("sdf_gpu_init")
        cam_data = bpy.data.cameras.new("sdf_gpu_init")
        cam = bpy.data.objects.new("sdf_gpu_init", cam_data)
        try:
            scene.collection.objects.link(cam)
            scene.camera = cam
            scene.render.engine = "BLENDER_WORKBENCH"
            scene.render.resolution_x = 4
            scene.render.resolution_y = 4
            scene.render.resolution_percentage = 100
            bpy.ops.render.render(scene=scene.name)
        finally:
            bpy.data.scenes.remove(scene)
            bpy.data.objects.remove(cam)
            bpy.data.cameras.remove(cam_data)
        if not _gpu_usable():
            raise RuntimeError("Blender's GPU module could not be initialised (no OpenGL context)")
    _ready = True
