# SPDX-License-Identifier: GPL-3.0-or-later
"""The paper's Figure 2b: a meta-surface of 2 spheres, 1 cube, 1 torus and 1
plane. Their fields add up, metaball style (obj.sdf.operation = 'META'), so
the pieces flow into each other and into the ground where they come close.

Bake it: ./sdf bake scenes/figure2b_meta.py --out out/figure2b_meta.exr
"""
import math

import bpy
from mathutils import Vector

scene = bpy.context.scene


def sdf_empty(name, kind, location=(0, 0, 0), rotation=(0, 0, 0), scale=(1, 1, 1), parent=None, **props):
    """An empty that takes part in the SDF scene with the given obj.sdf values."""
    obj = bpy.data.objects.new(name, None)
    scene.collection.objects.link(obj)
    obj.location, obj.rotation_euler, obj.scale = location, rotation, scale
    obj.parent = parent
    obj.sdf.kind = kind
    for key, value in props.items():
        setattr(obj.sdf, key, value)
    return obj


# Blend is the field radius: how far each operand's field reaches. Colours
# blend with the fields' weights where the pieces flow together.
meta = sdf_empty("Meta", "OPERATION", operation="META", blend=0.25)
sdf_empty("Meta.1 Big sphere", "PRIMITIVE", parent=meta, location=(-1.0, 0.2, 0.75), primitive="SPHERE", radius=0.8, color=(0.85, 0.25, 0.2))
sdf_empty("Meta.2 Small sphere", "PRIMITIVE", parent=meta, location=(0.35, 0.55, 1.05), primitive="SPHERE", radius=0.5, color=(0.95, 0.7, 0.15))
sdf_empty("Meta.3 Cube", "PRIMITIVE", parent=meta, location=(1.45, -0.5, 0.55), rotation=(0.0, 0.0, 0.6),
          primitive="BOX", size=(0.5, 0.5, 0.5), rounding=0.04, color=(0.2, 0.5, 0.85))
sdf_empty("Meta.4 Torus", "PRIMITIVE", parent=meta, location=(-0.25, -1.45, 0.5), rotation=(math.radians(70), 0.0, 0.3),
          primitive="TORUS", radius=0.6, minor_radius=0.17, color=(0.3, 0.7, 0.35))
sdf_empty("Meta.5 Ground", "PRIMITIVE", parent=meta, primitive="PLANE", color=(0.7, 0.68, 0.64))

cam = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
scene.collection.objects.link(cam)
cam.location = (4.6, -5.6, 3.3)
cam.rotation_euler = (Vector((0.0, -0.2, 0.55)) - cam.location).to_track_quat("-Z", "Y").to_euler()
cam.data.lens = 45
scene.camera = cam

sun = bpy.data.objects.new("Sun", bpy.data.lights.new("Sun", "SUN"))
scene.collection.objects.link(sun)
sun.rotation_euler = (math.radians(45), math.radians(15), math.radians(-50))
sun.data.energy = 3.0

scene.render.resolution_x, scene.render.resolution_y = 640, 480
scene.view_settings.view_transform = "AgX"
