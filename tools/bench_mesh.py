# SPDX-License-Identifier: GPL-3.0-or-later
"""``./sdf bench mesh``: Convert to Mesh against the float64 reference
surfaces, in voxel units, against resolution.

- Reference shapes meshed from their exact float64 distance (the mesher
  alone, core/mesher.py): a ball, a box turned off the grid's axes and a
  box less a ball. Dual contouring (the product), surface nets (each
  vertex at its crossings' mean) and marching cubes (scikit-image, on the
  field sampled densely on the same grid in numpy: the baseline) side by
  side.
- Errors: mesh to surface (the exact distance at points spread over every
  triangle: p99, max) and surface to mesh (2,000 points on the true surface
  to the nearest triangle within 4 voxels: p99, max), their larger being the two-sided
  Hausdorff distance; along the turned box's true edges (p99, max).
- Adaptivity (core/simplify.py) at 128 cells: triangles and errors against
  the dense mesh's.
- Cost: triangles, seconds (and triangles a second), peak Python memory
  (tracemalloc), and the field evaluations against the dense grid's nodes
  (the bricks skipped by the bound).
- The CSG scene of the tests (tests/scenes_ref.build_csg) through the GPU
  probe (addon/blender/meshing.py), the product's path: seconds and
  triangles, against the baseline (its float64 reference sampled densely
  in numpy, then marching cubes) on the same voxel size.

Writes bench/mesh.md and bench/mesh.csv, and the plots to docs/mesh_bench.png.
"""
from __future__ import annotations

import csv
import importlib
import os
import sys
import time
import tracemalloc

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import bench_report  # noqa: E402
sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "tests"))
from reference import distance_to_triangles  # noqa: E402  (the tests' float64 reference)

RESOLUTIONS = (32, 64, 128, 256)
ADAPTIVITIES = (0.25, 0.5, 1.0)  # at 128 cells a side


def _turn(ax, ay):
    cx, sx, cy, sy = np.cos(ax), np.sin(ax), np.cos(ay), np.sin(ay)
    return np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]]) @ np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])


ROT = _turn(0.4, 0.7)
HALF = np.array([0.7, 0.5, 0.4])


def _box(p, half=HALF, rot=ROT):
    q = np.abs(p @ rot) - half
    return np.linalg.norm(np.maximum(q, 0.0), axis=1) + np.minimum(q.max(axis=1), 0.0)


def _ball(p, c=(0.0, 0.0, 0.0), r=1.0):
    return np.linalg.norm(p - np.asarray(c), axis=1) - r


def _cut(p):
    return np.maximum(_box(p, np.array([0.8, 0.8, 0.8]), np.eye(3)), -_ball(p, (0.3, 0.1, 0.8), 0.6))


def _box_surface(n, half=HALF, rot=ROT, rng=None):
    """Points on the turned box's faces, area-weighted."""
    rng = rng or np.random.default_rng(0)
    areas = np.array([half[1] * half[2], half[0] * half[2], half[0] * half[1]])
    ax = rng.choice(3, size=n, p=areas / areas.sum())
    q = (2 * rng.random((n, 3)) - 1) * half
    q[np.arange(n), ax] = np.where(rng.random(n) < 0.5, -1, 1) * half[ax]
    return q @ rot.T


def _ball_surface(n, rng=None):
    rng = rng or np.random.default_rng(0)
    u = rng.normal(size=(n, 3))
    return u / np.linalg.norm(u, axis=1, keepdims=True)


def _cut_surface(n, rng=None):
    """Rejection: points on the box faces outside the ball and on the ball inside the box."""
    rng = rng or np.random.default_rng(0)
    pts = np.concatenate([_box_surface(4 * n, np.array([0.8, 0.8, 0.8]), np.eye(3), rng),
                          np.array([0.3, 0.1, 0.8]) + 0.6 * _ball_surface(2 * n, rng)])
    keep = np.abs(_cut(pts)) < 1e-9
    return pts[keep][:n]


def _box_edges():
    s = np.linspace(-1, 1, 81)
    pts = []
    for ax in range(3):
        o = [i for i in range(3) if i != ax]
        for a in (-1, 1):
            for b in (-1, 1):
                q = np.zeros((len(s), 3))
                q[:, ax] = s * HALF[ax]
                q[:, o[0]], q[:, o[1]] = a * HALF[o[0]], b * HALF[o[1]]
                pts.append(q)
    return np.concatenate(pts) @ ROT.T


def _on_triangles(v, t, per: int = 3):
    """Points spread over every triangle (its centroid and points towards its corners)."""
    a, b, c = v[t[:, 0]], v[t[:, 1]], v[t[:, 2]]
    pts = [(a + b + c) / 3.0]
    for w in ((0.6, 0.2, 0.2), (0.2, 0.6, 0.2), (0.2, 0.2, 0.6))[:per]:
        pts.append(w[0] * a + w[1] * b + w[2] * c)
    return np.concatenate(pts)


def _measure(mesher, name, f, surface, n, sharp, adaptivity=0.0, errors=True):
    lo, hi = np.full(3, -1.3), np.full(3, 1.3)
    h = (hi - lo).max() / n
    asked = []
    tracemalloc.start()
    t0 = time.perf_counter()
    m = mesher.mesh_grid(lambda p: asked.append(len(p)) or f(p), lo, hi, h, sharp=sharp, adaptivity=adaptivity)
    seconds = time.perf_counter() - t0
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    use = m.edge_use()
    kind = ("dual contouring" if sharp else "surface nets") + (f", adaptivity {adaptivity:g}" if adaptivity else "")
    row = {"shape": name, "mesher": kind, "resolution": n, "triangles": len(m.triangles),
           "seconds": seconds, "tri_per_s": len(m.triangles) / seconds, "peak_mb": peak / 1e6,
           "evaluations": sum(asked), "dense_nodes": int(np.prod(m.stats["grid"])), "closed": bool(np.all(use == 2))}
    if not errors:
        return row
    to_surface = np.abs(f(_on_triangles(m.vertices, m.triangles))) / h
    samples = surface(2000)
    # merged triangles span many voxels: their centroids may lie beyond any reach
    reach = None if adaptivity else 4 * h
    from_surface = distance_to_triangles(samples, m.vertices, m.triangles, reach) / h
    row.update({"to_surface_p99": float(np.percentile(to_surface, 99)), "to_surface_max": float(to_surface.max()),
                "from_surface_p99": float(np.percentile(from_surface, 99)),
                "from_surface_max": float(from_surface.max())})
    row["hausdorff_max"] = max(row["to_surface_max"], row["from_surface_max"])
    if name == "turned box":
        e = distance_to_triangles(_box_edges(), m.vertices, m.triangles, reach) / h
        row["edge_p99"], row["edge_max"] = float(np.percentile(e, 99)), float(e.max())
    return row


def _marching_cubes(f, lo, hi, h):
    """The baseline: the field sampled on every node of the same grid in
    numpy, then scikit-image's marching cubes (Lewiner's variant)."""
    from skimage.measure import marching_cubes

    shape = tuple(int(np.ceil(e / h)) + 1 for e in (np.asarray(hi) - np.asarray(lo)))
    axes = [lo[i] + h * np.arange(shape[i]) for i in range(3)]
    t0 = time.perf_counter()
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    volume = f(grid).reshape(shape)
    del grid
    v, t, _, _ = marching_cubes(volume, level=0.0, spacing=(h, h, h), allow_degenerate=False)
    return v + np.asarray(lo), t.astype(np.int64), time.perf_counter() - t0


def _measure_mc(mesher, name, f, surface, n):
    lo, hi = np.full(3, -1.3), np.full(3, 1.3)
    h = (hi - lo).max() / n
    tracemalloc.start()
    v, t, seconds = _marching_cubes(f, lo, hi, h)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    m = mesher.Mesh(v, t)
    to_surface = np.abs(f(_on_triangles(v, t))) / h
    from_surface = distance_to_triangles(surface(2000), v, t, 4 * h) / h
    row = {"shape": name, "mesher": "marching cubes (scikit-image, dense numpy sampling)", "resolution": n,
           "triangles": len(t), "seconds": seconds, "tri_per_s": len(t) / seconds, "peak_mb": peak / 1e6,
           "evaluations": int(np.prod([int(np.ceil(2.6 / h)) + 1] * 3)),
           "dense_nodes": int(np.prod([int(np.ceil(2.6 / h)) + 1] * 3)), "closed": bool(np.all(m.edge_use() == 2)),
           "to_surface_p99": float(np.percentile(to_surface, 99)), "to_surface_max": float(to_surface.max()),
           "from_surface_p99": float(np.percentile(from_surface, 99)), "from_surface_max": float(from_surface.max())}
    row["hausdorff_max"] = max(row["to_surface_max"], row["from_surface_max"])
    if name == "turned box":
        e = distance_to_triangles(_box_edges(), v, t, 4 * h) / h
        row["edge_p99"], row["edge_max"] = float(np.percentile(e, 99)), float(e.max())
    return row


def _scene_rows(root: str, module: str) -> list[dict]:
    sys.path.insert(0, os.path.join(root, "tests"))
    import scenes_ref
    from conftest import SceneBuilder

    import reference as ref

    meshing = importlib.import_module(module + ".addon.blender.meshing")
    mesher_mod = importlib.import_module(module + ".addon.core.mesher")
    rows = []
    for n in (64, 128, 256):
        b = SceneBuilder(f"bench mesh csg {n}")
        try:
            tree, _ = scenes_ref.build_csg(b)
            meshing.mesh_scene(b.scene, resolution=16)  # compiles the probe programs
            t0 = time.perf_counter()
            m = meshing.mesh_scene(b.scene, resolution=n)
            seconds = time.perf_counter() - t0
            rows.append({"shape": "CSG scene (GPU probe)", "mesher": "dual contouring", "resolution": n,
                         "triangles": len(m.triangles), "seconds": seconds, "tri_per_s": len(m.triangles) / seconds,
                         "closed": bool(np.all(m.edge_use() == 2)), "warnings": "; ".join(m.warnings())})
            # the baseline on the same voxel over the mesh's box: the float64
            # reference of the scene sampled densely in numpy, then marching cubes
            h = m.stats["voxel"]
            lo, hi = m.vertices.min(axis=0) - 2 * h, m.vertices.max(axis=0) + 2 * h
            v, t, base = _marching_cubes(lambda p: ref.scene_eval(tree, p)[0], lo, hi, h)
            rows.append({"shape": "CSG scene (numpy reference)", "mesher": "marching cubes (scikit-image)",
                         "resolution": n, "triangles": len(t), "seconds": base, "tri_per_s": len(t) / base,
                         "closed": bool(np.all(mesher_mod.Mesh(v, t).edge_use() == 2)), "warnings": ""})
        finally:
            b.remove()
    return rows


def _plot(rows: list[dict], path: str) -> None:
    """Two-sided Hausdorff max, edge error and seconds against resolution,
    per shape and mesher (dense meshes)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2))
    styles = {"dual contouring": "-o", "surface nets": "--s", "marching cubes (scikit-image, dense numpy sampling)": ":^"}
    for shape, colour in (("ball", "C0"), ("turned box", "C1"), ("box less a ball", "C2")):
        for mesher, style in styles.items():
            sel = sorted((r for r in rows if r["shape"] == shape and r["mesher"] == mesher and "hausdorff_max" in r),
                         key=lambda r: r["resolution"])
            if not sel:
                continue
            n = [r["resolution"] for r in sel]
            label = f"{shape}, {mesher.split(' (')[0]}"
            axes[0].plot(n, [r["hausdorff_max"] for r in sel], style, color=colour, label=label)
            axes[2].plot(n, [r["seconds"] for r in sel], style, color=colour, label=label)
            if "edge_max" in sel[0]:
                axes[1].plot(n, [r["edge_max"] for r in sel], style, color=colour, label=label)
    for ax, title in zip(axes, ("two-sided Hausdorff max (voxels)", "turned box: along its true edges, max (voxels)",
                                "seconds (numpy field)")):
        ax.set_xscale("log", base=2)
        ax.set_xlabel("cells along the bounds")
        ax.set_title(title)
        ax.grid(True, alpha=0.3)
    axes[2].set_yscale("log")
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def run(root: str, module: str) -> int:
    import gpu

    mesher = importlib.import_module(module + ".addon.core.mesher")
    _marching_cubes(_ball, np.full(3, -1.3), np.full(3, 1.3), 0.3)  # loads scikit-image's modules
    rows = []
    shapes = (("ball", _ball, _ball_surface), ("turned box", _box, _box_surface), ("box less a ball", _cut, _cut_surface))
    for name, f, surface in shapes:
        for sharp in (True, False):
            for n in RESOLUTIONS:
                row = _measure(mesher, name, f, surface, n, sharp)
                rows.append(row)
                print(f"mesh {name} {row['mesher']} {n}: {row['triangles']} triangles, {row['seconds']:.2f} s, "
                      f"Hausdorff max {row['hausdorff_max']:.3f} voxels", flush=True)
        for n in RESOLUTIONS:
            row = _measure_mc(mesher, name, f, surface, n)
            rows.append(row)
            print(f"mesh {name} marching cubes {n}: {row['triangles']} triangles, {row['seconds']:.2f} s, "
                  f"Hausdorff max {row['hausdorff_max']:.3f} voxels", flush=True)
        for adaptivity in ADAPTIVITIES:
            row = _measure(mesher, name, f, surface, 128, True, adaptivity)
            rows.append(row)
            print(f"mesh {name} {row['mesher']} 128: {row['triangles']} triangles, {row['seconds']:.2f} s, "
                  f"Hausdorff max {row['hausdorff_max']:.3f} voxels", flush=True)
    # an effective 1024^3 grid: time and memory (its errors would take minutes to measure)
    row = _measure(mesher, "ball", _ball, _ball_surface, 1024, True, errors=False)
    rows.append(row)
    print(f"mesh ball 1024: {row['triangles']} triangles, {row['seconds']:.2f} s, peak {row['peak_mb']:.0f} MB",
          flush=True)
    rows += _scene_rows(root, module)
    out = os.path.join(root, "bench")
    os.makedirs(out, exist_ok=True)
    keys = sorted({k for r in rows for k in r})
    with open(os.path.join(out, "mesh.csv"), "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)
    md = bench_report.header("Convert to Mesh", "./sdf bench mesh", gpu.platform.renderer_get()) + [
          "tools/bench_mesh.py. Errors in voxels against the exact float64 surface; memory is Python's peak "
          "(tracemalloc).", "",
          "| shape | mesher | N | triangles | s | triangles/s | peak MB | field evaluations / grid nodes | closed | "
          "mesh→surface p99 / max | surface→mesh p99 / max | edges p99 / max |",
          "|---|---|---:|---:|---:|---:|---:|---:|---|---|---|---|"]
    for r in rows:
        if "evaluations" not in r:
            continue
        edge = f"{r['edge_p99']:.3f} / {r['edge_max']:.3f}" if "edge_p99" in r else ""
        errors = (f"{r['to_surface_p99']:.3f} / {r['to_surface_max']:.3f} | "
                  f"{r['from_surface_p99']:.3f} / {r['from_surface_max']:.3f}") if "to_surface_p99" in r else \
            "not measured | not measured"
        md.append(f"| {r['shape']} | {r['mesher']} | {r['resolution']} | {r['triangles']} | {r['seconds']:.2f} | "
                  f"{r['tri_per_s']:,.0f} | {r['peak_mb']:.0f} | {r['evaluations'] / r['dense_nodes']:.2f} | "
                  f"{'yes' if r['closed'] else 'NO'} | {errors} | {edge} |")
    md += ["", "The product's path (the generated program sampled by the GPU probe), compiles excluded:", "",
           "| scene | N | triangles | s | triangles/s | closed | warnings |", "|---|---:|---:|---:|---:|---|---|"]
    for r in rows:
        if "evaluations" in r:
            continue
        md.append(f"| {r['shape']} | {r['resolution']} | {r['triangles']} | {r['seconds']:.2f} | "
                  f"{r['tri_per_s']:,.0f} | {'yes' if r['closed'] else 'NO'} | {r['warnings']} |")
    _plot(rows, os.path.join(root, "docs", "mesh_bench.png"))  # the README shows it
    md += ["", "![Errors and time against resolution](../docs/mesh_bench.png)"]
    bench_report.write("mesh", md)
    print("\n".join(md))
    return 0
