# SPDX-License-Identifier: GPL-3.0-or-later
"""Does Blender's Vulkan backend draw what OpenGL draws? Bake one scene of
scenes/ in a Blender binary with a window, under the backend it was started
with, then compare two folders of such bakes.

The bpy wheel cannot take part: it chooses OpenGL when it is imported
(docs/dev/compatibility.md#vulkan). Background Blender 4.3 with
``--gpu-backend vulkan`` crashes in ``vkGetPhysicalDeviceProperties2``, so
the bake runs in a window (Xvfb will do; ``tools/blender_chroot.sh`` sets
up such a Blender on a Debian machine)::

    for b in opengl vulkan; do for s in scenes/*.py; do
      DISPLAY=:99 blender --gpu-backend $b --factory-startup \\
        --python tools/backend_parity.py -- bake $s out/parity/$b
    done; done
    .venv/bin/python tools/backend_parity.py compare out/parity/opengl out/parity/vulkan

A bake writes ``NAME.exr`` (every pass) and prints the backend it ran on.
The comparison reads both with OpenImageIO and reports, per scene and pass,
the largest difference and the share of pixels that differ by more than
1e-3 (depth relative to itself); it exits 1 when a scene is missing or a
pass differs past that.
"""
from __future__ import annotations

import os
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TOLERANCE = 1e-3


def bake(scene_script: str, out_dir: str, width: int = 320, height: int = 240) -> int:
    import bpy

    sys.path.insert(0, os.path.join(ROOT, "addon", "blender"))
    import standalone

    standalone.enable_from_source()
    if standalone._run_scene(scene_script):
        return 1
    import gpu

    backend = gpu.platform.backend_type_get()
    name = os.path.splitext(os.path.basename(scene_script))[0]
    os.makedirs(out_dir, exist_ok=True)
    scene = bpy.context.scene
    scene.render.resolution_x, scene.render.resolution_y, scene.render.resolution_percentage = width, height, 100
    path = os.path.join(out_dir, name + ".exr")
    done = bpy.ops.sdf.bake(filepath=path)
    print(f"backend_parity: {name} on {backend} ({gpu.platform.renderer_get()}): {done}", flush=True)
    return 0 if done == {"FINISHED"} else 1


def compare(dir_a: str, dir_b: str) -> int:
    import numpy as np
    import OpenImageIO as oiio

    names = sorted(f for f in os.listdir(dir_a) if f.endswith(".exr"))
    if not names:
        print(f"backend_parity: no .exr in {dir_a}", file=sys.stderr)
        return 1
    bad = 0
    for name in names:
        other = os.path.join(dir_b, name)
        if not os.path.isfile(other):
            print(f"{name}: missing from {dir_b}")
            bad += 1
            continue
        a, b = oiio.ImageBuf(os.path.join(dir_a, name)), oiio.ImageBuf(other)
        channels = list(a.spec().channelnames)
        if channels != list(b.spec().channelnames):
            print(f"{name}: channels differ: {channels} against {list(b.spec().channelnames)}")
            bad += 1
            continue
        pa, pb = np.array(a.get_pixels(oiio.FLOAT)), np.array(b.get_pixels(oiio.FLOAT))
        cells = []
        for i, ch in enumerate(channels):
            x, y = pa[..., i].astype(np.float64), pb[..., i].astype(np.float64)
            if ch == "Z":  # misses are 1e10 on both sides; hits compare relative to depth
                diff = np.abs(x - y) / np.maximum(np.minimum(np.abs(x), np.abs(y)), 1.0)
            else:
                diff = np.abs(x - y)
            share = float((diff > TOLERANCE).mean())
            cells.append(f"{ch} {diff.max():.1e}/{share:.2%}")
            bad += share > 0.001
        print(f"{name}: " + ", ".join(cells))
    print(f"backend_parity: {len(names)} scenes, {bad} passes past {TOLERANCE} on more than 0.1 % of pixels")
    return 1 if bad else 0


def main(argv: list[str]) -> int:
    if len(argv) == 3 and argv[0] == "bake":
        return bake(argv[1], argv[2])
    if len(argv) == 3 and argv[0] == "compare":
        return compare(argv[1], argv[2])
    print(__doc__, file=sys.stderr)
    return 2


if __name__ == "__main__":
    args = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else sys.argv[1:]
    code = main(args)
    if "bpy" in sys.modules and not sys.modules["bpy"].app.background:
        sys.modules["bpy"].ops.wm.quit_blender()
    if code:
        sys.exit(code)
