# SPDX-License-Identifier: GPL-3.0-or-later
"""Hard cases for step estimators: a hair-thin needle (an ellipsoid 100
times longer than wide: a huge Lipschitz constant) threaded through the gap
between two spheres that almost touch (2 % of their radius), all SOLID
algebraic objects, unioned with a CSG ground plane.

Bake it: ./sdf bake scenes/thin_needle.py --out out/thin_needle.exr
"""
import math

import bpy
from mathutils import Vector

scene = bpy.context.scene


def algebraic(name, polynomial, radius, location=(0, 0, 0), rotation=(0, 0, 0)):
    obj = bpy.data.objects.new(name, None)
    scene.collection.objects.link(obj)
    obj.location, obj.rotation_euler = location, rotation
    obj.sdf.kind = "ALGEBRAIC"
    obj.sdf.polynomial = polynomial
    obj.sdf.bound_radius = radius
    obj.sdf.mode = "SOLID"
    return obj


algebraic("Needle", "10000(x^2+y^2) + z^2 - 1", 1.2, location=(0.0, 0.0, 1.05), rotation=(math.radians(90), 0.0, 0.0))
algebraic("Near spheres", "((x-1.01)^2+y^2+z^2-1)((x+1.01)^2+y^2+z^2-1)", 2.5, location=(0.0, 0.0, 1.05))

ground = bpy.data.objects.new("Ground", None)
scene.collection.objects.link(ground)
ground.sdf.kind = "PRIMITIVE"
ground.sdf.primitive = "PLANE"

cam = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
scene.collection.objects.link(cam)
cam.location = (1.5, -6.5, 2.6)
cam.rotation_euler = (Vector((0.0, 0.0, 1.0)) - cam.location).to_track_quat("-Z", "Y").to_euler()
cam.data.lens = 45
scene.camera = cam

sun = bpy.data.objects.new("Sun", bpy.data.lights.new("Sun", "SUN"))
scene.collection.objects.link(sun)
sun.rotation_euler = (math.radians(45), math.radians(15), math.radians(-30))
sun.data.energy = 3.0

scene.render.resolution_x, scene.render.resolution_y = 640, 480
scene.sdf.shadows = True
scene.view_settings.view_transform = "AgX"
