# SPDX-License-Identifier: GPL-3.0-or-later
"""The algebraic surface of the paper's Figure 4,
f = (x^2+y^2+z^2)(K1 x^2 + K2 y^2) - 2z(x^2+y^2), with its singular line
(the z axis lies in the surface), seen from the angle that makes it hard.
K1 and K2 are custom properties of the object: edit them and only uniforms
change.

Bake it: ./sdf bake scenes/figure4_surface.py --out out/figure4_surface.exr
"""
import math

import bpy
from mathutils import Vector

scene = bpy.context.scene

surface = bpy.data.objects.new("Figure 4 surface", None)
scene.collection.objects.link(surface)
surface.empty_display_type = "SPHERE"
surface["K1"] = 0.5
surface["K2"] = 1.0
surface.sdf.kind = "ALGEBRAIC"
surface.sdf.polynomial = "(x^2+y^2+z^2)(K1 x^2 + K2 y^2) - 2z(x^2+y^2)"
surface.sdf.bound_radius = 4.5
surface.sdf.mode = "SURFACE"
surface.sdf.estimator = "EXACT"

cam = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
scene.collection.objects.link(cam)
cam.location = (9.0, -11.0, 7.5)
cam.rotation_euler = (Vector((0.0, 0.0, 1.6)) - cam.location).to_track_quat("-Z", "Y").to_euler()
cam.data.lens = 50
scene.camera = cam

sun = bpy.data.objects.new("Sun", bpy.data.lights.new("Sun", "SUN"))
scene.collection.objects.link(sun)
sun.rotation_euler = (math.radians(35), math.radians(20), math.radians(-40))
sun.data.energy = 3.0

scene.render.resolution_x, scene.render.resolution_y = 640, 480
scene.sdf.shadows = True
scene.view_settings.view_transform = "AgX"
