# SPDX-License-Identifier: GPL-3.0-or-later
"""Depth where rays graze surfaces: the Z pass of a floor seen towards the
horizon, a large ball's limb and thin posts standing on the floor, against
exact ray-plane, ray-sphere and ray-box depths, at grazing angles down to 1
degree, with every step method."""
from __future__ import annotations

import math

import numpy as np
import pytest

import scenes_ref

HEIGHT = 0.5  # the camera over the floor: the floor 28.6 units away is seen at 1 degree
BALL = (np.array([6.0, 22.0, 9.0]), 9.0)  # a ball resting on the floor, its limb seen at grazing angles
POSTS = [((x, y, 0.5), (0.12, 0.12, 0.5)) for x, y in ((-1.0, 12.0), (0.4, 18.0), (-2.5, 25.0))]  # half extents


def _scene(builder, method):
    builder.empty("Floor", "PRIMITIVE", primitive="PLANE", specular=0.0)
    centre, radius = BALL
    builder.empty("Ball", "PRIMITIVE", location=tuple(centre), primitive="SPHERE", radius=radius)
    for i, (c, half) in enumerate(POSTS):
        builder.empty(f"Post {i}", "PRIMITIVE", location=c, primitive="BOX", size=half)
    eye = (0.0, 0.0, HEIGHT)
    builder.camera(eye, scenes_ref.look_at(eye, (0.0, 10.0, 0.2)), lens=30, width=320, height=160)
    s = builder.scene.sdf
    s.step_method, s.shadows, s.samples = method, False, 1
    builder.update()


def _exact(builder, h, w):
    """Planar depth of the first surface each pixel-centre ray meets (1e10:
    none), the grazing angle there (degrees) and which surface it is."""
    _, d = scenes_ref.camera_rays(builder.scene, w, h)
    cam = scenes_ref.matrix(builder.scene.camera)
    o = cam[:3, 3]
    forward = -cam[:3, 2] / np.linalg.norm(cam[:3, 2])
    best = np.full((h, w), np.inf)
    angle = np.zeros((h, w))
    what = np.zeros((h, w), int)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(d[..., 2] < 0, -o[2] / d[..., 2], np.inf)  # the floor z = 0
    take = t < best
    best, angle, what = np.where(take, t, best), np.where(take, np.degrees(np.arcsin(-d[..., 2])), angle), \
        np.where(take, 1, what)
    centre, radius = BALL
    oc = o - centre
    b = d @ oc
    disc = b * b - (oc @ oc - radius * radius)
    t = np.where(disc >= 0, -b - np.sqrt(np.maximum(disc, 0)), np.inf)
    n = (o + d * t[..., None] - centre) / radius
    take = t < best
    best = np.where(take, t, best)
    angle = np.where(take, np.degrees(np.arcsin(np.clip(-np.sum(n * d, -1), -1, 1))), angle)
    what = np.where(take, 2, what)
    for c, half in POSTS:  # slabs
        lo = (np.array(c) - half - o) / d
        hi = (np.array(c) + half - o) / d
        near, far = np.minimum(lo, hi).max(-1), np.maximum(lo, hi).min(-1)
        t = np.where((near <= far) & (near > 0), near, np.inf)
        take = t < best
        best, what = np.where(take, t, best), np.where(take, 3, what)
        angle = np.where(take, 90.0, angle)
    depth = np.where(np.isfinite(best), best * (d @ forward), 1e10)
    # how close each ray passes to the surfaces it does not hit, before its
    # hit: within the hit threshold (a fraction of the pixel's footprint)
    # the renderer rightly stops at that silhouette instead
    reach = np.where(np.isfinite(best), best, 1e3)
    s = np.clip(-(d @ oc), 0.0, reach)  # the ball's closest approach
    gap = np.where(what != 2, np.linalg.norm(oc + d * s[..., None], axis=-1) - radius, np.inf)
    for i, (c, half) in enumerate(POSTS):
        q = np.array(c[:2]) - o[:2]
        flat = d[..., :2] / np.linalg.norm(d[..., :2], axis=-1, keepdims=True)
        along = np.clip(flat @ q, 0.0, reach * np.linalg.norm(d[..., :2], axis=-1))
        side = np.linalg.norm(q - flat * along[..., None], axis=-1) - half[0]
        gap = np.minimum(gap, np.where(what != 3, side, np.inf))
    return depth, angle, what, gap


@pytest.mark.parametrize("method", ["SPHERE", "RELAXED", "ACCELERATED"])
def test_grazing_depth_is_exact_to_a_thousandth(builder, ext_mod, method):
    """Within 30 units the Z pass is within 1e-3 of the exact depth, relative,
    on the floor and the ball at grazing angles of 1 degree and more, and no
    pixel lands past the first surface (the posts: the thin features a
    refinement could step over); the step budget is not what ends it.
    Measured (llvmpipe, 320 x 160), p99 and worst relative error, SPHERE
    (ACCELERATED): floor 6.7e-7 and 1.1e-6 at 5-10 units, 5.6e-7 and 1.1e-6
    at 10-20, 9.9e-7 and 1.5e-6 (1.4e-6) at 20-30; ball 1.4e-5 (1.8e-5)
    and 1.7e-5 (2.3e-5) at 10-20. Before (a hundredth of the hit threshold,
    then at most four thresholds of extrapolation), the floor's p99:
    SPHERE 1.0 % at 5-10, 2.4 % at 10-20, 3.6 % at 20-30; RELAXED 0.79,
    2.2, 3.5 %; ACCELERATED 0.72, 2.1, 3.2 %."""
    _scene(builder, method)
    result, _ = ext_mod("addon.blender.bake").render_scene(builder.scene)
    h, w = result.depth.shape
    exact, angle, what, gap = _exact(builder, h, w)
    hit = result.depth < 1e9
    # left out: pixels next to another surface (whose depth a neighbour ray
    # may take within the hit threshold)
    pad = np.pad(what, 1, mode="edge")
    band = np.zeros(what.shape, bool)
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            band |= pad[1 + dy:1 + dy + h, 1 + dx:1 + dx + w] != what
    pixel = 2.0 * math.tan(0.5 * builder.scene.camera.data.angle) / w * np.minimum(exact, 1e3)
    band |= gap < 2.0 * builder.scene.sdf.hit_threshold * pixel
    rel = np.abs(result.depth - exact) / exact
    report = {}
    for lo, hi in ((5, 10), (10, 20), (20, 30)):
        for kind, name in ((1, "floor"), (2, "ball")):
            sel = hit & ~band & (what == kind) & (exact >= lo) & (exact < hi) & (angle >= 1.0)
            if sel.sum():
                report[f"{name} {lo}-{hi}"] = (int(sel.sum()), float(np.percentile(rel[sel], 99)), float(rel[sel].max()))
    print(method, report, "steps max", result.steps.max())
    assert report["floor 20-30"][0] > 500 and report["ball 20-30"][0] > 100
    for key, (_, p99, worst) in report.items():
        assert worst <= 1e-3, (key, report)
    # never past the first surface: the posts hide the floor and ball behind them
    near = hit & (exact < 30.0) & ~band
    assert np.all(result.depth[near] <= exact[near] * (1.0 + 1e-4)), method
    posts = hit & ~band & (what == 3)
    assert posts.sum() > 20
    assert np.all(np.abs(result.depth[posts] - exact[posts]) <= 1e-3 * exact[posts])
    # the budget (256) was not spent: every grazing ray found its surface and refined it
    assert (result.steps[near] < builder.scene.sdf.max_steps).all()
