# SPDX-License-Identifier: GPL-3.0-or-later
"""Baked frames against the float64 oracle: a CSG scene of thirteen
primitives with every operation, hard and smooth, and a three-operand
difference, at 320x240."""
from __future__ import annotations

import numpy as np
import pytest

import reference as ref
import scenes_ref


_REFERENCE: dict = {}


def _reference(scene, tree, size, w, h):
    """The oracle's image, traced once per camera and tree in a process."""
    origins, dirs = scenes_ref.camera_rays(scene, w, h)
    key = (origins.tobytes(), dirs.tobytes(), repr(tree), scene.sdf.max_distance, size)
    if key not in _REFERENCE:
        balls = ref.ball_union(tree)
        # a union of balls has exact roots, far quicker than tracing its field
        _REFERENCE[key] = ref.trace_balls(*balls, origins.reshape(-1, 3), dirs.reshape(-1, 3),
                                          scene.sdf.max_distance) if balls is not None else \
            ref.trace(tree, origins.reshape(-1, 3), dirs.reshape(-1, 3), t_max=scene.sdf.max_distance, scale=size)
    return (origins, dirs, *_REFERENCE[key])


def compare(scene, tree, size, result):
    h, w = result.depth.shape
    origins, dirs, hit, t, point, normal = _reference(scene, tree, size, w, h)
    hit = hit.reshape(h, w)
    depth = np.where(hit, ref.planar_depth(scenes_ref.matrix(scene.camera), np.nan_to_num(point)).reshape(h, w), 1e10)
    normal = normal.reshape(h, w, 3)
    gpu_hit = result.depth < 1e9
    band = scenes_ref.silhouette_band(hit)
    edges = scenes_ref.depth_edges(depth, hit, 0.05 * size)
    mismatch = ((gpu_hit != hit) & ~band).mean()
    both = gpu_hit & hit & ~band & ~edges
    derr = np.abs(result.depth - depth)[both]
    nerr = ref.angle_deg(result.normal[both], normal[both])
    # every rendered hit, silhouettes included: how far inside the solid, and
    # how far past the oracle's first root, in pixels at that depth
    cam = scenes_ref.matrix(scene.camera)
    forward = -cam[:3, 2] / np.linalg.norm(cam[:3, 2])
    p = cam[:3, 3] + dirs * (result.depth / (dirs @ forward))[..., None]
    pixel = 2.0 * np.tan(0.5 * scene.camera.data.angle) / max(w, h) * result.depth
    inside = np.zeros((h, w))
    inside[gpu_hit] = -np.minimum(ref.scene_eval(tree, p[gpu_hit])[0], 0.0) / pixel[gpu_hit]
    past = np.where(gpu_hit & hit, (result.depth - depth) / pixel, 0.0)
    return dict(mismatch=mismatch, depth_p99=scenes_ref.p99(derr, "depth") / size,
                normal_p99=scenes_ref.p99(nerr, "normals"), normal_mean=float(np.mean(nerr)), hit_fraction=hit.mean(), compared=int(both.sum()),
                inside_px=float(inside.max()), past_px=float(past.max()), ref_depth=depth, ref_hit=hit)


@pytest.mark.parametrize("method", ["SPHERE", "RELAXED", "ACCELERATED"])
def test_csg_scene_matches_oracle(builder, ext_mod, method):
    """Every step method keeps the accuracy bars and never lands inside a
    solid or past the first root."""
    tree, size = scenes_ref.build_csg(builder)
    builder.scene.sdf.samples = 1
    builder.scene.sdf.step_method = method
    result, problems = ext_mod("addon.blender.bake").render_scene(builder.scene)
    assert problems == []
    m = compare(builder.scene, tree, size, result)
    print(method, {k: v for k, v in m.items() if not k.startswith("ref_")}, "mean steps", result.mean_steps())
    # measured (llvmpipe, LLVM 15.0.6; the bakes' tracer: pixel rays start
    # where their 4x4 block is proven clear), the same for SPHERE and RELAXED
    # (whose first relaxed step is refused on every ray here, after which it
    # is plain) and ACCELERATED in brackets: mismatch 0, depth p99 2.5e-5
    # (2.7e-5) of the scene size, normal p99 0.155 degrees (0.155), 45.7 % of
    # the pixels hit; no hit inside a solid (deepest 5.3e-5 px (4.6e-5):
    # rounding) or past the first root (at most 1.7e-4 px (2.0e-4)),
    # silhouettes included. Mean steps, block rays included, 8.1, 8.5, 7.6.
    assert 0.4 < m["hit_fraction"] < 0.5
    assert m["mismatch"] <= 5e-4
    assert m["depth_p99"] <= 7.5e-5
    assert m["normal_p99"] <= 0.55
    assert m["inside_px"] <= 1.1e-4 and m["past_px"] <= 5e-4



def test_every_normal_stencil_against_the_oracle(builder, ext_mod):
    """scene.sdf.normal_method: each stencil's normals (the shader's, at the
    default radius) against the oracle's analytic ones. The error falls with
    the stencil's order (core/normals.py): the one-sided FORWARD and
    TETRAHEDRON first, the centrally symmetric ones second or better."""
    tree, size = scenes_ref.build_csg(builder)
    scene = builder.scene
    scene.sdf.samples = 1
    bake = ext_mod("addon.blender.bake")
    p99 = {}
    for method in ext_mod("addon.core.normals").NORMAL_METHODS:
        scene.sdf.normal_method = method
        result, problems = bake.render_scene(scene)
        assert problems == []
        m = compare(scene, tree, size, result)
        assert m["compared"] > 30000
        p99[method] = m["normal_p99"]
    print({k: round(v, 4) for k, v in p99.items()})
    # measured (llvmpipe), p99 in degrees: FORWARD 0.272, TETRAHEDRON 0.155,
    # CENTRAL and OCTAHEDRON 0.0243, CUBE 0.0249, ICOSAHEDRON 0.0245,
    # DODECAHEDRON 0.0239 (the symmetric ones share one floor at this
    # radius; ./sdf bench normals sweeps it)
    assert 0.2 < p99["FORWARD"] <= 0.35
    assert 0.1 < p99["TETRAHEDRON"] <= 0.2
    for method in ("CENTRAL", "OCTAHEDRON", "CUBE", "ICOSAHEDRON", "DODECAHEDRON"):
        assert p99[method] <= 0.035, method
    assert p99["CENTRAL"] == p99["OCTAHEDRON"]  # the same six samples
    # scene.sdf.normal_epsilon scales the stencil: a first-order one's
    # error grows with it (measured mean angle 0.085 and 1.29 degrees: 15x)
    means = {}
    for eps in (0.02, 1.0):
        scene.sdf.normal_method, scene.sdf.normal_epsilon = "FORWARD", eps
        means[eps] = compare(scene, tree, size, bake.render_scene(scene)[0])["normal_mean"]
    print("FORWARD means", means)
    assert means[1.0] > 10.0 * means[0.02]


def test_meta_surface_matches_oracle(builder, ext_mod):
    """obj.sdf.operation = 'META' (two spheres, a box, a torus and a plane,
    as in the paper's Figure 2b) against the oracle tracing the reference's
    n-ary blobby sum: the same bars as the CSG scene, no hit inside the
    solid or past the first root; and the data-driven evaluator draws the
    same image."""
    tree, size = scenes_ref.build_meta(builder)
    scene = builder.scene
    scene.sdf.samples = 1
    result, problems = ext_mod("addon.blender.bake").render_scene(scene)
    assert problems == []
    assert result.variant == "constant"
    m = compare(scene, tree, size, result)
    print({k: v for k, v in m.items() if not k.startswith("ref_")}, "mean steps", result.mean_steps())
    # measured (llvmpipe): mismatch 0, depth p99 4.0e-5 of the scene size,
    # normal p99 0.046 degrees, deepest hit inside 3.3e-5 px, furthest past
    # the root 1.2e-4 px; the data evaluator the same; 49 % of the hit
    # points lie 0.05 or more outside the hard union
    assert m["compared"] > 20000
    assert m["mismatch"] <= 5e-4
    assert m["depth_p99"] <= 7.5e-5
    assert m["normal_p99"] <= 0.15
    assert m["inside_px"] <= 1.1e-4 and m["past_px"] <= 5e-4
    # the blend shows: at many hit points the hard union's surface is
    # still well away
    cam = scenes_ref.matrix(scene.camera)
    _, dirs = scenes_ref.camera_rays(scene, *result.depth.shape[::-1])
    forward = -cam[:3, 2] / np.linalg.norm(cam[:3, 2])
    hit = result.depth < 1e9
    p = cam[:3, 3] + dirs * (result.depth / (dirs @ forward))[..., None]
    union = ref.scene_eval(ref.Op("UNION", tree.children), p[hit])[0]
    print("hit points 0.05 or more outside the hard union:", (union > 0.05).mean())
    assert (union > 0.05).mean() > 0.3
    # the data-driven evaluator (large scenes) meets the same bars
    from test_render_basics import _render_variant
    data = _render_variant(ext_mod, scene, "data", samples=1)
    md = compare(scene, tree, size, data)
    assert md["mismatch"] <= 5e-4 and md["depth_p99"] <= 7.5e-5 and md["normal_p99"] <= 0.15
    assert md["inside_px"] <= 1.1e-4 and md["past_px"] <= 5e-4


def test_mandelbulb_hits_its_surface_and_rarely_passes_through(builder, ext_mod):
    """obj.sdf.kind = 'FRACTAL' (the power-8 bulb, the paper's Figure 6)
    against the float64 estimate (reference.mandelbulb_estimate): every hit
    lies on the surface (the estimate there within the hit tolerance), few
    rays pass an inside point before their hit (the 3D estimate is no proven
    bound), and few rays miss a solid that dense sampling finds."""
    bulb = builder.empty("Bulb", "FRACTAL", rotation=(1.2, 0.3, 0.0))
    location = (2.2, -2.7, 1.3)
    builder.camera(location, scenes_ref._look(location, (0, 0, 0)), lens=50, width=96, height=72)
    scene = builder.scene
    scene.sdf.samples, scene.sdf.shadows = 1, False
    result, problems = ext_mod("addon.blender.bake").render_scene(scene)
    assert problems == [] and result.variant == "constant"
    cam = scenes_ref.matrix(scene.camera)
    _, dirs = scenes_ref.camera_rays(scene, 96, 72)
    forward = -cam[:3, 2] / np.linalg.norm(cam[:3, 2])
    eye = cam[:3, 3]
    hit = result.depth < 1e9
    t_hit = np.where(hit, result.depth / (dirs @ forward), 0.0)
    inv = np.linalg.inv(scenes_ref.matrix(bulb))

    def local(p):
        return p @ inv[:3, :3].T + inv[:3, 3]

    footprint = 2.0 * np.tan(0.5 * scene.camera.data.angle) / 96 * result.depth
    at_hit = ref.mandelbulb_estimate(local(eye + dirs[hit] * t_hit[hit, None]))
    tol = scene.sdf.hit_threshold * footprint[hit]
    ratio = np.abs(at_hit) / tol
    print("estimate at the hit / tolerance: p50 p99 max", np.percentile(ratio, [50, 99, 100]))
    # measured (llvmpipe): p50 0.062, p99 1.40, max 5.3 (float32 orbits part
    # from float64 ones within a few iterations of z^8: the estimate itself is
    # that ill-conditioned near the set). The p50 was 0.028 while refinement
    # stopped 0.01 tolerances short of the float32 surface; the bracketed
    # solve lands on its crossing, where the float64 estimate is that noise
    assert np.percentile(ratio, 50) <= 0.075 and np.percentile(ratio, 99) <= 2.0 and ratio.max() <= 8.0
    # rays that met an inside point before their hit, or missed one
    ts = np.linspace(0.0, 1.0, 201)[1:]
    d_eye = np.linalg.norm(eye)
    span = np.where(hit, t_hit - 2.0 * np.where(hit, scene.sdf.hit_threshold * footprint, 0.0), d_eye + 2.0)
    near = np.maximum(d_eye - 2.0, 0.0)
    pts = eye + dirs[..., None, :] * (near + (span - near)[..., None] * ts)[..., None]
    inside = (ref.mandelbulb_estimate(local(pts.reshape(-1, 3))) <= 0.0).reshape(72, 96, -1).any(axis=-1)
    passed, missed = (inside & hit).mean(), (inside & ~hit).mean()
    print("hit fraction", hit.mean(), "passed an inside point", passed, "missed a solid", missed)
    # measured (llvmpipe): hit fraction 0.66; 0.19 % of the rays (13 of
    # 6,912) passed an inside point before their hit, none missed one
    assert 0.6 < hit.mean() < 0.72
    assert passed <= 0.003 and missed <= 0.001
