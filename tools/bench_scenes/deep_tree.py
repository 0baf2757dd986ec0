# SPDX-License-Identifier: GPL-3.0-or-later
"""A tree 100 levels deep: each operation (union, difference, intersection
in turn, every fourth one soft) holds a primitive and the next level, the
last level a sphere. The depth case of ./sdf bench perf."""
import math

import bpy

scene = bpy.context.scene
scene.sdf.shadows = False
DEPTH = 100
parent = None
for i in range(DEPTH):
    op = bpy.data.objects.new(f"Level {i:03d}", None)
    scene.collection.objects.link(op)
    op.parent = parent
    op.sdf.kind = "OPERATION"
    op.sdf.operation = ("UNION", "DIFFERENCE", "INTERSECTION")[i % 3]
    op.sdf.blend = 0.05 if i % 4 == 0 else 0.0
    # "a" sorts before "b": the primitive is the first operand, the next level the second
    prim = bpy.data.objects.new(f"Level {i:03d} a", None)
    scene.collection.objects.link(prim)
    prim.parent = op
    prim.location = (0.01 * i, 0.0, 0.0)
    prim.sdf.kind = "PRIMITIVE"
    prim.sdf.primitive = ("BOX", "SPHERE", "TORUS")[i % 3]
    prim.sdf.size = (1.1, 1.1, 1.1)
    prim.sdf.radius = 1.2
    prim.sdf.minor_radius = 0.3
    parent = op
core = bpy.data.objects.new(f"Level {DEPTH:03d} b core", None)
scene.collection.objects.link(core)
core.parent = parent
core.sdf.kind = "PRIMITIVE"
core.sdf.primitive = "SPHERE"
cam = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
scene.collection.objects.link(cam)
cam.location = (0.0, -6.0, 2.0)
cam.rotation_euler = (math.radians(72.0), 0.0, 0.0)
scene.camera = cam
scene.render.resolution_x, scene.render.resolution_y = 320, 240
