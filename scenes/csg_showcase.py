# SPDX-License-Identifier: GPL-3.0-or-later
"""CSG showcase: every primitive and every operation, on a ground plane.

Bake it: ./sdf bake scenes/csg_showcase.py --out out/csg_showcase.exr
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


sdf_empty("Ground", "PRIMITIVE", primitive="PLANE")

# A rounded box with a sphere carved out of it (DIFFERENCE: first by name minus the rest).
carved = sdf_empty("Carved", "OPERATION", location=(-2.2, 0.5, 1.0), operation="DIFFERENCE")
sdf_empty("Carved.a Box", "PRIMITIVE", parent=carved, primitive="BOX", size=(0.9, 0.9, 0.9), rounding=0.1)
sdf_empty("Carved.b Sphere", "PRIMITIVE", parent=carved, primitive="SPHERE", radius=1.15)

# The intersection of a sphere and a cylinder: a lens-capped drum.
drum = sdf_empty("Drum", "OPERATION", location=(0.3, 1.6, 0.9), operation="INTERSECTION")
sdf_empty("Drum.a Cylinder", "PRIMITIVE", parent=drum, primitive="CYLINDER", radius=0.8, height=1.8)
sdf_empty("Drum.b Sphere", "PRIMITIVE", parent=drum, primitive="SPHERE", radius=1.0)

# Two spheres and a capsule melted together (smooth union).
blob = sdf_empty("Blob", "OPERATION", location=(2.3, -0.2, 0.0), operation="UNION", blend=0.45)
sdf_empty("Blob.a Sphere", "PRIMITIVE", parent=blob, location=(0, 0, 0.7), primitive="SPHERE", radius=0.7)
sdf_empty("Blob.b Sphere", "PRIMITIVE", parent=blob, location=(0.2, 0, 1.7), primitive="SPHERE", radius=0.45)
sdf_empty("Blob.c Capsule", "PRIMITIVE", parent=blob, location=(0.0, 0, 1.0), rotation=(0, math.radians(70), 0),
          primitive="CAPSULE", radius=0.22, height=2.6)

# A torus standing on its rim, tilted, and stretched non-uniformly.
sdf_empty("Ring", "PRIMITIVE", location=(0.0, -1.4, 0.95), rotation=(math.radians(75), 0, math.radians(20)),
          scale=(1.0, 1.0, 1.4), primitive="TORUS", radius=0.7, minor_radius=0.22)

cam = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
scene.collection.objects.link(cam)
cam.location = (7.0, -8.5, 3.6)
cam.rotation_euler = (Vector((0.0, 0.2, 0.9)) - cam.location).to_track_quat("-Z", "Y").to_euler()
cam.data.lens = 42
scene.camera = cam

sun = bpy.data.objects.new("Sun", bpy.data.lights.new("Sun", "SUN"))
scene.collection.objects.link(sun)
sun.rotation_euler = (math.radians(40), math.radians(15), math.radians(-30))
sun.data.energy = 2.5

scene.render.resolution_x, scene.render.resolution_y = 640, 480
scene.view_settings.view_transform = "AgX"
