# SPDX-License-Identifier: GPL-3.0-or-later
"""Camera-relative values (core/rebase.py): what a shader computes from the
re-based slots at p - o equals what it computed from the world slots at p,
and the origin chosen for a view is the point of its axis nearest the
scene's content."""
from __future__ import annotations

import numpy as np
from hypothesis import example, given, settings
from hypothesis import strategies as st

from addon.core import ir
from addon.core.rebase import Rebasable, content_bound, content_centre, focus_on_content, focus_point, translation

coord = st.floats(-1e4, 1e4, allow_nan=False)
vec3 = st.tuples(coord, coord, coord).map(np.array)
unit = st.floats(-1.0, 1.0, allow_nan=False)


@settings(max_examples=60, deadline=None)
@given(rows=st.lists(st.tuples(unit, unit, unit, coord), min_size=1, max_size=4),
       centre=vec3, origin=vec3, offset=st.tuples(unit, unit, unit).map(np.array))
@example(rows=[(0.0, -0.5, -0.5134558516771083, 0.0)], centre=np.array([0.0, -27.0, 26.0]),
         origin=np.zeros(3), offset=np.zeros(3))  # found by CI: float32 rounding of r at |p| = 37
def test_rebased_slots_give_the_world_values_at_the_offset_point(rows, centre, origin, offset):
    """A row (r, t) maps a world p to r . p + t; a point slot c gives p - c.
    Re-based on o, the shader sees p' = p - o: r . p' + t' and p' - c' must
    be the world values (up to float32), and the other slots are untouched."""
    rows = np.array(rows, dtype=np.float64)
    plain = np.array([[0.25, -3.0, 7.5, 2.0]])
    values = np.vstack([rows, [[*centre, 0.5]], plain])
    slots = Rebasable(values, rows=np.arange(len(rows)), points=[len(rows)])
    p = centre + offset  # a point near the content, where the shader evaluates
    got = slots.at(origin).astype(np.float64)
    world = rows[:, :3] @ p + rows[:, 3]
    # float32 rounds r and t' = t + r . o, each to 6e-8 of its size: the
    # value errs by up to 6e-8 of |r| |p'| + |r| |o| + |t| (5.9e-8 the worst
    # of 200,000 random rows; the first term was once missing, and a row
    # with |r| |p'| = 27 failed CI)
    scale = 1.0 + np.abs(rows[:, :3]) @ (np.abs(origin) + np.abs(p - origin)) + np.abs(rows[:, 3])
    np.testing.assert_allclose(got[:len(rows), :3] @ (p - origin) + got[:len(rows), 3], world,
                               atol=float(np.max(scale)) * 1.2e-7 + 1e-9)
    np.testing.assert_allclose((p - origin) - got[len(rows), :3], p - centre,
                               atol=float(np.max(np.abs(centre - origin))) * 2e-7 + 1e-9)
    assert got[len(rows), 3] == np.float32(0.5)
    np.testing.assert_array_equal(got[-1], plain[0].astype(np.float32))
    assert slots.at(origin).dtype == np.float32
    np.testing.assert_array_equal(slots.values, values)  # at() leaves its float64 slots as they were


def test_the_world_origin_changes_nothing_and_overflow_stays_quiet():
    values = np.array([[1.0, 0.0, 0.0, 5.0], [3.0, 4.0, 5.0, 1.0]])
    slots = Rebasable(values, rows=[0], points=[1])
    np.testing.assert_array_equal(slots.at(), values.astype(np.float32))
    huge = Rebasable([[1e300, 0.0, 0.0, 0.0]], rows=[0])
    with np.errstate(all="raise"):  # an overflow to inf in the cast raises nothing
        assert np.isinf(huge.at((1.0, 0.0, 0.0))[0, 3])


@given(vec3, vec3)
def test_translation_adds_its_offset(offset, p):
    np.testing.assert_allclose((translation(offset) @ np.append(p, 1.0))[:3], p + offset, rtol=1e-12, atol=1e-9)


def _camera(eye, yaw, pitch, scale):
    """A camera-to-world matrix looking down its -Z, turned and scaled."""
    cy, sy, cp, sp = np.cos(yaw), np.sin(yaw), np.cos(pitch), np.sin(pitch)
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    rx = np.array([[1, 0, 0], [0, cp, -sp], [0, sp, cp]])
    m = np.eye(4)
    m[:3, :3] = rz @ rx * scale
    m[:3, 3] = eye
    return m


@settings(max_examples=80, deadline=None)
@given(eye=vec3, centre=vec3, yaw=st.floats(-3.1, 3.1), pitch=st.floats(0.1, 3.0), scale=st.floats(0.2, 5.0))
def test_the_focus_is_the_axis_point_nearest_the_content(eye, centre, yaw, pitch, scale):
    """On the camera's axis, never behind it, and nearest the centre: the
    distance to it from any other point of the forward ray is no smaller
    (checked on a dense set of the ray's points)."""
    c2w = _camera(eye, yaw, pitch, scale)
    forward = -c2w[:3, 2] / np.linalg.norm(c2w[:3, 2])
    f = focus_point(c2w, centre)
    along = float(np.dot(f - eye, forward))
    assert along >= -1e-9
    np.testing.assert_allclose(f, eye + along * forward, atol=1e-6 * (1 + np.abs(eye).max() + along))
    reach = np.linalg.norm(centre - eye) * 2 + 1.0
    ts = np.linspace(0.0, reach, 4001)
    nearest = np.min(np.linalg.norm(eye + ts[:, None] * forward - centre, axis=1))
    assert np.linalg.norm(f - centre) <= nearest + 1e-6 * (1 + reach)
    np.testing.assert_array_equal(focus_point(c2w, None), eye)


def test_content_behind_the_camera_focuses_on_the_camera():
    c2w = _camera(np.array([0.0, 0.0, 0.0]), 0.0, np.pi / 2, 1.0)  # looking along +Y
    np.testing.assert_allclose(focus_point(c2w, np.array([0.0, -5.0, 1.0])), [0.0, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(focus_point(c2w, np.array([3.0, 5.0, 1.0])), [0.0, 5.0, 0.0], atol=1e-12)


def test_the_content_centre_lies_among_the_bounded_roots():
    """One ball: its centre. Two equal balls: midway (by symmetry). Unequal
    ones: on the segment between them. An unbounded plane adds nothing, and
    with nothing bounded there is no centre."""
    ball = lambda x, r: ir.Primitive(f"b{x}", "SPHERE", translation((x, 1.0, -2.0)), radius=r)  # noqa: E731
    plane = ir.Primitive("floor", "PLANE", np.eye(4))
    np.testing.assert_allclose(content_centre([ball(7.0, 2.0), plane]), [7.0, 1.0, -2.0], atol=1e-12)
    np.testing.assert_allclose(content_centre([ball(10.0, 1.0), ball(-2.0, 1.0)]), [4.0, 1.0, -2.0], atol=1e-12)
    c = content_centre([ball(10.0, 1.0), ball(-2.0, 3.0), plane])
    assert -2.0 <= c[0] <= 10.0
    np.testing.assert_allclose(c[1:], [1.0, -2.0], atol=1e-12)
    assert content_centre([plane]) is None and content_centre([]) is None


@settings(max_examples=80, deadline=None)
@given(eye=vec3, centre=vec3, yaw=st.floats(-3.1, 3.1), pitch=st.floats(0.1, 3.0),
       radius=st.floats(1e-3, 1e4), scale=st.floats(0.2, 5.0))
def test_with_a_radius_the_focus_snaps_to_a_grid_of_an_eighth_of_it(eye, centre, yaw, pitch, radius, scale):
    """Within half a cell's diagonal of the axis point, on a grid of a power
    of two between a sixteenth and an eighth of the radius."""
    c2w = _camera(eye, yaw, pitch, scale)
    exact, snapped = focus_point(c2w, centre), focus_point(c2w, centre, radius)
    cell = 2.0 ** np.floor(np.log2(radius / 8.0))
    assert radius / 16.0 < cell <= radius / 8.0
    np.testing.assert_allclose(snapped / cell, np.round(snapped / cell), atol=1e-9)
    assert np.linalg.norm(snapped - exact) <= 0.5 * np.sqrt(3.0) * cell * (1 + 1e-9) + 1e-9 * np.abs(exact).max()


@settings(max_examples=40, deadline=None)
@given(yaw=st.floats(-3.1, 3.1), pitch=st.floats(0.1, 3.0), distance=st.floats(1.0, 1e3),
       aim=st.tuples(unit, unit, unit).map(np.array))
def test_views_aimed_at_content_round_the_origin_share_one_origin(yaw, pitch, distance, aim):
    """Cameras anywhere, aimed within a millionth of the radius of the
    centre of content at the world origin: all re-base on the world origin
    itself, so a bake's folded program is the same for each (it was not:
    the views of one surface compiled one program each)."""
    ball = ir.Primitive("b", "SPHERE", np.eye(4), radius=2.0)
    radius = content_bound([ball])[1]
    c2w = _camera(np.zeros(3), yaw, pitch, 1.0)
    c2w[:3, 3] = c2w[:3, 2] * distance + aim * 1e-6 * radius  # looking down -Z at the centre, a little off
    np.testing.assert_array_equal(focus_on_content(c2w, [ball]), np.zeros(3))


def test_with_nothing_bounded_a_bake_focuses_on_the_camera():
    c2w = _camera(np.array([3.0, -4.0, 5.0]), 0.3, 1.0, 1.0)
    plane = ir.Primitive("floor", "PLANE", np.eye(4))
    np.testing.assert_array_equal(focus_on_content(c2w, [plane]), [3.0, -4.0, 5.0])
    c, r = content_bound([ir.Primitive("b", "SPHERE", translation((7.0, 1.0, -2.0)), radius=2.0), plane])
    np.testing.assert_allclose(c, [7.0, 1.0, -2.0], atol=1e-12)
    assert r >= 2.0

