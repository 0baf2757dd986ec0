# SPDX-License-Identifier: GPL-3.0-or-later
"""The paper's Figure 2a: soft set operations over 3 tori, 3 cylinders, 2
spheres, 1 cube and 1 plane, joined by polynomial soft min/max.

Bake it: ./sdf bake scenes/figure2a_soft_csg.py --out out/figure2a_soft_csg.exr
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


# The floor melts into everything standing on it; each group has a colour,
# and the soft unions blend colours as they blend shapes.
world = sdf_empty("World", "OPERATION", operation="UNION", blend=0.35, color=(0.62, 0.6, 0.56))
sdf_empty("World.0 Floor", "PRIMITIVE", parent=world, primitive="PLANE")

# Three tori stacked around a post, softly unioned.
tower = sdf_empty("World.1 Tower", "OPERATION", parent=world, location=(-2.0, 0.0, 0.0), operation="UNION", blend=0.25,
                  color=(0.75, 0.32, 0.12))
sdf_empty("Tower.post", "PRIMITIVE", parent=tower, location=(0, 0, 1.2), primitive="CYLINDER", radius=0.28, height=2.4)
for i, z in enumerate((0.35, 1.05, 1.75)):
    sdf_empty(f"Tower.ring{i}", "PRIMITIVE", parent=tower, location=(0, 0, z), primitive="TORUS",
              radius=0.75 - 0.15 * i, minor_radius=0.16)

# A cube with its corners softly cut away by a sphere (soft intersection).
gem = sdf_empty("World.2 Gem", "OPERATION", parent=world, location=(0.4, 1.2, 0.95), rotation=(0, 0, 0.5),
                operation="INTERSECTION", blend=0.12, color=(0.2, 0.45, 0.8))
sdf_empty("Gem.a cube", "PRIMITIVE", parent=gem, primitive="BOX", size=(0.8, 0.8, 0.8))
sdf_empty("Gem.b sphere", "PRIMITIVE", parent=gem, primitive="SPHERE", radius=1.05)

# A sphere with two crossing cylinders softly drilled through it (soft difference).
drilled = sdf_empty("World.3 Drilled", "OPERATION", parent=world, location=(2.0, -0.9, 1.0), operation="DIFFERENCE",
                    blend=0.15)
sdf_empty("Drilled.a ball", "PRIMITIVE", parent=drilled, primitive="SPHERE", radius=0.95, color=(0.85, 0.7, 0.2))
sdf_empty("Drilled.b bore x", "PRIMITIVE", parent=drilled, rotation=(0, math.radians(90), 0),
          primitive="CYLINDER", radius=0.38, height=3.0)
sdf_empty("Drilled.c bore y", "PRIMITIVE", parent=drilled, rotation=(math.radians(90), 0, 0),
          primitive="CYLINDER", radius=0.38, height=3.0)

cam = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
scene.collection.objects.link(cam)
cam.location = (6.5, -7.5, 3.8)
cam.rotation_euler = (Vector((0.0, 0.0, 0.9)) - cam.location).to_track_quat("-Z", "Y").to_euler()
cam.data.lens = 45
scene.camera = cam

sun = bpy.data.objects.new("Sun", bpy.data.lights.new("Sun", "SUN"))
scene.collection.objects.link(sun)
sun.rotation_euler = (math.radians(50), math.radians(10), math.radians(-60))
sun.data.energy = 3.0

scene.render.resolution_x, scene.render.resolution_y = 640, 480
scene.view_settings.view_transform = "AgX"
