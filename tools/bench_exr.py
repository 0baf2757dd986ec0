# SPDX-License-Identifier: GPL-3.0-or-later
"""``./sdf bench exr``: what the EXR's depth and compression cost in a whole
1080p bake, to choose the defaults from.

One render of scenes/csg_showcase.py at 1920x1080 (16 samples, the default),
then its 12 channels written with every depth (float, half) and codec (zip,
piz, dwaa, none), each write taken the best of three, with its file size and
the whole bake's time (render plus that write) and the largest error that
half floats and DWAA's lossy compression leave in the colour channels.
Writes bench/exr.md."""
from __future__ import annotations

import importlib
import os
import runpy
import sys
import tempfile
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import bench_report  # noqa: E402

DEPTHS = ("float", "half")
CODECS = ("zip", "piz", "dwaa", "none")


def run(root: str, module: str) -> int:
    import bpy
    import gpu
    import OpenImageIO as oiio

    mod = lambda name: importlib.import_module(module + "." + name)  # noqa: E731
    bake, image_io, read_scene = mod("addon.blender.bake"), mod("addon.output.image_io"), mod("addon.blender.read_scene")
    runpy.run_path(os.path.join(root, "scenes", "csg_showcase.py"), run_name="__main__")
    scene = bpy.context.scene
    t0 = time.perf_counter()
    result, _ = bake.render_scene(scene, 1920, 1080)
    render_s = time.perf_counter() - t0
    channels = bake.exr_channels(result)
    display = read_scene.display_transform(scene)
    colour = np.stack([channels[c] for c in "RGBA"], axis=-1)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for depth in DEPTHS:
            for codec in CODECS:
                path = os.path.join(tmp, f"{depth}_{codec}.exr")
                best = float("inf")
                for _ in range(3):
                    t = time.perf_counter()
                    image_io.write_image(path, channels, display, depth, codec)
                    best = min(best, time.perf_counter() - t)
                buf = oiio.ImageBuf(path)
                back = np.array(buf.get_pixels(oiio.FLOAT))
                names = list(buf.spec().channelnames)
                got = np.stack([back[..., names.index(c)] for c in "RGBA"], axis=-1)
                err = float(np.abs(got - colour).max() / max(float(np.abs(colour).max()), 1e-12))
                rows.append((depth, codec, best, os.path.getsize(path), err))
                print(f"exr {depth} {codec}: {best:.3f} s, {os.path.getsize(path) / 2**20:.1f} MB", flush=True)
    lines = bench_report.header("EXR depth and compression", "./sdf bench exr", gpu.platform.renderer_get()) + [
        f"scenes/csg_showcase.py at 1920x1080, {scene.sdf.samples} samples: the render took {render_s:.2f} s. "
        f"{len(channels)} channels; each write the best of three. Error: the largest difference in R, G, B, A "
        "read back, relative to the largest value.", "",
        "| depth | codec | write (s) | whole bake (s) | write's share | size (MB) | colour error |",
        "|---|---|---:|---:|---:|---:|---:|"]
    for depth, codec, seconds, size, err in rows:
        whole = render_s + seconds
        lines.append(f"| {depth} | {codec} | {seconds:.3f} | {whole:.2f} | {100 * seconds / whole:.1f} % | "
                     f"{size / 2**20:.1f} | {err:.1e} |")
    path = bench_report.write("exr", lines)
    print("\n".join(lines))
    print(f"sdf bench: {path}")
    return 0
