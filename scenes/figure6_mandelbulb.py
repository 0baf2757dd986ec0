# SPDX-License-Identifier: GPL-3.0-or-later
"""The paper's Figure 6: the power-8 Mandelbulb, with shadows.

Bake it: ./sdf bake scenes/figure6_mandelbulb.py --out out/figure6_mandelbulb.exr
"""
import math

import bpy
from mathutils import Vector

scene = bpy.context.scene

bulb = bpy.data.objects.new("Mandelbulb", None)
scene.collection.objects.link(bulb)
bulb.rotation_euler = (math.radians(90), 0.0, 0.0)  # the bulb's axis of symmetry points up
bulb.sdf.kind = "FRACTAL"
bulb.sdf.fractal = "MANDELBULB"
bulb.sdf.power, bulb.sdf.iterations, bulb.sdf.bailout = 8.0, 12, 2.0
bulb.sdf.color = (0.85, 0.62, 0.42)

cam = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
scene.collection.objects.link(cam)
cam.location = (2.5, -3.1, 1.5)
cam.rotation_euler = (Vector((0.0, 0.0, -0.05)) - cam.location).to_track_quat("-Z", "Y").to_euler()
cam.data.lens = 50
scene.camera = cam

sun = bpy.data.objects.new("Sun", bpy.data.lights.new("Sun", "SUN"))
scene.collection.objects.link(sun)
sun.rotation_euler = (math.radians(40), math.radians(20), math.radians(-30))
sun.data.energy = 3.5

scene.sdf.shadows = True
scene.render.resolution_x, scene.render.resolution_y = 640, 480
scene.view_settings.view_transform = "AgX"
