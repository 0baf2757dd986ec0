# SPDX-License-Identifier: GPL-3.0-or-later
"""``./sdf bench uniform``: what a uniform program (the viewport's: its values
in the SceneData block, so a value edit never recompiles) costs to compile
and to draw, read from the block at every use or from a private copy made
once in main() (codegen.with_private_values, which the renderer takes on
software renderers), beside the constant-folded program of the same scene.

Scenes: the tests' culling scene (24 primitives of five kinds over a floor,
shadows on, culled) and scenes/csg_showcase.py. Each program is compiled
afresh (the launcher turns Mesa's shader cache off for this bench: it keys
programs without their comments, and the GL context exists before the bench
runs), then
drawn five times at 320x240, one sample; the frame time is the median.
Writes bench/uniform.md."""
from __future__ import annotations

import dataclasses
import hashlib
import importlib
import math
import os
import runpy
import statistics
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import bench_report  # noqa: E402

WIDTH, HEIGHT, REPEATS = 320, 240, 5


def _culling_scene(bpy) -> None:
    """The scene of tests/test_render_basics.py::_many_primitives."""
    for obj in list(bpy.data.objects):
        bpy.data.objects.remove(obj)
    scene = bpy.context.scene
    rng = np.random.default_rng(5)
    shapes = ["SPHERE", "BOX", "TORUS", "CYLINDER", "CAPSULE"]
    for i in range(24):
        obj = bpy.data.objects.new(f"P{i:02d}", None)
        scene.collection.objects.link(obj)
        obj.location = (*rng.uniform(-5, 5, 2), rng.uniform(0.3, 1.5))
        obj.rotation_euler = tuple(rng.uniform(0, 3, 3))
        obj.sdf.kind, obj.sdf.primitive = "PRIMITIVE", shapes[i % 5]
        obj.sdf.radius, obj.sdf.size, obj.sdf.minor_radius, obj.sdf.height = 0.35, (0.3, 0.25, 0.35), 0.1, 0.6
    floor = bpy.data.objects.new("Floor", None)
    scene.collection.objects.link(floor)
    floor.sdf.kind, floor.sdf.primitive = "PRIMITIVE", "PLANE"
    cam = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
    scene.collection.objects.link(cam)
    cam.location, cam.rotation_euler = (0, -12, 7), (math.radians(58), 0, 0)
    scene.camera = cam
    scene.sdf.shadows = True
    scene.sdf.culling = True


def run(root: str, module: str) -> int:
    import bpy
    import gpu

    mod = lambda name: importlib.import_module(module + "." + name)  # noqa: E731
    rs, codegen, rebase = mod("addon.blender.read_scene"), mod("addon.core.codegen"), mod("addon.core.rebase")
    renderer = mod("addon.gpu.renderer").get_renderer()
    nonce = time.time_ns()
    rows = []
    for name in ("culling scene, 24 primitives", "csg_showcase"):
        if name == "csg_showcase":
            runpy.run_path(os.path.join(root, "scenes", "csg_showcase.py"), run_name="__main__")
        else:
            _culling_scene(bpy)
        scene = bpy.context.scene
        scene.render.resolution_x, scene.render.resolution_y, scene.render.resolution_percentage = WIDTH, HEIGHT, 100
        dg = rs.depsgraph_for(scene)
        tree = rs.read_tree(scene, dg, for_render=True)
        view = rs.camera_view(scene, dg, WIDTH, HEIGHT)
        view.focus = rebase.focus_on_content(view.cam_to_world, tree.roots)
        trace, light = rs.trace_settings(scene), rs.lighting(scene, dg)
        options = dict(shadows=scene.sdf.shadows, step_method=scene.sdf.step_method, cull=scene.sdf.culling,
                       normal_method=scene.sdf.normal_method, origin=view.origin)
        for label, variant, private in (("uniform, read from the block", "uniform", False),
                                        ("uniform, private copy", "uniform", True),
                                        ("constant", "constant", False)):
            program = codegen.generate(tree, values=variant, **options)
            source = program.fragment_source + f"\n// bench {nonce} {label}\n"
            program = dataclasses.replace(program, fragment_source=source,
                                          key=hashlib.sha1(source.encode()).hexdigest())
            renderer._software = private  # the renderer's own choice, forced either way
            t = time.perf_counter()
            renderer.render(program, view, trace, light, samples=1)
            first = time.perf_counter() - t
            times = []
            for _ in range(REPEATS):
                t = time.perf_counter()
                renderer.render(program, view, trace, light, samples=1)
                times.append(time.perf_counter() - t)
            frame = statistics.median(times)
            rows.append((name, label, first - frame, frame))
            print(f"uniform {name} {label}: compile {first - frame:.2f} s, frame {1000 * frame:.0f} ms", flush=True)
    renderer._software = None
    lines = bench_report.header("Uniform programs: the block or a private copy", "./sdf bench uniform",
                                gpu.platform.renderer_get()) + [
        f"{WIDTH}x{HEIGHT}, one sample. Compile: the first draw less a frame, Mesa's shader cache off; "
        f"frame: the median of {REPEATS} draws after it.", "",
        "| scene | program | compile (s) | frame (ms) |", "|---|---|---:|---:|"]
    for name, label, compile_s, frame in rows:
        lines.append(f"| {name} | {label} | {compile_s:.2f} | {1000 * frame:.0f} |")
    path = bench_report.write("uniform", lines)
    print("\n".join(lines))
    print(f"sdf bench: {path}")
    return 0
