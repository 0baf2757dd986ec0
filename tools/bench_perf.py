# SPDX-License-Identifier: GPL-3.0-or-later
"""``./sdf bench perf``: speed against error, side by side in one run.

- anchor: whole-process time of tools/handwritten_tracer.py against
  ``./sdf bake`` of the same scene (tools/bench_scenes/csg5.py), 1920x1080,
  16 samples, shadows off;
- methods: frame time and steps per pixel of every step method on the
  primitive demo scenes and two bench scenes, with the error against the
  float64 reference (tests/reference.py) at a lower resolution;
- variants: the uniform-buffer and constant-folded programs of the same
  scenes, compile time and frame time;
- scale: N spread-out spheres, compile time, frame time and shader size of
  every evaluator, culled and not, with the fitted growth exponent; and
  whole-process bakes of 16 to 10,000 spheres and of a tree 100 levels deep;
- instances: a ten-primitive assembly placed once as its primitives, and
  instanced 1 and 1,000 times (tools/bench_scenes/instances.py): compile
  time, frame time and shader size of the constant and uniform programs.

Writes bench/perf.csv, bench/perf.md and bench/perf_*.png (matplotlib).
Each measurement runs in its own process (``standalone.py bench-perf-worker``)
so one that fails or runs out of time is reported and the rest go on.
"""
from __future__ import annotations

import csv
import importlib
import json
import math
import os
import statistics
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import bench_report  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
STANDALONE = os.path.join(ROOT, "addon", "blender", "standalone.py")
# the demo scenes made of primitives (algebraic ones trace with SPHERE whatever the setting)
SCENES = [os.path.join(ROOT, "scenes", n) for n in ("bracket.py", "csg_showcase.py")]
SCENES += [os.path.join(ROOT, "tools", "bench_scenes", n) for n in ("soft_blends.py", "csg5.py", "grazing_floor.py")]
METHODS = ("SPHERE", "RELAXED", "ACCELERATED")
# (label, step method, block start): each method's rays alone, then the
# bakes' tracer, whose pixel rays start where a ray per 4x4 block proved
# them clear (steps per pixel include the block rays' share)
CONFIGS = tuple((m, m, False) for m in METHODS) + (("SPHERE, blocks", "SPHERE", True),
                                                    ("ACCELERATED, blocks (default)", "ACCELERATED", True))
SPHERES_SCENE = os.path.join(ROOT, "tools", "bench_scenes", "spheres.py")
INSTANCES_SCENE = os.path.join(ROOT, "tools", "bench_scenes", "instances.py")
INSTANCE_N = (0, 1, 1000, 10000)  # 0: the assembly's ten primitives placed in the scene itself
SCALE_N = (1, 4, 16, 64, 256, 1024, 4096, 10000)
# (variant, culled, largest N): each stops where it would take minutes to compile or draw
SCALE_RUNS = (("data", True, 10000), ("data", False, 256), ("constant", True, 64), ("constant", False, 1024),
              ("uniform", False, 64))
# whole-process ./sdf bake of tools/bench_scenes/spheres.py at these N, and of deep_tree.py
BAKE_N = (16, 1024, 4096, 10000)
SCENE_SIZE = 5.0  # the demo scenes' extent, the unit of the depth error
FRAME_W, FRAME_H, ERR_W, ERR_H = 640, 480, 160, 120
WORKER_TIMEOUT = 240
ANCHOR_ROUNDS = 9


# ---------------------------------------------------------------- workers
def _setup(script: str | None):
    sys.path.insert(0, os.path.dirname(STANDALONE))
    import standalone

    standalone.enable_from_source()
    if script and standalone._run_scene(script):
        raise SystemExit(1)
    mod = lambda name: importlib.import_module(standalone.MODULE + name)  # noqa: E731
    return mod


def _compile_time(mod, program, scene, repeats: int = 1) -> float:
    """Seconds of this thread's CPU time that compiling `program` takes: its
    first draw into a 4x4 target less its second, so that no frame time
    mixes in. The best of `repeats` compiles, each of the source with a
    different trailing comment, as this machine's timings vary by 2x."""
    import dataclasses

    rs = mod(".addon.blender.read_scene")
    renderer = mod(".addon.gpu.renderer").get_renderer()
    dg = rs.depsgraph_for(scene)
    args = (rs.camera_view(scene, dg, 4, 4), rs.trace_settings(scene), rs.lighting(scene, dg))
    best = math.inf
    for r in range(repeats):
        salted = dataclasses.replace(program, fragment_source=program.fragment_source + f"\n// compile {r}\n",
                                     key=f"{program.key} compile {r}")
        t0 = time.thread_time()
        renderer.render(salted, *args, samples=1)
        first = time.thread_time() - t0
        t0 = time.thread_time()
        renderer.render(salted, *args, samples=1)
        best = min(best, first - (time.thread_time() - t0))
    return max(best, 0.0)


def _timed_render(mod, program, scene, w, h, repeats=3, compiles=1):
    import bpy  # noqa: F401

    rs = mod(".addon.blender.read_scene")
    renderer = mod(".addon.gpu.renderer").get_renderer()
    compile_s = _compile_time(mod, program, scene, compiles)
    dg = rs.depsgraph_for(scene)
    args = (rs.camera_view(scene, dg, w, h), rs.trace_settings(scene), rs.lighting(scene, dg))
    renderer.render(program, *args, samples=1)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        res = renderer.render(program, *args, samples=1)
        times.append(time.perf_counter() - t0)
    frame = statistics.median(times)
    return res, frame, compile_s


def _to_ref(ref, node):
    from_ir = {"SPHERE": ("radius",), "BOX": ("size", "rounding"), "TORUS": ("radius", "minor_radius"),
               "CYLINDER": ("radius", "height"), "CAPSULE": ("radius", "height"), "PLANE": ()}
    if hasattr(node, "shape"):
        return ref.Prim(node.shape, {k: getattr(node, k) for k in from_ir[node.shape]}, node.matrix)
    return ref.Op(node.op, [_to_ref(ref, c) for c in node.children], node.blend)


def worker_methods(script: str) -> dict:
    """Every step method on one scene: frame time, steps and error."""
    mod = _setup(script)
    import bpy
    import gpu
    import numpy as np


    sys.path.insert(0, os.path.join(ROOT, "tests"))
    import reference as ref
    import scenes_ref

    scene = bpy.context.scene
    rs, codegen = mod(".addon.blender.read_scene"), mod(".addon.core.codegen")
    tree = rs.read_tree(scene, rs.depsgraph_for(scene), for_render=True)
    if any(not hasattr(leaf, "shape") for leaf in tree.primitives()):
        # algebraic surfaces: their own oracle and bench (./sdf bench algebraic); they trace with SPHERE
        return {"rows": [], "renderer": gpu.platform.renderer_get()}
    ref_tree = ref.Op("UNION", [_to_ref(ref, r) for r in tree.roots])
    origins, dirs = scenes_ref.camera_rays(scene, ERR_W, ERR_H)
    hit, _, point, normal = ref.trace(ref_tree, origins.reshape(-1, 3), dirs.reshape(-1, 3),
                                      t_max=scene.sdf.max_distance, scale=SCENE_SIZE)
    hit = hit.reshape(ERR_H, ERR_W)
    cam = scenes_ref.matrix(scene.camera)
    depth = np.where(hit, ref.planar_depth(cam, np.nan_to_num(point)).reshape(ERR_H, ERR_W), 1e10)
    band = scenes_ref.silhouette_band(hit)
    edges = scenes_ref.depth_edges(depth, hit, 0.05 * SCENE_SIZE)
    rows = []
    for label, method, blocks in CONFIGS:
        program = codegen.generate(tree, shadows=scene.sdf.shadows, values="constant", step_method=method,
                                   shared_start=blocks)
        res, frame, compile_s = _timed_render(mod, program, scene, FRAME_W, FRAME_H)
        small, _, _ = _timed_render(mod, program, scene, ERR_W, ERR_H, repeats=1)
        gpu_hit = small.depth < 1e9
        both = gpu_hit & hit & ~band & ~edges
        derr = np.abs(small.depth - depth)[both] / SCENE_SIZE
        nerr = ref.angle_deg(small.normal[both], normal.reshape(ERR_H, ERR_W, 3)[both])
        past = (small.depth - depth)[gpu_hit & hit] / SCENE_SIZE
        rows.append({
            "scene": os.path.splitext(os.path.basename(script))[0], "method": label,
            "frame_ms": 1000 * frame, "compile_s": compile_s,
            "mean_steps": res.mean_steps(), "p99_steps": float(np.percentile(res.steps, 99)),
            "budget_px": int((res.steps >= scene.sdf.max_steps).sum()),
            "mismatch": float(((gpu_hit != hit) & ~band).mean()),
            "lost_px": int((hit & ~gpu_hit & ~band).sum()),
            "depth_p99": float(np.percentile(derr, 99)) if derr.size else float("nan"),
            "normal_p99": float(np.percentile(nerr, 99)) if nerr.size else float("nan"),
            "tunnelled_px": int((past > 1e-3).sum()),
        })
    return {"rows": rows, "renderer": gpu.platform.renderer_get()}


def worker_variants(script: str) -> dict:
    mod = _setup(script)
    import bpy

    scene = bpy.context.scene
    rs, codegen = mod(".addon.blender.read_scene"), mod(".addon.core.codegen")
    tree = rs.read_tree(scene, rs.depsgraph_for(scene), for_render=True)
    rows = []
    variants = codegen.VALUE_VARIANTS if all(hasattr(n, "shape") for n in tree.primitives()) \
        else codegen.GENERATED_VARIANTS
    for variant in variants:
        program = codegen.generate(tree, shadows=scene.sdf.shadows, values=variant)
        _, frame, compile_s = _timed_render(mod, program, scene, FRAME_W, FRAME_H)
        rows.append({"scene": os.path.splitext(os.path.basename(script))[0], "variant": variant,
                     "frame_ms": 1000 * frame, "compile_s": compile_s})
    return {"rows": rows}


def worker_scale(n: int, variant: str, cull: bool = True) -> dict:
    """N spheres on a jittered grid in a 40-unit square, a camera above
    (tools/bench_scenes/spheres.py, the scene the scale bakes use)."""
    os.environ["SDF_BENCH_SPHERES"] = str(n)
    mod = _setup(SPHERES_SCENE)
    import bpy

    scene = bpy.context.scene
    rs, codegen = mod(".addon.blender.read_scene"), mod(".addon.core.codegen")
    t0 = time.perf_counter()
    tree = rs.read_tree(scene, rs.depsgraph_for(scene), for_render=True)
    read_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    program = codegen.generate(tree, values=variant, cull=cull)
    generate_s = time.perf_counter() - t0
    res, frame, compile_s = _timed_render(mod, program, scene, 320, 240, repeats=1)
    label = variant + (", culled" if cull else "")
    return {"rows": [{"n": n, "variant": label, "frame_ms": 1000 * frame, "compile_s": compile_s,
                      "read_ms": 1000 * read_s, "generate_ms": 1000 * generate_s,
                      "source_kb": len(program.fragment_source) / 1024, "mean_steps": float(res.steps.mean())}]}


def worker_instances(n: int, variant: str, copies: str = "one") -> dict:
    """The ten-primitive assembly: its primitives placed once (n = 0) or
    instanced n times; the program's generation, compile and frame time,
    with one inlined copy of the tracer (the viewport's, small bakes') or
    two (``copies`` "two": long bakes, codegen.first_apart)."""
    os.environ["SDF_BENCH_INSTANCES"] = str(n)
    mod = _setup(INSTANCES_SCENE)
    import bpy

    scene = bpy.context.scene
    rs, codegen = mod(".addon.blender.read_scene"), mod(".addon.core.codegen")
    tree = rs.read_tree(scene, rs.depsgraph_for(scene), for_render=True)
    t0 = time.perf_counter()
    program = codegen.generate(tree, values=variant, first_apart=copies == "two")
    generate_s = time.perf_counter() - t0
    res, frame, compile_s = _timed_render(mod, program, scene, 320, 240, repeats=1, compiles=3)
    return {"rows": [{"n": n, "variant": variant, "copies": copies, "frame_ms": 1000 * frame, "compile_s": compile_s,
                      "generate_ms": 1000 * generate_s, "source_kb": len(program.fragment_source) / 1024,
                      "hit": float((res.depth < 1e9).mean())}]}


def worker_anchor_frame(width: int, height: int, samples: int) -> dict:
    """The anchor's frame alone, in one process: the hand-written shader's
    draw and read-back against the bake's render() of the program a bake of
    csg5 chooses (compiles excluded, best of 3)."""
    mod = _setup(os.environ.get("SDF_ANCHOR_SCENE") or os.path.join(ROOT, "tools", "bench_scenes", "csg5.py"))
    import bpy
    import gpu

    sys.path.insert(0, os.path.join(ROOT, "tools"))
    import handwritten_tracer as hand

    scene = bpy.context.scene
    rs, codegen = mod(".addon.blender.read_scene"), mod(".addon.core.codegen")
    frame, renderer = mod(".addon.core.frame"), mod(".addon.gpu.renderer").get_renderer()
    bake = mod(".addon.blender.bake")
    dg = rs.depsgraph_for(scene)
    tree = rs.read_tree(scene, dg, for_render=True)
    # the program and view a bake makes (blender/bake.py): camera-relative, focused on the content
    view, trace, light = rs.camera_view(scene, dg, width, height), rs.trace_settings(scene), rs.lighting(scene, dg)
    view.focus = bake.focus_on_content(view.cam_to_world, tree.roots)
    program = codegen.generate_chosen(tree, interactive=False, rays=width * height * samples,
                                      shadows=scene.sdf.shadows, step_method=scene.sdf.step_method,
                                      normal_method=scene.sdf.normal_method, albedo_out=True,
                                      frame=frame.pack_frame(view, trace, light), origin=view.origin,
                                      lamps=light.kinds())
    parts = hand.build(width, height, samples)
    times = {"hand": [], "ours": []}
    for _ in range(4):  # the first of each compiles
        t0 = time.perf_counter()
        hand.draw(*parts, width, height)
        times["hand"].append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        renderer.render(program, view, trace, light, samples=samples, tile_size=scene.sdf.tile_size)
        times["ours"].append(time.perf_counter() - t0)
    return {"hand_s": min(times["hand"][1:]), "ours_s": min(times["ours"][1:]), "renderer": gpu.platform.renderer_get()}


def worker(argv: list[str]) -> int:
    kind = argv[0]
    if kind == "anchor-frame":
        out = worker_anchor_frame(*(int(a) for a in argv[1:4]))
    elif kind == "methods":
        out = worker_methods(argv[1])
    elif kind == "variants":
        out = worker_variants(argv[1])
    elif kind == "instances":
        out = worker_instances(int(argv[1]), argv[2], *argv[3:4])
    else:
        out = worker_scale(int(argv[1]), argv[2], len(argv) < 4 or argv[3] != "nocull")
    print("RESULT " + json.dumps(out))
    return 0


# ---------------------------------------------------------------- driver
def _run_worker(*args: str, timeout: float = WORKER_TIMEOUT) -> dict | str:
    try:
        # Mesa's on-disk shader cache would hide compile times on a second run
        env = {**os.environ, "MESA_SHADER_CACHE_DISABLE": "true"}
        res = subprocess.run([sys.executable, STANDALONE, "bench-perf-worker", *args], capture_output=True,
                             text=True, timeout=timeout, env=env)
    except subprocess.TimeoutExpired:
        return f"over {timeout:.0f} s"
    lines = [line for line in res.stdout.splitlines() if line.startswith("RESULT ")]
    if res.returncode != 0 or not lines:
        tail = [line for line in (res.stderr + res.stdout).splitlines() if "EGL" not in line][-1:]
        return "failed: " + (tail[0] if tail else f"exit {res.returncode}")
    return json.loads(lines[-1][len("RESULT "):])


def _scene_rows(kind: str, rows: list[dict], md: list[str], line) -> list[dict]:
    """One worker per bench scene: its rows go to ``rows`` and, formatted by
    ``line``, to the Markdown table; a failed scene gets one line saying why."""
    out = []
    for script in SCENES:
        r = _run_worker(kind, script)
        if isinstance(r, str):
            md.append(f"| {os.path.basename(script)} | all | {r} |")
            continue
        for row in r["rows"]:
            out.append(row)
            rows.append({"section": kind, **row})
            md.append(line(row))
        print(f"{kind}: {os.path.basename(script)} done", flush=True)
    return out


def _wall(cmd: list[str], repeats: int = 2, env: dict | None = None, timeout: float | None = None) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        subprocess.run(cmd, capture_output=True, check=True, env={**os.environ, **(env or {})}, timeout=timeout)
        times.append(time.perf_counter() - t0)
    return min(times)


def _renderer_name() -> str:
    code = ("import sys; sys.path.insert(0, sys.argv[1]); import bpy, gpu; from context import ensure_gpu; "
            "ensure_gpu(); print('NAME', gpu.platform.renderer_get())")
    res = subprocess.run([sys.executable, "-c", code, os.path.join(ROOT, "addon", "gpu")], capture_output=True,
                         text=True)
    names = [line[5:] for line in res.stdout.splitlines() if line.startswith("NAME ")]
    return names[0] if names else "unknown"


def _fit_exponent(ns, values) -> float:
    import numpy as np

    pts = [(math.log(n), math.log(v)) for n, v in zip(ns, values) if v > 0 and n >= 16]
    if len(pts) < 2:
        return float("nan")
    x, y = np.array(pts).T
    return float(np.polyfit(x, y, 1)[0])


def run() -> int:
    out_dir = os.path.join(ROOT, "bench")
    os.makedirs(out_dir, exist_ok=True)
    renderer = _renderer_name()
    print(f"sdf bench perf: GL renderer {renderer}", flush=True)
    rows: list[dict] = []
    md = bench_report.header("Speed against error", "./sdf bench perf", renderer)

    # anchor
    tmp = os.path.join(out_dir, ".anchor")
    os.makedirs(tmp, exist_ok=True)
    # whole processes vary by tenths of a second here: five rounds, the two alternating, medians compared
    hands, ourses = [], []
    for _ in range(ANCHOR_ROUNDS):
        hands.append(_wall([sys.executable, os.path.join(ROOT, "tools", "handwritten_tracer.py"),
                            os.path.join(tmp, "hand.exr")], repeats=1))
        ourses.append(_wall([os.path.join(ROOT, "sdf"), "bake", os.path.join(ROOT, "tools", "bench_scenes", "csg5.py"),
                             "--out", os.path.join(tmp, "ours.exr"), "--samples", "16"], repeats=1))
    hand, ours = statistics.median(hands), statistics.median(ourses)
    rows += [{"section": "anchor", "what": "hand-written tracer", "seconds": hand},
             {"section": "anchor", "what": "sdf bake", "seconds": ours}]
    md += ["## Against a hand-written tracer", "",
           "csg5 (five primitives: a difference, an intersection, a union), 1920x1080, 16 samples, shadows off; "
           f"whole-process wall time, median of {ANCHOR_ROUNDS} alternating runs (fastest in brackets).", "",
           "| renderer | seconds | ratio |", "|---|---:|---:|",
           f"| hand-written plain sphere tracer (tools/handwritten_tracer.py) | {hand:.2f} ({min(hands):.2f}) | 1.00 |",
           f"| `./sdf bake` | {ours:.2f} ({min(ourses):.2f}) | {ours / hand:.2f} ({min(ourses) / min(hands):.2f}) |",
           ""]
    print(f"anchor: hand-written {hand:.2f} s, sdf bake {ours:.2f} s ({ours / hand:.2f}x)", flush=True)
    md += ["The frame alone, in one process (compiles excluded, best of 3): the hand-written shader's draw "
           "and read-back against the renderer's render() of the program the bake chooses.", "",
           "| size | hand-written s | ours s | ratio |", "|---|---:|---:|---:|"]
    for fw, fh in ((960, 540), (1920, 1080)):
        r = _run_worker("anchor-frame", str(fw), str(fh), "16")
        if isinstance(r, str):
            md.append(f"| {fw}x{fh}, 16 samples | {r} | | |")
            continue
        rows.append({"section": "anchor frame", "what": f"{fw}x{fh}", "hand_s": r["hand_s"], "ours_s": r["ours_s"]})
        md.append(f"| {fw}x{fh}, 16 samples | {r['hand_s']:.3f} | {r['ours_s']:.3f} | {r['ours_s'] / r['hand_s']:.2f} |")
        print(f"anchor frame {fw}x{fh}: hand {r['hand_s']:.3f} s, ours {r['ours_s']:.3f} s", flush=True)
    md.append("")

    # step methods
    md += ["## Step methods", "",
           f"{FRAME_W}x{FRAME_H}, 1 sample, constant-folded programs; errors at {ERR_W}x{ERR_H} against the "
           f"float64 reference, outside the one-pixel silhouette band; depth in units of {SCENE_SIZE:g} (the "
           "scenes' size); budget px: rays that used the whole step budget; lost px: reference hits rendered "
           "as misses; tunnelled: hits more than 1e-3 past the reference's first root.", "",
           "| scene | method | frame ms | mean steps | p99 steps | budget px | mismatch | lost px | depth p99 | "
           "normal p99 (deg) | tunnelled px |", "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    method_rows = _scene_rows("methods", rows, md, lambda row: (
        f"| {row['scene']} | {row['method']} | {row['frame_ms']:.0f} | {row['mean_steps']:.1f} | "
        f"{row['p99_steps']:.0f} | {row['budget_px']} | {100 * row['mismatch']:.2f} % | {row['lost_px']} | "
        f"{row['depth_p99']:.1e} | {row['normal_p99']:.2f} | {row['tunnelled_px']} |"))
    if method_rows:
        md += ["", "Mean steps per pixel relative to SPHERE, averaged over the scenes:", ""]
        sphere = {r["scene"]: r for r in method_rows if r["method"] == "SPHERE"}
        for method, _, _ in CONFIGS:
            pairs = [(m, sphere[m["scene"]]) for m in method_rows if m["method"] == method]
            ratios = [m["mean_steps"] / s["mean_steps"] for m, s in pairs]
            times = [m["frame_ms"] / s["frame_ms"] for m, s in pairs]
            md.append(f"- {method}: steps {statistics.mean(ratios):.2f}x, frame time {statistics.mean(times):.2f}x")
    md.append("")

    # value variants
    md += ["## Uniform buffer or constants", "", f"{FRAME_W}x{FRAME_H}, 1 sample.", "",
           "| scene | variant | compile s | frame ms |", "|---|---|---:|---:|"]
    _scene_rows("variants", rows, md, lambda row: (
        f"| {row['scene']} | {row['variant']} | {row['compile_s']:.2f} | {row['frame_ms']:.0f} |"))
    print("variants done", flush=True)
    md.append("")

    # scale
    md += ["## Scale", "", "N spheres spread over a 40-unit square, 320x240, 1 sample, shadows off; compile "
           "time is the first render's excess over the next (Mesa's shader cache off). Each evaluator stops where "
           "it would take minutes (SCALE_RUNS in tools/bench_perf.py); generate ms for data is the encoding.", "",
           "| N | variant | read ms | generate ms | source KiB | compile s | frame ms |",
           "|---:|---|---:|---:|---:|---:|---:|"]
    scale_rows = []
    for variant, cull, top in SCALE_RUNS:
        for n in [n for n in SCALE_N if n <= top]:
            r = _run_worker("scale", str(n), variant, "cull" if cull else "nocull")
            if isinstance(r, str):
                md.append(f"| {n} | {variant}{', culled' if cull else ''} | {r} | | | | |")
                print(f"scale {n} {variant} {cull}: {r}", flush=True)
                break  # larger N only take longer
            row = r["rows"][0]
            scale_rows.append(row)
            rows.append({"section": "scale", **row})
            md.append(f"| {n} | {row['variant']} | {row['read_ms']:.0f} | {row['generate_ms']:.0f} | "
                      f"{row['source_kb']:.0f} | {row['compile_s']:.2f} | {row['frame_ms']:.0f} |")
            print(f"scale {n} {variant}: {row['frame_ms']:.0f} ms", flush=True)
    for variant in sorted({r["variant"] for r in scale_rows}):
        sub = [r for r in scale_rows if r["variant"] == variant]
        md.append(f"\nGrowth exponent ({variant}, N >= 16): frame time "
                  f"N^{_fit_exponent([r['n'] for r in sub], [r['frame_ms'] for r in sub]):.2f}, compile time "
                  f"N^{_fit_exponent([r['n'] for r in sub], [r['compile_s'] for r in sub]):.2f}.")

    md += ["", "## Instances", "", "A ten-primitive assembly (tools/bench_scenes/instances.py): its primitives "
           "placed once in the scene, and instanced 1 and 1,000 times (a collection instance each); 320x240, 1 "
           "sample. Instances share the assembly's code, so compile time does not grow with their number; "
           "each call of the field holds their loop, which costs more to compile than ten straight-line "
           "primitives. Tracer copies: one (the viewport, small bakes) or two (long bakes; "
           "codegen.first_apart).", "",
           "| placements | variant | tracer copies | generate (ms) | source (KiB) | compile (s) | "
           "compile / 10 primitives' | frame (ms) |",
           "|---|---|---|---:|---:|---:|---:|---:|"]
    for variant in ("constant", "uniform"):
        for copies in ("one", "two"):
            base_compile = None
            for n in INSTANCE_N:
                r = _run_worker("instances", str(n), variant, copies)
                label = "10 primitives" if n == 0 else f"{n} instance{'s' if n > 1 else ''}"
                if isinstance(r, str):
                    md.append(f"| {label} | {variant} | {copies} | {r} | | | | |")
                    continue
                row = r["rows"][0]
                rows.append({"section": "instances", **row})
                base_compile = row["compile_s"] if n == 0 else base_compile
                ratio = f"{row['compile_s'] / base_compile:.2f}" if base_compile else ""
                md.append(f"| {label} | {variant} | {copies} | {row['generate_ms']:.0f} | {row['source_kb']:.1f} | "
                          f"{row['compile_s']:.3f} | {ratio} | {row['frame_ms']:.0f} |")
                print(f"instances {label} {variant} {copies}: compile {row['compile_s']:.3f} s", flush=True)

    # whole bakes at scale, as a user runs them: the variant the bake chooses
    md += ["", "## Bakes at scale", "", "`./sdf bake` whole-process wall time (Blender's start included), 320x240, "
           "1 sample, the evaluator codegen.choose_variant picks; best of 2.", "",
           "| scene | seconds | ratio to 16 spheres |", "|---|---:|---:|"]
    bake_cmd = [os.path.join(ROOT, "sdf"), "bake", "", "--out", os.path.join(tmp, "scale.exr"), "--samples", "1"]
    base = None
    runs = [(f"{n} spheres", SPHERES_SCENE, {"SDF_BENCH_SPHERES": str(n)}) for n in BAKE_N]
    runs.append(("tree 100 levels deep", os.path.join(ROOT, "tools", "bench_scenes", "deep_tree.py"), {}))
    for label, script, env in runs:
        bake_cmd[2] = script
        try:
            seconds = _wall(bake_cmd, env=env, timeout=WORKER_TIMEOUT)
        except (subprocess.SubprocessError, OSError) as exc:
            md.append(f"| {label} | failed: {type(exc).__name__} | |")
            continue
        base = seconds if base is None else base
        rows.append({"section": "bake scale", "what": label, "seconds": seconds})
        md.append(f"| {label} | {seconds:.2f} | {seconds / base:.2f} |")
        print(f"bake {label}: {seconds:.2f} s", flush=True)

    with open(os.path.join(out_dir, "perf.csv"), "w", newline="", encoding="utf-8") as f:
        keys = sorted({k for r in rows for k in r})
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)
    bench_report.write("perf", md)
    _plots(out_dir, method_rows, scale_rows, renderer)
    print("\n".join(md))
    print(f"sdf bench perf: wrote bench/perf.csv, bench/perf.md and bench/perf_*.png")
    return 0


def _plots(out_dir: str, method_rows: list[dict], scale_rows: list[dict], renderer: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if method_rows:
        fig, ax = plt.subplots(figsize=(7, 4))
        scenes = sorted({r["scene"] for r in method_rows})
        width = 0.8 / len(CONFIGS)
        for i, (label, _, _) in enumerate(CONFIGS):
            vals = [next(r["mean_steps"] for r in method_rows if r["scene"] == s and r["method"] == label)
                    for s in scenes]
            ax.bar([j + i * width for j in range(len(scenes))], vals, width, label=label)
        ax.set_xticks([j + 0.4 - width / 2 for j in range(len(scenes))], scenes, rotation=20)
        ax.set_ylabel("mean steps per pixel")
        ax.set_title(f"Step methods ({renderer})", fontsize=9)
        ax.legend()
        fig.tight_layout()
        fig.savefig(os.path.join(out_dir, "perf_methods.png"), dpi=110)
        plt.close(fig)
    if scale_rows:
        fig, ax = plt.subplots(figsize=(7, 4))
        for variant in sorted({r["variant"] for r in scale_rows}):
            sub = [r for r in scale_rows if r["variant"] == variant]
            if sub:
                ax.loglog([r["n"] for r in sub], [r["frame_ms"] / 1000 for r in sub], "o-", label=f"frame, {variant}")
                ax.loglog([r["n"] for r in sub], [max(r["compile_s"], 1e-3) for r in sub], "s--",
                          label=f"compile, {variant}")
        ax.set_xlabel("spheres")
        ax.set_ylabel("seconds")
        ax.set_title(f"Scale, 320x240 ({renderer})", fontsize=9)
        ax.legend()
        fig.tight_layout()
        fig.savefig(os.path.join(out_dir, "perf_scale.png"), dpi=110)
        plt.close(fig)
