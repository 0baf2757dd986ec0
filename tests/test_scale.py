# SPDX-License-Identifier: GPL-3.0-or-later
"""Scenes at the sizes the issue names: 10,000 objects and a tree 100
levels deep bake through the evaluator the bake chooses, against exact
answers (frame times belong to ./sdf bench perf)."""
from __future__ import annotations

import math

import numpy as np

import reference as ref
import scenes_ref


def test_ten_thousand_spheres_bake_with_exact_depths(builder, ext_mod):
    """A 100 x 100 grid of spheres seen straight down through an orthographic
    camera: every pixel's depth is known in closed form (the camera height
    less the cap height over the nearest centre). Measured: no hit/miss
    difference away from the silhouettes, depth error at most 1.6e-3 units
    (pixels are 0.5 units wide)."""
    n, r, height = 100, 0.4, 10.0
    bpy = builder.bpy
    for i in range(n * n):  # the builder's empty() sets more than this needs, 10,000 times
        obj = bpy.data.objects.new(f"S{i:05d}", None)
        builder.scene.collection.objects.link(obj)
        obj.location = (i % n - 49.5, i // n - 49.5, 0.0)
        obj.sdf.kind = "PRIMITIVE"
        obj.sdf.radius = r
        builder.objects.append(obj)
    w = h = 200
    builder.camera((0.0, 0.0, height), (0.0, 0.0, 0.0), ortho_scale=float(n), width=w, height=h)
    builder.update()
    res, problems = ext_mod("addon.blender.bake").render_scene(builder.scene, samples=1)
    assert res.variant == "data" and not problems
    # pixel centres in world x, y (rows top to bottom)
    x = (np.arange(w) + 0.5) / w * n - n / 2
    y = -((np.arange(h) + 0.5) / h * n - n / 2)
    px, py = np.meshgrid(x, y)
    # distance in x, y to the nearest centre (centres at k - 49.5, k = 0..99)
    d = np.hypot(px - (np.clip(np.round(px + 49.5), 0, n - 1) - 49.5), py - (np.clip(np.round(py + 49.5), 0, n - 1) - 49.5))
    hit = d < r
    clear = (d < 0.9 * r) | (d > 1.1 * r)  # away from the silhouettes
    gpu_hit = res.depth < 1e9
    assert hit.mean() > 0.4
    assert ((gpu_hit != hit) & clear).sum() == 0
    inner = hit & (d < 0.9 * r)
    expected = height - np.sqrt(r * r - d[inner] ** 2)
    # measured: 1.6e-3, the refinement's target (a hundredth of the hit
    # tolerance of a quarter pixel, with pixels 0.5 units wide)
    assert np.abs(res.depth[inner] - expected).max() <= 2e-3


def _chain(builder, depth):
    """Each level an operation over a primitive and the next level; returns
    the float64 reference tree."""
    parent, ops = None, []
    for i in range(depth):
        op = builder.empty(f"Level {i:03d}", "OPERATION", parent=parent, operation=("UNION", "DIFFERENCE",
                           "INTERSECTION")[i % 3], blend=0.05 if i % 4 == 0 else 0.0)
        builder.empty(f"Level {i:03d} a", "PRIMITIVE", location=(0.01 * i, 0.0, 0.0), parent=op,
                      primitive=("BOX", "SPHERE", "TORUS")[i % 3], size=(1.1, 1.1, 1.1), radius=1.2, minor_radius=0.3)
        ops.append(op)
        parent = op
    core = builder.empty(f"Level {depth:03d} b core", "PRIMITIVE", parent=parent, primitive="SPHERE")
    builder.update()
    node = scenes_ref.prim(core)
    for i in reversed(range(depth)):
        leaf = scenes_ref.prim(builder.scene.objects[f"Level {i:03d} a"])
        o = ops[i].sdf
        node = ref.Op(o.operation, [leaf, node], o.blend)
    return node


def test_a_tree_100_levels_deep_bakes_and_matches_the_reference(builder, ext_mod):
    """Measured: mismatch 0, depth p99 2e-5 of the scene's size."""
    from test_accuracy import compare

    tree = _chain(builder, 100)
    builder.camera((0.0, -6.0, 2.0), (math.radians(72.0), 0.0, 0.0), width=64, height=48)
    res, _ = ext_mod("addon.blender.bake").render_scene(builder.scene, samples=1)
    m = compare(builder.scene, tree, 3.0, res)
    print({k: v for k, v in m.items() if not k.startswith("ref_")})
    assert m["hit_fraction"] > 0.1 and m["compared"] > 200
    assert m["mismatch"] <= 5e-4 and m["depth_p99"] <= 1e-4 and m["inside_px"] <= 1e-3


def test_scene_data_beyond_the_texture_limit_names_it(builder, ext_mod, monkeypatch):
    """The data evaluator's texture has DATA_WIDTH texels a row; a scene
    needing more rows than the GPU's textures hold is refused by name (here
    a limit of 1 row, as if the GPU were tiny)."""
    import gpu
    import pytest

    for i in range(300):
        builder.empty(f"S{i:03d}", "PRIMITIVE", location=(i % 20 - 10.0, i // 20 - 7.0, 0.0), radius=0.3)
    builder.camera((0.0, 0.0, 30.0), (0.0, 0.0, 0.0), width=32, height=24)
    builder.update()
    monkeypatch.setattr(gpu.capabilities, "max_texture_size_get", lambda: 1)
    bake = ext_mod("addon.blender.bake")
    with pytest.raises(bake.BakeError, match=r"needs \d+ texture rows and this GPU's textures hold 1 "
                                             r"\(GL_MAX_TEXTURE_SIZE\)"):
        bake.render_scene(builder.scene, samples=1)
