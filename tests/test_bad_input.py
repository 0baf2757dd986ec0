# SPDX-License-Identifier: GPL-3.0-or-later
"""Bad input at every size: each case bakes (or stops) with a message that
names the object or setting, nothing crashes or hangs, and the rest of the
scene still draws."""
from __future__ import annotations

import math
import time

import numpy as np
import pytest


def _ball_and_floor(builder, **ball):
    builder.empty("Floor", "PRIMITIVE", location=(0, 0, -1), primitive="PLANE")
    builder.empty("Ball", "PRIMITIVE", primitive="SPHERE", **ball)
    builder.camera((0, -6, 1), (math.radians(85), 0, 0), width=48, height=36)
    builder.update()


def _bake(ext_mod, scene):
    t0 = time.perf_counter()
    res, problems = ext_mod("addon.blender.bake").render_scene(scene, samples=1)
    return res, {p.name: p.message for p in problems}, time.perf_counter() - t0


@pytest.mark.parametrize("value", [1e30, float("inf")])
def test_a_huge_object_stops_the_bake_by_name_and_the_viewport_drops_it(builder, ext_mod, value):
    _ball_and_floor(builder)
    builder.scene.objects["Ball"].scale = (value, 1.0, 1.0)
    builder.update()
    rs, bake = ext_mod("addon.blender.read_scene"), ext_mod("addon.blender.bake")
    tree = rs.read_tree(builder.scene, rs.depsgraph_for(builder.scene), for_render=False)
    assert [r.name for r in tree.roots] == ["Floor"]  # the viewport draws the rest
    (p,) = [p for p in tree.problems if p.name == "Ball"]
    assert p.fatal and "too large for the GPU's 32-bit floats" in p.message
    with pytest.raises(bake.BakeError, match="object 'Ball': a transform or size of .* is too large"):
        bake.render_scene(builder.scene, samples=1)


def test_a_zero_size_object_is_named_and_the_rest_draws(builder, ext_mod):
    _ball_and_floor(builder, radius=0.0)
    res, problems, _ = _bake(ext_mod, builder.scene)
    assert "zero size" in problems["Ball"]
    assert (res.depth < 1e9).mean() > 0.2  # the floor


def test_an_object_beyond_the_max_distance_is_named(builder, ext_mod):
    _ball_and_floor(builder)
    far = builder.empty("Far ball", "PRIMITIVE", location=(0.0, 1e6, 0.0), primitive="SPHERE")
    builder.update()
    res, problems, _ = _bake(ext_mod, builder.scene)
    assert "beyond the max distance (1e+03)" in problems["Far ball"] and "Ball" not in problems
    builder.scene.sdf.max_distance = 2e6  # now in reach: drawn, and no message
    far.scale = (1e4, 1e4, 1e4)  # a 10,000-unit ball a million units away
    builder.update()
    res, problems, _ = _bake(ext_mod, builder.scene)
    assert "Far ball" not in problems and np.isfinite(res.depth).all() and np.isfinite(res.color).all()


def test_a_max_distance_of_zero_is_clamped_and_every_root_named(builder, ext_mod):
    _ball_and_floor(builder)
    builder.scene.sdf.max_distance = 0.0
    assert builder.scene.sdf.max_distance == pytest.approx(1e-3)  # the property's minimum
    res, problems, seconds = _bake(ext_mod, builder.scene)
    assert "beyond the max distance (0.001)" in problems["Ball"]
    assert np.all(res.depth == 1e10) and seconds < 30


def test_a_step_budget_of_one_bakes_and_says_so(builder, ext_mod):
    _ball_and_floor(builder)
    builder.scene.sdf.max_steps = 1
    res, problems, seconds = _bake(ext_mod, builder.scene)
    assert "used the whole step budget (1)" in problems[builder.scene.name]
    assert seconds < 30 and np.isfinite(res.color).all()
    builder.scene.sdf.max_steps = 256  # the default budget is enough here: no message
    _, problems, _ = _bake(ext_mod, builder.scene)
    assert builder.scene.name not in problems


def test_a_blend_larger_than_its_operands_is_named(builder, ext_mod):
    builder.camera((0, -8, 0), (math.radians(90), 0, 0), width=48, height=36)
    blob = builder.empty("Blob", "OPERATION", operation="UNION", blend=5.0)
    for i in range(2):
        builder.empty(f"Bead {i}", "PRIMITIVE", location=(0.8 * i - 0.4, 0, 0), parent=blob, primitive="SPHERE",
                      radius=0.3)
    builder.update()
    res, problems, _ = _bake(ext_mod, builder.scene)
    assert "blend radius 5 is larger than its operands (the largest is 0.6 across)" in problems["Blob"]
    assert (res.depth < 1e9).any()  # it still draws: the blend is a bound, only a swollen one
    blob.sdf.blend = 0.3
    _, problems, _ = _bake(ext_mod, builder.scene)
    assert "Blob" not in problems


def test_the_step_budget_warning_starts_above_one_percent_of_pixels(builder, ext_mod):
    """The warning names the share of pixels that used the whole budget, and
    comes exactly where that share, counted in the bake's own step image,
    passes 1 %: checked over budgets that leave shares on both sides of it,
    one of them between 1 % and 2 %."""
    _ball_and_floor(builder)
    shares = {}
    for budget in (64, 152, 156, 160, 256):  # shares 11, 2.3, 1.4, 0.8 and 0 % when written
        builder.scene.sdf.max_steps = budget
        res, problems, _ = _bake(ext_mod, builder.scene)
        share = float((res.steps >= budget).mean())
        message = problems.get(builder.scene.name, "")
        assert ("used the whole step budget" in message) == (share > 0.01), (budget, share, message)
        if message:
            assert message.startswith(f"{100 * share:.0f} % of pixels used the whole step budget ({budget})")
        shares[budget] = round(share, 4)
    assert any(s <= 0.01 for s in shares.values()) and any(s > 0.01 for s in shares.values()), shares
    assert any(0.01 < s <= 0.02 for s in shares.values()), str(shares)  # a threshold of 2 % would differ there
