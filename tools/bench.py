# SPDX-License-Identifier: GPL-3.0-or-later
"""``./sdf bench [demo|viewport|algebraic|perf|normals|mesh]``: the benches (dev tools, not
shipped with the extension), run by addon/blender/standalone.py under the
bpy wheel's Python.

- demo: frame time and steps per pixel of every demo scene;
- viewport: the overlay's progressive passes (docs/viewport.png, bench/viewport.md);
- algebraic: tools/bench_algebraic.py; perf: tools/bench_perf.py;
- normals: tools/bench_normals.py; mesh: tools/bench_mesh.py; exr: tools/bench_exr.py;
- uniform: tools/bench_uniform.py.
"""
from __future__ import annotations

import importlib
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import bench_report  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
STANDALONE = os.path.join(ROOT, "addon", "blender", "standalone.py")
sys.path.insert(0, os.path.dirname(STANDALONE))
import standalone  # noqa: E402


def bench_one(script: str, width: int, height: int, repeats: int) -> int:
    """Time one scene: median wall time of ``repeats`` single-sample renders
    after a warm-up (which compiles), plus steps per pixel. Prints JSON."""
    import json
    import statistics
    import time

    import bpy
    import gpu

    standalone.enable_from_source()
    if standalone._run_scene(script):
        return 1
    bake = importlib.import_module(standalone.MODULE + ".addon.blender.bake")
    scene = bpy.context.scene
    result, _ = bake.render_scene(scene, width, height, samples=1)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        result, _ = bake.render_scene(scene, width, height, samples=1)
        times.append(time.perf_counter() - t0)
    steps = result.steps
    print(json.dumps({
        "scene": os.path.splitext(os.path.basename(script))[0],
        "width": width, "height": height,
        "frame_ms": 1000 * statistics.median(times),
        "mean_steps": result.mean_steps(), "p99_steps": float(np.percentile(steps, 99)),
        "hit_fraction": float((result.depth < 1e9).mean()),
        "renderer": gpu.platform.renderer_get(),
    }))
    return 0


def bench_viewport(script: str) -> int:
    """``sdf bench viewport``: the overlay's progressive passes on a demo scene
    seen through its camera, over Blender's own drawing of a mesh pushed into
    it, exactly as the draw handler runs them, at the size of the 3D view's
    region (Blender draws its overlays for that size: an offscreen of another
    size got a stray column of them). Writes docs/viewport.png and
    bench/viewport.md."""
    import time

    import bpy
    import gpu

    standalone.enable_from_source()
    if standalone._run_scene(script):
        return 1
    overlay = importlib.import_module(standalone.MODULE + ".addon.blender.overlay")
    scene = bpy.context.scene
    bpy.ops.mesh.primitive_monkey_add(size=1.3, location=(2.0, -0.6, 1.0), rotation=(0.0, 0.0, 0.6))
    bpy.context.active_object.select_set(False)
    screen = bpy.data.screens["Layout"]
    area = next(a for a in screen.areas if a.type == "VIEW_3D")
    region = next(r for r in area.regions if r.type == "WINDOW")
    space = area.spaces.active
    space.shading.type = "SOLID"
    space.shading.background_type = "WORLD"  # the sky the bake shows where rays miss
    width, height = region.width, region.height
    dg = bpy.context.evaluated_depsgraph_get()
    cam = scene.camera.evaluated_get(dg)
    pm = cam.calc_matrix_camera(dg, x=width, y=height)
    vm = cam.matrix_world.normalized().inverted()
    state = overlay.ViewState()
    off = gpu.types.GPUOffScreen(width, height)
    for _ in range(2):  # warm-up: compiles the preview and full shaders, as a first edit would
        with off.bind():
            overlay.draw_view(scene, vm, pm, width, height, state)
    moved = next(o for o in sorted(scene.objects, key=lambda o: o.name) if o.sdf.kind == "PRIMITIVE" and o.parent)
    moved.location.x += 0.01  # an edit: values only, no compile
    dg.update()
    passes, redraws = [], []
    t_start = time.perf_counter()
    while not state.schedule.converged:
        off.draw_view3d(scene, scene.view_layers[0], space, region, vm, pm)
        before = state.passes_drawn
        t0 = time.perf_counter()
        with off.bind():
            overlay.draw_view(scene, vm, pm, width, height, state)
        redraws.append(time.perf_counter() - t0)
        if state.error:
            print(f"sdf bench: {state.error}", file=sys.stderr)
            return 1
        if state.passes_drawn != before:
            passes.append((state.schedule.samples_done, state.schedule.last_pass_seconds))
    wall = time.perf_counter() - t_start
    # the same refinement with no per-redraw budget: whole passes as single draws
    unbudgeted = overlay.ViewState()
    for _ in range(2):
        with off.bind():
            overlay.draw_view(scene, vm, pm, width, height, unbudgeted, budget=float("inf"))
    moved.location.x -= 0.01
    dg.update()
    whole = []
    while not unbudgeted.schedule.converged:
        with off.bind():
            overlay.draw_view(scene, vm, pm, width, height, unbudgeted, budget=float("inf"))
        whole.append(unbudgeted.schedule.last_pass_seconds)
    off.free()
    pixels = composited_shot(overlay, scene, space, region, vm, pm, unbudgeted)
    moved.location.x += 0.01
    dg.update()
    os.makedirs(os.path.join(ROOT, "docs"), exist_ok=True)
    # the offscreen holds display-referred 8-bit values already: write them untouched
    import OpenImageIO as oiio
    img = oiio.ImageBuf(oiio.ImageSpec(width, height, 3, oiio.UINT8))
    img.set_pixels(oiio.ROI(0, width, 0, height, 0, 1, 0, 3), np.ascontiguousarray(pixels[..., :3]))
    shot = os.path.join(ROOT, "docs", "viewport.png")
    img.write(shot)
    preview = passes[0][1]
    first_full = passes[1][1]
    converged = sum(t for _, t in passes)
    lines = bench_report.header("Viewport", "./sdf bench viewport", gpu.platform.renderer_get()) + [
        f"{os.path.basename(script)} through its camera at "
        f"{width}x{height}, a mesh composited in, after a value edit (shaders already compiled); "
        "per-pass times include a GPU sync.", "",
        "| measure | value |", "|---|---:|",
        f"| first pass after a change (preview, 1/{overlay.prefs.preview_divisor()} res, no shadows) | "
        f"{1000 * preview:.0f} ms |",
        f"| first full-quality pass (pixel-centre sample) | {1000 * first_full:.0f} ms |",
        f"| passes to convergence | {len(passes)} ({state.schedule.samples_done} samples) |",
        f"| sum of pass times to convergence | {converged:.2f} s |",
        f"| wall time to convergence, Blender's mesh drawing included | {wall:.2f} s |",
        f"| redraws to convergence (budget {1000 * overlay.prefs.redraw_budget():.0f} ms each) | {len(redraws)} |",
        f"| longest redraw while refining | {1000 * max(redraws):.0f} ms |",
        f"| preview / full pass time | {preview / first_full:.2f} |",
        f"| sum of pass times with whole passes as single draws (no budget) | {sum(whole):.2f} s |",
    ]
    for n in (1000, 10000):
        lines += _redraw_at_scale(overlay, n)
    text = "\n".join(lines) + "\n"
    bench_report.write("viewport", text.rstrip("\n").split("\n"))
    print(text, end="")
    print(f"sdf bench: screenshot {shot}, table bench/viewport.md")
    return 0


def _set_hidden(scene, obj, hidden: bool) -> None:
    import bpy

    obj.hide_viewport = hidden
    layer = scene.view_layers[0]
    with bpy.context.temp_override(scene=scene, view_layer=layer):
        layer.update()


def composited_shot(overlay, scene, space, region, vm, pm, state) -> np.ndarray:
    """The screenshot: Blender's drawing of the 3D view's region, then the
    SDF overlay's converged result composited over it with depth, as the
    draw handler does; RGBA, display-referred, rows top first. The offscreen
    has the region's size, for which Blender draws its overlays. The scene
    camera is hidden meanwhile: seen from itself, its frame lies along the
    view's border (it drew a 1-pixel column down the right edge), where
    Blender's camera view draws none."""
    import gpu

    width, height = region.width, region.height
    off = gpu.types.GPUOffScreen(width, height)
    camera = scene.camera
    hidden = camera.hide_viewport
    try:
        while not state.schedule.converged:
            with off.bind():
                overlay.draw_view(scene, vm, pm, width, height, state, budget=float("inf"))
            if state.error:
                raise RuntimeError(state.error)
        _set_hidden(scene, camera, True)
        off.draw_view3d(scene, scene.view_layers[0], space, region, vm, pm)
        with off.bind():
            overlay.draw_view(scene, vm, pm, width, height, state, budget=float("inf"))
            buf = gpu.state.active_framebuffer_get().read_color(0, 0, width, height, 4, 0, "FLOAT")
    finally:
        _set_hidden(scene, camera, hidden)
        off.free()
    return np.array(buf.to_list(), dtype=np.float32).reshape(height, width, 4)[::-1]


def _redraw_at_scale(overlay, n: int = 1000, width: int = 320, height: int = 240) -> list[str]:
    """The Python cost of viewport redraws with ``n`` SDF objects: one that
    changes nothing (a converged view, as Blender redraws for any reason)
    and one after a value edit (the scene read and programs generated)."""
    import statistics
    import time

    import bpy
    import gpu

    scene = bpy.data.scenes.new(f"redraw bench {n}")
    side = int(np.ceil(np.sqrt(n)))
    for i in range(n):
        obj = bpy.data.objects.new(f"Ball {i:04d}", None)
        scene.collection.objects.link(obj)
        obj.location = (40.0 * (i % side) / side - 20.0, 40.0 * (i // side) / side - 20.0, 0.0)
        obj.sdf.kind = "PRIMITIVE"
        obj.sdf.radius = 0.4
        first = obj if i == 0 else first
    scene.sdf.viewport_samples = 1
    vm = np.array([[1, 0, 0, 0], [0, 0.6, -0.8, 0], [0, 0.8, 0.6, -60], [0, 0, 0, 1]], dtype=np.float64)
    f = 1.0 / np.tan(np.radians(25.0))
    pm = np.array([[f * height / width, 0, 0, 0], [0, f, 0, 0], [0, 0, -1.0002, -0.2], [0, 0, -1, 0]])
    state = overlay.ViewState()
    off = gpu.types.GPUOffScreen(width, height)
    with bpy.context.temp_override(scene=scene, view_layer=scene.view_layers[0]):
        while not state.schedule.converged:
            with off.bind():
                overlay.draw_view(scene, vm, pm, width, height, state, budget=float("inf"))
        idle = []
        for _ in range(30):
            t0 = time.perf_counter()
            with off.bind():
                overlay.draw_view(scene, vm, pm, width, height, state)
            idle.append(time.perf_counter() - t0)
        renderer = overlay.get_renderer()
        edited, python, structural = [], [], []
        for k in range(5):
            # a value edit (a drag): Blender's depsgraph update (its handler records the object), the
            # prepare (patched into the last read) and the new words' upload, i.e. all before the next pass
            first.location.z = 0.01 * (k + 1)
            first.sdf.radius = 0.4 + 0.01 * k
            t0 = time.perf_counter()
            dg = overlay.read_scene.depsgraph_for(scene)
            t1 = time.perf_counter()
            prep = overlay.prepare(scene, dg)
            if prep.full.has_texture:
                renderer._data_texture(prep.full, np.zeros(3))
            t2 = time.perf_counter()
            edited.append(t2 - t0)
            python.append(t2 - t1)
        for k in range(2):  # a structural edit: the scene read, encoded and generated afresh
            first.sdf.primitive = ("BOX", "SPHERE")[k]
            t0 = time.perf_counter()
            overlay.prepare(scene, overlay.read_scene.depsgraph_for(scene))
            structural.append(time.perf_counter() - t0)
    off.free()
    variant = overlay.prepare(scene, scene.view_layers[0].depsgraph).full.variant
    return [f"| {n} objects ({variant} evaluator): unchanged redraw, median / worst of 30 | "
            f"{1000 * statistics.median(idle):.2f} / {1000 * max(idle):.2f} ms |",
            f"| {n} objects: value edit, the extension's Python from the update to the next pass (median of 5; "
            f"the first after a read, which indexes the objects) | "
            f"{1000 * statistics.median(python):.1f} ms ({1000 * python[0]:.1f} ms) |",
            f"| {n} objects: value edit with Blender's depsgraph update (median of 5) | "
            f"{1000 * statistics.median(edited):.1f} ms |",
            f"| {n} objects: structural edit (a primitive's shape), read and generate (median of 2) | "
            f"{1000 * statistics.median(structural):.0f} ms |"]


def main(argv: list[str]) -> int:
    """``sdf bench [demo|viewport]``: frame time and steps per pixel of every
    demo scene, or the viewport overlay's progressive timings."""
    import json
    import subprocess

    if argv and argv[0] == "viewport":
        return bench_viewport(os.path.join(ROOT, "scenes", "csg_showcase.py"))
    if argv and argv[0] == "perf":
        return standalone._tool("bench_perf").run()
    if argv and argv[0] == "normals":
        standalone.enable_from_source()
        return standalone._tool("bench_normals").run(ROOT, standalone.MODULE)
    if argv and argv[0] == "mesh":
        standalone.enable_from_source()
        return standalone._tool("bench_mesh").run(ROOT, standalone.MODULE)
    if argv and argv[0] == "mesh-figure":
        standalone.enable_from_source()
        return standalone._tool("mesh_figure").run(ROOT, standalone.MODULE)
    if argv and argv[0] == "algebraic":
        standalone.enable_from_source()
        return standalone._tool("bench_algebraic").run(ROOT, standalone.MODULE)
    if argv and argv[0] == "exr":
        standalone.enable_from_source()
        return standalone._tool("bench_exr").run(ROOT, standalone.MODULE)
    if argv and argv[0] == "uniform":
        standalone.enable_from_source()
        return standalone._tool("bench_uniform").run(ROOT, standalone.MODULE)
    if argv and argv[0] not in ("demo",):
        print(f"sdf bench: unknown benchmark '{argv[0]}' (available: demo, viewport, algebraic, perf, normals, mesh, "
              "mesh-figure, exr, uniform)",
              file=sys.stderr)
        return 2
    width, height, repeats = 640, 480, 5
    rows = []
    for name in sorted(os.listdir(os.path.join(ROOT, "scenes"))):
        if not name.endswith(".py"):
            continue
        res = subprocess.run([sys.executable, STANDALONE, "bench-one", os.path.join(ROOT, "scenes", name),
                              str(width), str(height), str(repeats)], capture_output=True, text=True)
        line = [l for l in res.stdout.splitlines() if l.startswith("{")]
        if res.returncode != 0 or not line:
            sys.stderr.write(res.stderr)
            print(f"sdf bench: scene {name} failed", file=sys.stderr)
            return 1
        rows.append(json.loads(line[-1]))
    out_dir = os.path.join(ROOT, "bench")
    os.makedirs(out_dir, exist_ok=True)
    table = bench_report.header("Demo scenes", "./sdf bench demo", rows[0]['renderer']) + [f"{width}x{height}, 1 sample per pixel, median of {repeats} frames.", "",
             "| scene | frame time (ms) | mean steps/pixel | p99 steps/pixel | pixels hit |",
             "|---|---:|---:|---:|---:|"]
    for r in rows:
        table.append(f"| {r['scene']} | {r['frame_ms']:.0f} | {r['mean_steps']:.1f} | {r['p99_steps']:.0f} | "
                     f"{100 * r['hit_fraction']:.0f} % |")
    text = "\n".join(table) + "\n"
    bench_report.write("demo", text.rstrip("\n").split("\n"))
    print(text, end="")
    print(f"sdf bench: table written to {os.path.join(out_dir, 'demo.md')}")
    return 0
