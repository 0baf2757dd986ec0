# SPDX-License-Identifier: GPL-3.0-or-later
"""User GLSL: a gyroid shell cut to a ball, written in a Text
(obj.sdf.kind = 'CUSTOM'), on a floor of the add-on's own plane.

The gyroid is no distance: its gradient reaches sqrt(6) times that of one,
so the object asserts Lipschitz 2.5 and the tracer divides by it.

Bake it: ./sdf bake scenes/custom_glsl.py --out out/custom_glsl.exr
"""
import math

import bpy
from mathutils import Vector

GYROID = """\
// A gyroid shell clipped to a ball. Helper names may be anything, even
// ones the add-on uses itself (map, sdSphere): they are kept apart.
const float CELLS = 5.0;      // gyroid periods across the ball
const float SHELL = 0.06;     // half thickness of the sheet

float sdSphere(vec3 p, float r) { return length(p) - r; }

float map(vec3 p)
{
    vec3 q = p * CELLS;
    // |grad| <= sqrt(6) for this sum divided by CELLS: the object's
    // Lipschitz value (2.5) makes it a safe bound
    return abs(dot(sin(q), cos(q.yzx))) / CELLS - SHELL;
}

float sdf(vec3 p)
{
    return max(map(p), sdSphere(p, 1.0));
}
"""

scene = bpy.context.scene


def sdf_empty(name, kind, location=(0.0, 0.0, 0.0)):
    obj = bpy.data.objects.new(name, None)
    scene.collection.objects.link(obj)
    obj.location = location
    obj.sdf.kind = kind
    return obj


text = bpy.data.texts.new("gyroid.glsl")
text.from_string(GYROID)
ball = sdf_empty("Gyroid", "CUSTOM", (0.0, 0.0, 1.05))
ball.sdf.text = text
ball.sdf.lipschitz = 2.5
ball.sdf.color = (0.35, 0.55, 0.85)

floor = sdf_empty("Floor", "PRIMITIVE")
floor.sdf.primitive = "PLANE"
floor.sdf.color = (0.8, 0.78, 0.74)

cam = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
scene.collection.objects.link(cam)
cam.location = (3.2, -3.6, 2.6)
cam.rotation_euler = (Vector((0.0, 0.0, 0.9)) - cam.location).to_track_quat("-Z", "Y").to_euler()
cam.data.lens = 50
scene.camera = cam

sun = bpy.data.objects.new("Sun", bpy.data.lights.new("Sun", "SUN"))
scene.collection.objects.link(sun)
sun.rotation_euler = (math.radians(35), math.radians(15), math.radians(-40))
sun.data.energy = 3.5

scene.sdf.shadows = True
scene.render.resolution_x, scene.render.resolution_y = 640, 480
scene.view_settings.view_transform = "AgX"
