# SPDX-License-Identifier: GPL-3.0-or-later
"""Driver behind the ``./sdf`` launcher: runs under the bpy wheel's Python,
outside any extension. It starts an empty factory scene, enables the
extension straight from this source tree, runs a scene script and bakes it
through the extension's own ``sdf`` command.

Run as a script: ``python addon/blender/standalone.py bake SCENE.py --out FILE``.
Exit codes: 0 done, 1 the scene script raised, 2 bad input.
"""
from __future__ import annotations

import atexit
import importlib
import os
import runpy
import shutil
import sys
import tempfile
import traceback

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
EXTENSION_ID = "sdf_render"
DEV_REPO = "sdf_dev"
MODULE = f"bl_ext.{DEV_REPO}.{EXTENSION_ID}"


def enable_from_source(reset: bool = True):
    """Start from factory settings (no objects), register this tree as an
    extension of a throw-away repository, enable it and make the GPU module
    usable. Returns the extension's package."""
    import bpy

    if reset:
        bpy.ops.wm.read_factory_settings(use_empty=True)
    repo_dir = tempfile.mkdtemp(prefix="sdf-ext-")
    atexit.register(shutil.rmtree, repo_dir, True)
    os.symlink(ROOT, os.path.join(repo_dir, EXTENSION_ID))
    repos = bpy.context.preferences.extensions.repos
    old = repos.get(DEV_REPO)
    if old is not None:
        repos.remove(old)
    repos.new(name=DEV_REPO, module=DEV_REPO, custom_directory=repo_dir, source="USER")
    bpy.ops.preferences.addon_enable(module=MODULE)
    mod = importlib.import_module(MODULE)
    importlib.import_module(MODULE + ".addon.gpu.context").ensure_gpu()
    return mod


def _usage() -> int:
    print("usage: sdf bake SCENE.py --out FILE [--width W] [--height H] [--samples N]", file=sys.stderr)
    return 2


def bake_main(argv: list[str]) -> int:
    if not argv or argv[0].startswith("-"):
        print("sdf bake: missing scene script (sdf bake SCENE.py --out FILE ...)", file=sys.stderr)
        return 2
    script, options = argv[0], argv[1:]
    if not os.path.isfile(script):
        print(f"sdf bake: scene script {script} does not exist", file=sys.stderr)
        return 2
    enable_from_source()
    cli = importlib.import_module(MODULE + ".addon.blender.cli")
    try:
        args = cli.parse_bake_args(options)
    except cli.UsageError as exc:
        print(f"sdf bake: {exc}", file=sys.stderr)
        return 2
    if _run_scene(script):
        return 1
    return cli.run_bake(args)


def _run_scene(script: str) -> int:
    """Run a scene script into the empty scene; 1 (with traceback) if it raises."""
    try:
        runpy.run_path(os.path.abspath(script), run_name="__main__")
    except SystemExit as exc:
        if exc.code not in (None, 0):
            traceback.print_exc()
            return 1
    except BaseException:
        traceback.print_exc()
        return 1
    return 0


def bench_one(script: str, width: int, height: int, repeats: int) -> int:
    """Time one scene: median wall time of ``repeats`` single-sample renders
    after a warm-up (which compiles), plus steps per pixel. Prints JSON."""
    import json
    import statistics
    import time

    import bpy
    import gpu

    enable_from_source()
    if _run_scene(script):
        return 1
    bake = importlib.import_module(MODULE + ".addon.blender.bake")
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
        "mean_steps": float(steps.mean()), "p99_steps": float(np.percentile(steps, 99)),
        "hit_fraction": float((result.depth < 1e9).mean()),
        "renderer": gpu.platform.renderer_get(),
    }))
    return 0


def bench_main(argv: list[str]) -> int:
    """``sdf bench [demo]``: frame time and steps per pixel of every demo scene."""
    import json
    import subprocess

    if argv and argv[0] not in ("demo",):
        print(f"sdf bench: unknown benchmark '{argv[0]}' (available: demo)", file=sys.stderr)
        return 2
    width, height, repeats = 640, 480, 5
    rows = []
    for name in sorted(os.listdir(os.path.join(ROOT, "scenes"))):
        if not name.endswith(".py"):
            continue
        res = subprocess.run([sys.executable, os.path.abspath(__file__), "bench-one", os.path.join(ROOT, "scenes", name),
                              str(width), str(height), str(repeats)], capture_output=True, text=True)
        line = [l for l in res.stdout.splitlines() if l.startswith("{")]
        if res.returncode != 0 or not line:
            sys.stderr.write(res.stderr)
            print(f"sdf bench: scene {name} failed", file=sys.stderr)
            return 1
        rows.append(json.loads(line[-1]))
    out_dir = os.path.join(ROOT, "bench")
    os.makedirs(out_dir, exist_ok=True)
    table = [f"GL renderer: {rows[0]['renderer']}; {width}x{height}, 1 sample per pixel, median of {repeats} frames.", "",
             "| scene | frame time (ms) | mean steps/pixel | p99 steps/pixel | pixels hit |",
             "|---|---:|---:|---:|---:|"]
    for r in rows:
        table.append(f"| {r['scene']} | {r['frame_ms']:.0f} | {r['mean_steps']:.1f} | {r['p99_steps']:.0f} | "
                     f"{100 * r['hit_fraction']:.0f} % |")
    text = "\n".join(table) + "\n"
    with open(os.path.join(out_dir, "demo.md"), "w", encoding="utf-8") as f:
        f.write(text)
    print(text, end="")
    print(f"sdf bench: table written to {os.path.join(out_dir, 'demo.md')}")
    return 0


def main(argv: list[str]) -> int:
    if not argv:
        return _usage()
    if argv[0] == "bake":
        return bake_main(argv[1:])
    if argv[0] == "bench":
        return bench_main(argv[1:])
    if argv[0] == "bench-one":
        return bench_one(argv[1], int(argv[2]), int(argv[3]), int(argv[4]))
    print(f"sdf: unknown command '{argv[0]}'", file=sys.stderr)
    return _usage()


if __name__ == "__main__":
    code = main(sys.argv[1:])
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)  # skip Blender's slow, noisy teardown; files are already closed
