# SPDX-License-Identifier: GPL-3.0-or-later
"""N spheres (env SDF_BENCH_SPHERES, default 16) on a jittered grid in a
40-unit square, a camera above, 320x240, shadows off: the scale scene of
./sdf bench perf, baked whole-process with ./sdf bake."""
import math
import os

import bpy
import numpy as np

n = int(os.environ.get("SDF_BENCH_SPHERES", "16"))
scene = bpy.context.scene
scene.sdf.shadows = False
rng = np.random.default_rng(n)
side = math.ceil(math.sqrt(n))
for i in range(n):
    obj = bpy.data.objects.new(f"Ball {i:05d}", None)
    scene.collection.objects.link(obj)
    obj.location = (40.0 * ((i % side) + 0.5) / side - 20.0 + rng.uniform(-0.2, 0.2),
                    40.0 * ((i // side) + 0.5) / side - 20.0 + rng.uniform(-0.2, 0.2), 0.0)
    obj.sdf.kind = "PRIMITIVE"
    obj.sdf.primitive = "SPHERE"
    obj.sdf.radius = min(0.4 * 40.0 / side, 2.0)
cam = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
scene.collection.objects.link(cam)
cam.location = (0.0, -45.0, 40.0)
cam.rotation_euler = (math.radians(48.0), 0.0, 0.0)
scene.camera = cam
scene.render.resolution_x, scene.render.resolution_y = 320, 240
