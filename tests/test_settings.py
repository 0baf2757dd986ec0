# SPDX-License-Identifier: GPL-3.0-or-later
"""scene.sdf's tracing settings have the effect their tooltips document:
the step budget, the hit threshold (a fraction of the pixel footprint) and
the maximum distance."""
from __future__ import annotations

import math

import numpy as np

import scenes_ref


def _render(ext_mod, scene, **settings):
    for k, v in settings.items():
        setattr(scene.sdf, k, v)
    return ext_mod("addon.blender.bake").render_scene(scene, samples=1)[0]


def _rays(scene, result):
    h, w = result.depth.shape
    _, d = scenes_ref.camera_rays(scene, w, h)
    cam = scenes_ref.matrix(scene.camera)
    return cam[:3, 3], d, -cam[:3, 2] / np.linalg.norm(cam[:3, 2])


def test_step_budget_ends_long_rays_on_a_candidate_or_a_miss(builder, ext_mod):
    """Rays along a floor need many steps; with a budget of 24 the ones that
    needed more end on their best candidate when they were closing in on the
    floor (a hit in front of the full-budget one) and are misses otherwise;
    rays that needed fewer are unchanged."""
    builder.empty("Floor", "PRIMITIVE", primitive="PLANE")
    builder.empty("Ball", "PRIMITIVE", location=(0, 4, 1), primitive="SPHERE", radius=1.0)
    builder.camera((0.0, -6.0, 1.2), (math.radians(84), 0, 0), width=96, height=72)
    full = _render(ext_mod, builder.scene, max_steps=256)
    small = _render(ext_mod, builder.scene, max_steps=24)
    refine = 2 * 6 + 1 + 32 + 10  # refinement (two evaluations where a step is refused), the grazing march and solve
    assert small.steps.max() <= 24 + refine
    quick = (full.depth < 1e9) & (full.steps <= 24)  # hit within the smaller budget, refinement included
    assert quick.sum() > 200
    np.testing.assert_array_equal(small.depth[quick], full.depth[quick])
    long = (full.depth < 1e9) & ~quick
    lost = long & (small.depth >= 1e9)
    kept = long & (small.depth < 1e9)
    print("long", long.sum(), "lost", lost.sum(), "candidates", kept.sum())
    assert lost.sum() > 50 and kept.sum() > 50, "the budget had no effect, or no candidate was kept"
    assert np.all(small.depth[kept] <= full.depth[kept] * (1 + 1e-6))  # never past the surface


def test_hit_threshold_is_a_fraction_of_the_pixel_footprint(builder, ext_mod):
    """A ray passing the sphere at a distance below threshold x footprint
    hits it; one passing farther misses it."""
    builder.empty("Ball", "PRIMITIVE", primitive="SPHERE", radius=1.0)
    builder.camera((0.0, -8.0, 0.0), (math.radians(90), 0, 0), lens=50, width=120, height=90)
    scene = builder.scene
    for threshold in (0.25, 2.0):
        res = _render(ext_mod, scene, hit_threshold=threshold)
        origin, d, forward = _rays(scene, res)
        tc = -(origin @ d.reshape(-1, 3).T).reshape(d.shape[:2])  # closest approach to the centre
        gap = np.linalg.norm(origin + d * tc[..., None], axis=-1) - 1.0  # how far the ray passes the surface
        depth = tc * (d @ forward)
        sensor = scene.camera.data.sensor_width / scene.camera.data.lens / res.depth.shape[1]
        footprint = sensor * depth  # world size of a pixel at that depth
        near, far = gap < (threshold - 0.1) * footprint, gap > (threshold + 0.1) * footprint
        hit = res.depth < 1e9
        assert np.all(hit[near]), threshold
        assert not np.any(hit[far & (gap > 0)]), threshold
        ring = (gap > 0) & (gap < threshold * footprint)  # outside the sphere, still counted as a hit
        assert (hit & ring).sum() > (10 if threshold > 1 else 0)
    wide, narrow = _render(ext_mod, scene, hit_threshold=2.0), _render(ext_mod, scene, hit_threshold=0.25)
    assert (wide.depth < 1e9).sum() > (narrow.depth < 1e9).sum()


def test_max_distance_shows_the_background_beyond(builder, ext_mod):
    """The floor is hit where the ray reaches it within max distance, and
    where the ray reaches max distance within a few hit tolerances of it (the
    candidate rule of a ray that runs out of steps: towards the horizon a
    floor then reaches max distance instead of stopping short of it in a band
    of background, as it did along the top of docs/viewport.png); beyond
    that it is the background."""
    builder.empty("Floor", "PRIMITIVE", primitive="PLANE")
    builder.camera((0.0, 0.0, 3.0), (math.radians(60), 0, 0), width=80, height=80)
    scene = builder.scene
    res = _render(ext_mod, scene, max_distance=12.0)
    origin, d, forward = _rays(scene, res)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(d[..., 2] < 0, -origin[2] / d[..., 2], np.inf)  # ray length to the floor
        # how far above the floor the ray is at max distance, in hit tolerances there
        above = (origin[2] + 12.0 * d[..., 2]) / (0.25 * 36.0 / 50.0 / 80 * 12.0 * (d @ forward))
    hit = res.depth < 1e9
    assert np.all(hit[t < 12.0])
    beyond = (t > 12.0) & np.isfinite(t)
    print("past max distance: hit", (hit & beyond).sum(), "of", beyond.sum(), "; tolerances above the floor there, "
          "hit max", above[hit & beyond].max(), "miss min", above[~hit & beyond].min())
    # measured (llvmpipe): 158 of the 774 rays past max distance hit, all
    # those within 7.43 tolerances of the floor there (the rule's 8 at the
    # ray's last sample before max distance); none before the rule
    assert np.all(hit[beyond & (above < 7.0)]) and not np.any(hit[beyond & (above > 8.5)])
    assert (beyond & (above < 7.0)).sum() > 50 and (beyond & (above > 8.5)).sum() > 100
    sky = res.color[~hit & np.isfinite(t)]
    assert np.all(sky[:, 3] == 1.0)  # the background, not a hole
    assert (_render(ext_mod, scene, max_distance=1000.0).depth < 1e9).sum() > hit.sum()


def test_the_hit_threshold_follows_planar_depth_off_the_axis(builder, ext_mod):
    """A wall facing a wide-angle camera (18 mm, 51 degrees to the corners)
    D units away, traced with plain sphere steps: along a ray at angle a to
    the axis the field is D - t cos a, so after k steps it is D (1 - cos a)^k
    at planar depth D - that. The trace stops refining at the first k where
    it is below a hundredth of the hit threshold's footprint at that planar
    depth, so its step count is known in closed form for every pixel. Were
    the footprint taken at t (the distance along the ray) rather than at
    the planar depth, off-axis rays would stop a step early."""
    from test_render_basics import _render_variant
    D, w, h, lens = 5.0, 64, 48, 18.0
    builder.empty("Wall", "PRIMITIVE", location=(0.0, 0.0, -D), primitive="PLANE")
    cam = builder.camera((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), width=w, height=h, lens=lens)
    builder.scene.sdf.step_method, builder.scene.sdf.shadows = "SPHERE", False
    builder.update()
    res = _render_variant(ext_mod, builder.scene, "constant", cull=False, samples=1, shared_start=False)
    _, dirs = scenes_ref.camera_rays(builder.scene, w, h)
    c = -dirs[..., 2] / np.linalg.norm(dirs, axis=-1)  # cos of each ray's angle to the axis (-Z)
    per_depth = cam.data.sensor_width / (lens * w)  # one pixel's footprint a unit of planar depth away
    tol = 0.01 * builder.scene.sdf.hit_threshold * per_depth
    k = np.zeros((h, w), dtype=np.int64)
    d = np.full((h, w), D)
    for _ in range(64):  # the first k with D (1 - c)^k below tol times its planar depth D - D (1 - c)^k
        going = d >= tol * (D - d)
        k += going
        d = np.where(going, d * (1.0 - c), d)
    expected = k + 1  # the trace also counts its first evaluation, at the camera
    assert c.min() < 0.65 and np.ptp(expected) >= 3  # wide enough that the count varies across the frame
    diff = res.steps.astype(np.int64) - expected
    # float32 against float64 at the boundary of a step: measured 52 of 3,072 pixels (1.7 %) one step off;
    # the footprint taken at t instead puts 412 (13 %) a step short
    assert np.abs(diff).max() <= 1 and np.count_nonzero(diff) <= 0.04 * diff.size, np.unique(diff, return_counts=True)
