# SPDX-License-Identifier: GPL-3.0-or-later
"""``./sdf bench algebraic``: every estimator over a range of step budgets on
the hard-surface suite, error against cost, measured against the float64
oracle of tests/ (the benchmark's reference, as in the test suite).

Writes bench/algebraic.csv, bench/algebraic.md, bench/algebraic.png (error
against cost) and bench/algebraic_heatmap.png (the paper's Figure 4: steps
per pixel on its surface for each estimator, light blue 1 step, red >= 70);
the two images are copied to docs/ for the README.
"""
from __future__ import annotations

import csv
import importlib
import os
import statistics
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import bench_report  # noqa: E402

ESTIMATORS = ("EXACT", "LIPSCHITZ", "TAYLOR", "QUADRATIC", "LINEAR")
BUDGETS = (8, 16, 32, 64, 128, 256)
VIEWS = ("near", "far", "axis_x")


def run(root: str, module: str) -> int:
    sys.path.insert(0, os.path.join(root, "tests"))
    import algebraic_cases as cases
    import algebraic_reference as aref
    import gpu
    from conftest import SceneBuilder

    bake = importlib.import_module(module + ".addon.blender.bake")
    surfaces = [e for e in aref.HARD_SURFACES if aref.degree(aref.entry_terms(e)) <= 10]
    rows = []
    t_start = time.perf_counter()
    for est in ESTIMATORS:
        for entry in surfaces:
            for view_name in VIEWS:
                b = SceneBuilder(f"bench {est} {entry['name']} {view_name}"[:60])
                try:
                    _, view = cases.setup(b, entry, view_name, est)
                    b.scene.sdf.shadows = False
                    bake.render_scene(b.scene, samples=1)  # compile outside the timing
                    for budget in BUDGETS:
                        b.scene.sdf.max_steps = budget
                        times = []
                        for _ in range(2):
                            t0 = time.perf_counter()
                            result, _ = bake.render_scene(b.scene, samples=1)
                            times.append(time.perf_counter() - t0)
                        m = cases.compare(entry, view, result, strict=False)
                        rows.append(dict(estimator=est, budget=budget, surface=entry["name"], view=view_name,
                                         frame_ms=1000 * min(times), mean_steps=float(result.steps.mean()),
                                         p99_steps=float(np.percentile(result.steps, 99)),
                                         mean_inner=float(result.inner_steps.mean()), **m))
                finally:
                    b.remove()
        print(f"sdf bench: {est} done ({time.perf_counter() - t_start:.0f} s)", file=sys.stderr)
    out = os.path.join(root, "bench")
    os.makedirs(out, exist_ok=True)
    with open(os.path.join(out, "algebraic.csv"), "w", newline="", encoding="utf-8") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    summary = _summarise(rows)
    renderer = gpu.platform.renderer_get()
    lines = bench_report.header("Algebraic estimators", "./sdf bench algebraic", renderer) + [f"{len(surfaces)} surfaces x {len(VIEWS)} views ({', '.join(VIEWS)}), "
             "65x49 pixels each, 1 sample, no shadows; errors against the float64 oracle.", "",
             "| estimator | step budget | mean steps | p99 steps | mean inner iterations | frame ms (sum) | "
             "depth p99 / R (worst case) | depth p99 / R (median case) | mismatch (mean) | tunnelled px | false hits |",
             "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for s in summary:
        lines.append(f"| {s['estimator']} | {s['budget']} | {s['mean_steps']:.1f} | {s['p99_steps']:.0f} | "
                     f"{s['mean_inner']:.1f} | {s['frame_ms']:.0f} | {s['depth_worst']:.2e} | {s['depth_median']:.2e} | "
                     f"{100 * s['mismatch']:.2f} % | {s['tunnelled']} | {s['false_hits']} |")
    text = "\n".join(lines) + "\n"
    bench_report.write("algebraic", text.rstrip("\n").split("\n"))
    print(text, end="")
    series_a, series_b = [], []
    for est in ESTIMATORS:
        pts = [s for s in summary if s["estimator"] == est]
        series_a.append(dict(label=est, x=[p["mean_steps"] for p in pts], y=[max(p["depth_median"], 1e-7) for p in pts]))
        series_b.append(dict(label=est, x=[p["frame_ms"] for p in pts], y=[max(p["mismatch"], 1e-5) for p in pts]))
    docs = os.path.join(root, "docs")
    os.makedirs(docs, exist_ok=True)
    plt = _pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(13, 4.8))
    for ax, series, title, xlabel, ylabel in (
            (axes[0], series_a, "Depth error against steps", "mean steps per pixel", "depth p99 / R (median case)"),
            (axes[1], series_b, "Hit/miss mismatch against frame time",
             f"frame time, ms ({renderer.split(' (')[0]})", "mismatch rate (mean)")):
        for s in series:
            ax.loglog(s["x"], s["y"], marker="o", label=s["label"])
        ax.set(title=title, xlabel=xlabel, ylabel=ylabel)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend()
    fig.tight_layout()
    for folder in (out, docs):  # docs/ holds the copies the README shows
        fig.savefig(os.path.join(folder, "algebraic.png"), dpi=100)
    plt.close(fig)
    _heatmaps(SceneBuilder, cases, aref, bake, (out, docs))
    print(f"sdf bench: wrote bench/algebraic.csv, .md, .png and algebraic_heatmap.png "
          f"in {time.perf_counter() - t_start:.0f} s")
    return 0


def _summarise(rows):
    out = []
    for est in ESTIMATORS:
        for budget in BUDGETS:
            sel = [r for r in rows if r["estimator"] == est and r["budget"] == budget]
            out.append(dict(
                estimator=est, budget=budget,
                mean_steps=statistics.mean(r["mean_steps"] for r in sel),
                p99_steps=max(r["p99_steps"] for r in sel),
                mean_inner=statistics.mean(r["mean_inner"] for r in sel),
                frame_ms=sum(r["frame_ms"] for r in sel),
                # views where the estimator hit nothing compare no depths (NaN)
                depth_worst=max((r["depth_p99"] for r in sel if r["depth_p99"] == r["depth_p99"]), default=float("nan")),
                depth_median=statistics.median([r["depth_p99"] for r in sel if r["depth_p99"] == r["depth_p99"]]
                                               or [float("nan")]),
                mismatch=statistics.mean(r["mismatch"] for r in sel),
                tunnelled=sum(r["tunnelled"] for r in sel),
                false_hits=sum(r["false_hits"] for r in sel),
            ))
    return out


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _heatmaps(SceneBuilder, cases, aref, bake, folders):
    """Steps per pixel on the paper's Figure 4 surface, one map per estimator
    (light blue 1 step, red 70 or more)."""
    from matplotlib.colors import LinearSegmentedColormap

    entry = next(e for e in aref.HARD_SURFACES if e["name"] == "kummer_paper")
    maps = []
    for est in ESTIMATORS:
        b = SceneBuilder(f"heatmap {est}")
        try:
            _, view = cases.setup(b, entry, "near", est)
            b.scene.render.resolution_x, b.scene.render.resolution_y = 260, 196
            b.scene.sdf.max_steps = 256
            b.scene.sdf.shadows = False
            result, _ = bake.render_scene(b.scene, samples=1)
            maps.append(result.steps)
        finally:
            b.remove()
    plt = _pyplot()
    cmap = LinearSegmentedColormap.from_list("steps", ["#bfe3ff", "#3a7bd5", "#f2c14e", "#d62828"])
    fig, axes = plt.subplots(1, len(maps), figsize=(3.2 * len(maps), 3.0))
    for ax, est, steps in zip(axes, ESTIMATORS, maps):
        image = ax.imshow(np.clip(steps, 1, 70), cmap=cmap, vmin=1, vmax=70)
        ax.set_title(est)
        ax.axis("off")
    fig.colorbar(image, ax=list(axes), shrink=0.8, label="steps per pixel")
    for folder in folders:
        fig.savefig(os.path.join(folder, "algebraic_heatmap.png"), dpi=100)
    plt.close(fig)
