# SPDX-License-Identifier: GPL-3.0-or-later
"""``./sdf bench normals``: every normal stencil (scene.sdf.normal_method)
against exact analytic normals, as a function of the stencil radius
(scene.sdf.normal_epsilon), like the paper's Figure 5a.

Each surface is baked (one sample, the real shader) at each radius; the
error is measured at the baked hit points themselves, against the exact
gradient there: the sphere's and the torus's exact distances
(tests/reference.py) and the polynomial gradients of two algebraic surfaces
(tests/algebraic_reference.py). Pixels within two of a silhouette are left
out. The error is the paper's cosine distance 1 - cos(angle) (mean) and the
angle (median, p99), both between lines: two-sided surfaces face the viewer.

Writes bench/normals.csv, bench/normals.md and bench/normals.png (copied to
docs/ for the README).
"""
from __future__ import annotations

import csv
import importlib
import os
import shutil
import statistics
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import bench_report  # noqa: E402

EPSILONS = (1e-3, 3e-3, 0.01, 0.02, 0.03, 0.1, 0.3, 1.0, 3.0)
DEFAULT_EPSILON = 0.02
WIDTH, HEIGHT = 256, 192


def _surfaces(root: str):
    """(name, build(builder) -> exact unit normal at points (N, 3))."""
    sys.path.insert(0, os.path.join(root, "tests"))
    import algebraic_reference as aref
    import reference as ref

    def primitive(shape, normal, **props):
        def build(b):
            b.empty(shape.lower(), "PRIMITIVE", primitive=shape, **props)
            return normal
        return build

    def algebraic(name):
        entry = next(e for e in aref.HARD_SURFACES if e["name"] == name)
        terms = aref.entry_terms(entry)

        def build(b):
            obj = b.empty(name, "ALGEBRAIC", polynomial=entry["text"], bound_radius=entry["R"], mode=entry["mode"])
            for k, v in entry["names"].items():
                obj[k] = float(v)
            return lambda p: aref.normal(terms, p)
        return build

    return [
        ("sphere", primitive("SPHERE", lambda p: ref.sphere(p, 1.0)[1], radius=1.0)),
        ("torus", primitive("TORUS", lambda p: ref.torus(p, 1.0, 0.35)[1], radius=1.0, minor_radius=0.35)),
        ("torus quartic", algebraic("torus")),
        ("saddle", algebraic("saddle")),
    ]


def run(root: str, module: str) -> int:
    sys.path.insert(0, os.path.join(root, "tests"))
    import gpu
    import scenes_ref
    from conftest import SceneBuilder, look_at

    bake = importlib.import_module(module + ".addon.blender.bake")
    methods = importlib.import_module(module + ".addon.core.normals").NORMAL_METHODS
    rows = []
    t_start = time.perf_counter()
    for surface, build in _surfaces(root):
        b = SceneBuilder(f"bench normals {surface}")
        try:
            exact = build(b)
            location = (2.6, -3.4, 2.2)
            b.camera(location, look_at(location, (0, 0, 0)), lens=40.0, width=WIDTH, height=HEIGHT)
            scene = b.scene
            scene.sdf.samples, scene.sdf.shadows = 1, False
            b.update()
            _, dirs = scenes_ref.camera_rays(scene, WIDTH, HEIGHT)
            cam = scenes_ref.matrix(scene.camera)
            forward = -cam[:3, 2] / np.linalg.norm(cam[:3, 2])
            for method in methods:
                scene.sdf.normal_method = method
                for eps in EPSILONS:
                    scene.sdf.normal_epsilon = eps
                    bake.render_scene(scene)  # compile outside the timing (the radius is folded in)
                    times = []
                    for _ in range(3):
                        t0 = time.perf_counter()
                        result, _ = bake.render_scene(scene)
                        times.append(time.perf_counter() - t0)
                    hit = result.depth < 1e9
                    keep = hit & ~scenes_ref.silhouette_band(hit)
                    p = cam[:3, 3] + dirs * (result.depth / (dirs @ forward))[..., None]  # depth is planar
                    n_exact = exact(p[keep])
                    cos = np.clip(np.abs(np.sum(result.normal[keep] * n_exact, axis=-1)), 0.0, 1.0)
                    angle = np.degrees(np.arccos(cos))
                    footprint = 2.0 * np.tan(0.5 * scene.camera.data.angle) / WIDTH * result.depth[keep]
                    radius = eps * footprint + 1e-5 * np.linalg.norm(p[keep], axis=-1)
                    rows.append(dict(surface=surface, method=method, epsilon=eps,
                                     radius_world=float(np.median(radius)), pixels=int(keep.sum()),
                                     cosine_distance=float(np.mean(1.0 - cos)), median_deg=float(np.median(angle)),
                                     p99_deg=float(np.percentile(angle, 99)), frame_ms=1000 * statistics.median(times)))
        finally:
            b.remove()
        print(f"sdf bench: normals on {surface} done ({time.perf_counter() - t_start:.0f} s)", file=sys.stderr)
    _write(root, rows, methods, gpu.platform.renderer_get())
    return 0


def _write(root: str, rows: list[dict], methods, renderer: str) -> None:
    out = os.path.join(root, "bench")
    os.makedirs(out, exist_ok=True)
    with open(os.path.join(out, "normals.csv"), "w", newline="", encoding="utf-8") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    surfaces = list(dict.fromkeys(r["surface"] for r in rows))
    at = {(r["surface"], r["method"], r["epsilon"]): r for r in rows}
    lines = bench_report.header("Normal stencils", "./sdf bench normals", renderer) + [f"{WIDTH}x{HEIGHT}, one sample, shadows off; error at the baked hit points "
             "against exact normals, silhouettes left out. `./sdf bench normals`.", "",
             f"At the default radius ({DEFAULT_EPSILON} of the pixel footprint): mean cosine distance "
             "(1 - cos), its ratio to CENTRAL's (the paper's Figure 5b), p99 angle, and frame time.", ""]
    lines += ["| stencil | samples | " + " | ".join(f"{s}: 1-cos, /CENTRAL, p99 deg, ms" for s in surfaces) + " |",
              "|---|---:|" + "---|" * len(surfaces)]
    samples = {"FORWARD": 4, "CENTRAL": 6, "TETRAHEDRON": 4, "OCTAHEDRON": 6, "CUBE": 8, "ICOSAHEDRON": 12,
               "DODECAHEDRON": 20}
    for m in methods:
        cells = []
        for s in surfaces:
            r, c = at[s, m, DEFAULT_EPSILON], at[s, "CENTRAL", DEFAULT_EPSILON]
            cells.append(f"{r['cosine_distance']:.2e}, {r['cosine_distance'] / max(c['cosine_distance'], 1e-30):.2f}, "
                         f"{r['p99_deg']:.3f}, {r['frame_ms']:.0f}")
        lines.append(f"| {m} | {samples[m]} | " + " | ".join(cells) + " |")
    lines += ["", "Best radius (fraction of the footprint) for each stencil, by mean cosine distance:", "",
              "| stencil | " + " | ".join(surfaces) + " |", "|---|" + "---:|" * len(surfaces)]
    for m in methods:
        best = [min((r for r in rows if r["surface"] == s and r["method"] == m), key=lambda r: r["cosine_distance"])
                for s in surfaces]
        lines.append(f"| {m} | " + " | ".join(f"{r['epsilon']:g} ({r['cosine_distance']:.1e})" for r in best) + " |")
    bench_report.write("normals", lines)
    print("\n".join(lines))

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(surfaces), figsize=(4.2 * len(surfaces), 3.8), sharey=True)
    for ax, s in zip(axes, surfaces):
        for m in methods:
            pts = sorted((r["radius_world"], r["cosine_distance"]) for r in rows if r["surface"] == s and r["method"] == m)
            ax.loglog([x for x, _ in pts], [max(y, 1e-16) for _, y in pts], marker=".", label=m.lower())
        ax.set_title(s)
        ax.set_xlabel("stencil radius (world units)")
        ax.grid(True, which="both", alpha=0.3)
    axes[0].set_ylabel("mean cosine distance")
    axes[-1].legend(fontsize=7)
    fig.suptitle("Normal stencils against exact normals (cf. Balint & Valasek 2018, Figure 5a)", fontsize=10)
    fig.tight_layout()
    png = os.path.join(out, "normals.png")
    fig.savefig(png, dpi=110)
    os.makedirs(os.path.join(root, "docs"), exist_ok=True)
    shutil.copy(png, os.path.join(root, "docs", "normals.png"))
    print(f"sdf bench: bench/normals.csv, bench/normals.md, {png} (and docs/normals.png)")
