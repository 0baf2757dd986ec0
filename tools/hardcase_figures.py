# SPDX-License-Identifier: GPL-3.0-or-later
"""Measure the hard-case suite's figures (the numbers its bars are 3x of).

    .venv/bin/python tools/hardcase_figures.py [ENTRY ...]

Renders every catalogue entry of tests/algebraic_reference.py from each of
its views with the default estimator, compares with the float64 oracle and
prints, per entry, the worst view's figures as the MEASURED table of
tests/test_algebraic_suite.py and as the README's Markdown table. Also the
per-estimator figures of the two benign surfaces.
"""
from __future__ import annotations

import os
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path[:0] = [ROOT, os.path.join(ROOT, "tests")]


def main(argv: list[str]) -> int:
    import importlib

    from addon.blender import standalone

    ext = standalone.enable_from_source()
    import algebraic_cases as cases
    import algebraic_reference as aref
    import gpu
    from conftest import SceneBuilder

    bake = importlib.import_module(ext.__name__ + ".addon.blender.bake")

    def run(entry, view_name, estimator="EXACT"):
        b = SceneBuilder("figures")
        try:
            _, view = cases.setup(b, entry, view_name, estimator)
            result, _ = bake.render_scene(b.scene, samples=1)
            return cases.compare(entry, view, result)
        finally:
            b.remove()

    entries = [e for e in aref.HARD_SURFACES + aref.HIGH_DEGREE if not argv or e["name"] in argv]
    table = {}
    for e in entries:
        views = cases.views_of(e)
        ms = {v: run(e, v) for v in views}
        near = [m for v, m in ms.items() if v != "far"]
        far = ms.get("far", near[0])
        table[e["name"]] = dict(
            depth=max(m["depth_p99"] for m in near), depth_far=far["depth_p99"],
            normal=max(m["normal_p99"] for m in ms.values()),
            grazing=max(m["grazing"] for m in ms.values()), false_hits=max(m["false_hits"] for m in ms.values()),
            mismatch=max(m["mismatch"] for m in ms.values()), fragile=sum(m["fragile"] for m in ms.values()),
            tunnelled=sum(m["tunnelled"] for m in ms.values()), checked=min(m["checked"] for m in ms.values()))
        print(e["name"], table[e["name"]], flush=True)
    print(f"\n# GL renderer: {gpu.platform.renderer_get()}")
    print("MEASURED = {  # worst view: depth p99 / R (all but far), far, normal p99 (deg), grazing, false hits")
    for name, t in table.items():
        print(f"    {name!r}: ({t['depth']:.2g}, {t['depth_far']:.2g}, {t['normal']:.2g}, {t['grazing']}, "
              f"{t['false_hits']}),")
    print("}\n")
    print("| surface | depth p99 / R | far view | normal p99 | grazing px | false hits | tunnelled | fragile px |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|")
    for name, t in table.items():
        print(f"| {name} | {t['depth']:.1e} | {t['depth_far']:.1e} | {t['normal']:.2f}° | {t['grazing']} | "
              f"{t['false_hits']} | {t['tunnelled']} | {t['fragile']} |")
    if not argv:
        print("\nESTIMATORS = {  # near view: mismatch, depth p99 / R, normal p99, false hits, tunnelled")
        for est in ("EXACT", "LIPSCHITZ", "TAYLOR", "QUADRATIC", "LINEAR"):
            for name in cases.ESTIMATOR_SURFACES:
                e = next(x for x in aref.HARD_SURFACES if x["name"] == name)
                m = run(e, "near", est)
                print(f"    ({est!r}, {name!r}): ({m['mismatch']:.2g}, {m['depth_p99']:.2g}, {m['normal_p99']:.2g}, "
                      f"{m['false_hits']}, {m['tunnelled']}),", flush=True)
        print("}")
    return 0


if __name__ == "__main__":
    code = main(sys.argv[1:])
    sys.stdout.flush()
    os._exit(code)
