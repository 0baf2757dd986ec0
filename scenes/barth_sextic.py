# SPDX-License-Identifier: GPL-3.0-or-later
"""Barth's sextic: degree 6 with 65 real nodes (isolated singular points),
4(p^2 x^2 - y^2)(p^2 y^2 - z^2)(p^2 z^2 - x^2) - (1 + 2p)(x^2+y^2+z^2-1)^2
with p the golden ratio (a custom property), clipped by its bound sphere.

Bake it: ./sdf bake scenes/barth_sextic.py --out out/barth_sextic.exr
"""
import math

import bpy
from mathutils import Vector

scene = bpy.context.scene

barth = bpy.data.objects.new("Barth sextic", None)
scene.collection.objects.link(barth)
barth.empty_display_type = "SPHERE"
barth["p"] = (1.0 + math.sqrt(5.0)) / 2.0
barth.sdf.kind = "ALGEBRAIC"
barth.sdf.polynomial = "4(p^2 x^2 - y^2)(p^2 y^2 - z^2)(p^2 z^2 - x^2) - (1 + 2p)(x^2+y^2+z^2-1)^2"
barth.sdf.bound_radius = 1.8
barth.sdf.mode = "SURFACE"
barth.rotation_euler = (0.3, 0.2, 0.5)

cam = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
scene.collection.objects.link(cam)
cam.location = (4.2, -5.0, 3.2)
cam.rotation_euler = (Vector((0.0, 0.0, 0.0)) - cam.location).to_track_quat("-Z", "Y").to_euler()
cam.data.lens = 60
scene.camera = cam

sun = bpy.data.objects.new("Sun", bpy.data.lights.new("Sun", "SUN"))
scene.collection.objects.link(sun)
sun.rotation_euler = (math.radians(30), math.radians(25), math.radians(-35))
sun.data.energy = 3.0

scene.render.resolution_x, scene.render.resolution_y = 640, 480
scene.sdf.shadows = True
scene.view_settings.view_transform = "AgX"
