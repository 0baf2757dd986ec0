# SPDX-License-Identifier: GPL-3.0-or-later
"""A machined bracket: hard CSG with filleted unions, bored holes and a slot,
seen through an orthographic camera as a technical render.

Bake it: ./sdf bake scenes/bracket.py --out out/bracket.exr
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


part = sdf_empty("Bracket", "OPERATION", operation="DIFFERENCE")
body = sdf_empty("Bracket.1 Body", "OPERATION", parent=part, operation="UNION", blend=0.12)
sdf_empty("Body.base", "PRIMITIVE", parent=body, location=(0, 0, 0.15), primitive="BOX", size=(1.6, 0.9, 0.15),
          rounding=0.05)
sdf_empty("Body.wall", "PRIMITIVE", parent=body, location=(-1.45, 0, 0.9), primitive="BOX", size=(0.15, 0.9, 0.9),
          rounding=0.05)
sdf_empty("Body.boss", "PRIMITIVE", parent=body, location=(0.8, 0, 0.3), primitive="CYLINDER", radius=0.45,
          height=0.6)
sdf_empty("Body.rib", "PRIMITIVE", parent=body, location=(-0.9, 0, 0.55), rotation=(0, math.radians(45), 0),
          primitive="BOX", size=(0.55, 0.08, 0.35))
sdf_empty("Bracket.2 Bore", "PRIMITIVE", parent=part, location=(0.8, 0, 0.3), primitive="CYLINDER", radius=0.22,
          height=2.0)
sdf_empty("Bracket.3 Slot", "PRIMITIVE", parent=part, location=(-1.45, 0, 1.1), rotation=(0, math.radians(90), 0),
          primitive="CAPSULE", radius=0.16, height=0.9)
sdf_empty("Bracket.3 Cross slot", "PRIMITIVE", parent=part, location=(-1.45, 0, 1.1), rotation=(math.radians(90), 0, 0),
          primitive="CAPSULE", radius=0.16, height=1.1)
for i, y in enumerate((-0.55, 0.55)):
    sdf_empty(f"Bracket.4 Hole{i}", "PRIMITIVE", parent=part, location=(-0.3, y, 0.15), primitive="CYLINDER",
              radius=0.12, height=1.0)
sdf_empty("Table", "PRIMITIVE", primitive="PLANE")

cam = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
scene.collection.objects.link(cam)
cam.data.type = "ORTHO"
cam.data.ortho_scale = 4.6
cam.location = (5.0, -6.0, 4.5)
cam.rotation_euler = (Vector((0.0, 0.0, 0.5)) - cam.location).to_track_quat("-Z", "Y").to_euler()
scene.camera = cam

sun = bpy.data.objects.new("Sun", bpy.data.lights.new("Sun", "SUN"))
scene.collection.objects.link(sun)
sun.rotation_euler = (math.radians(35), 0, math.radians(-20))
sun.data.energy = 3.0

scene.render.resolution_x, scene.render.resolution_y = 640, 480
scene.view_settings.view_transform = "Standard"
