# SPDX-License-Identifier: GPL-3.0-or-later
"""A ten-primitive assembly (a collection, excluded from the view layer as
asset collections are) instanced SDF_BENCH_INSTANCES times on a grid
(default 1000); with 0, its ten primitives placed once, in the scene
itself: the instancing comparison of ./sdf bench perf."""
import math
import os

import bpy

n = int(os.environ.get("SDF_BENCH_INSTANCES", "1000"))
scene = bpy.context.scene
scene.sdf.shadows = False
asset = bpy.data.collections.new("Asset")
scene.collection.children.link(asset)
shapes = ("SPHERE", "BOX", "TORUS", "CYLINDER", "CAPSULE")
root = bpy.data.objects.new("Asset union", None)
asset.objects.link(root)
root.sdf.kind, root.sdf.operation = "OPERATION", "UNION"
for i in range(10):
    obj = bpy.data.objects.new(f"Asset part {i}", None)
    asset.objects.link(obj)
    obj.parent = root
    obj.location = (0.5 * math.cos(0.63 * i), 0.5 * math.sin(0.63 * i), 0.1 * i)
    obj.rotation_euler = (0.3 * i, 0.2 * i, 0.1 * i)
    obj.sdf.kind, obj.sdf.primitive = "PRIMITIVE", shapes[i % 5]
    obj.sdf.radius, obj.sdf.size, obj.sdf.minor_radius, obj.sdf.height = 0.25, (0.2, 0.15, 0.25), 0.08, 0.4
if n == 0:
    scene.view_layers[0].layer_collection.children["Asset"].exclude = False
else:
    scene.view_layers[0].layer_collection.children["Asset"].exclude = True
    side = math.ceil(math.sqrt(n))
    for i in range(n):
        inst = bpy.data.objects.new(f"Instance {i:05d}", None)
        scene.collection.objects.link(inst)
        inst.instance_type, inst.instance_collection = "COLLECTION", asset
        inst.location = (40.0 * ((i % side) + 0.5) / side - 20.0, 40.0 * ((i // side) + 0.5) / side - 20.0, 0.0)
        inst.rotation_euler = (0.0, 0.0, 0.37 * i)
cam = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
scene.collection.objects.link(cam)
cam.location = (0.0, -45.0, 40.0) if n else (0.0, -4.0, 3.0)
cam.rotation_euler = (math.radians(48.0), 0.0, 0.0)
scene.camera = cam
scene.render.resolution_x, scene.render.resolution_y = 320, 240
