# SPDX-License-Identifier: GPL-3.0-or-later
"""Frame ranges (1-250,300,310-320x2) and #-numbered output paths
(core/frames.py), against Python's own range() and string formatting."""
from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from addon.core.frames import MAX_FRAMES, FrameRangeError, frame_path, parse_frames

_item = st.tuples(st.integers(-50, 400), st.integers(0, 60), st.integers(1, 7), st.sampled_from(["single", "span", "step"]))


@settings(max_examples=200, deadline=None, derandomize=True)
@given(items=st.lists(_item, min_size=1, max_size=6), spaces=st.booleans())
def test_a_range_names_its_frames_in_order_each_once(items, spaces):
    parts, expected = [], []
    for first, length, step, form in items:
        last = first + length
        if form == "single":
            parts.append(f"{first}")
            frames = [first]
        elif form == "span":
            parts.append(f"{first}-{last}" if not spaces else f" {first} - {last} ")
            frames = list(range(first, last + 1))
        else:
            parts.append(f"{first}-{last}x{step}")
            frames = list(range(first, last + 1, step))
        expected += [f for f in frames if f not in expected]
    assert parse_frames(",".join(parts)) == expected


@pytest.mark.parametrize("text, message", [
    ("", "empty"), ("  ", "empty"), ("1-", "cannot read '1-'"), ("a-b", "cannot read 'a-b'"),
    ("1,,2", "cannot read ''"), ("5-3", "ends before it starts"), ("1-9x0", "step 0"), ("1.5", "cannot read"),
    (f"1-{MAX_FRAMES + 1}", "more than 1,000,000 frames"), ("1-10;20", "cannot read"),
])
def test_malformed_or_empty_ranges_are_refused(text, message):
    with pytest.raises(FrameRangeError, match=message):
        parse_frames(text)


@pytest.mark.parametrize("text", [f"1-{MAX_FRAMES}", f"{MAX_FRAMES + 1}-{2 * MAX_FRAMES}",
                                  f"1-{2 * MAX_FRAMES}x2", f"{MAX_FRAMES + 5},1-{MAX_FRAMES - 1}"])
def test_a_range_of_exactly_the_limit_is_accepted(text):
    assert len(parse_frames(text)) == MAX_FRAMES


def test_frames_named_before_a_span_count_towards_the_limit():
    with pytest.raises(FrameRangeError, match="more than 1,000,000 frames"):
        parse_frames(f"1-2,{MAX_FRAMES + 10}-{2 * MAX_FRAMES + 8}")  # 2 + 999,999


@given(frame=st.integers(-99999, 999999), width=st.integers(1, 8))
def test_a_run_of_hashes_is_the_zero_padded_frame(frame, width):
    got = frame_path(f"/renders/shot#{'#' * 0}/take_{'#' * width}.exr", frame)
    number = f"-{abs(frame):0{width}d}" if frame < 0 else f"{frame:0{width}d}"
    assert got == f"/renders/shot#/take_{number}.exr"  # a folder's # is left alone


def test_paths_without_hashes_get_four_digits_before_the_extension():
    assert frame_path("out/ball.exr", 7) == "out/ball0007.exr"
    assert frame_path("ball", 12) == "ball0012"
    assert frame_path("out/a_##_b_###.png", 5) == "out/a_##_b_005.png"  # the last run in the name


def test_run_to_end_reports_every_step_and_returns_the_result():
    from addon.core.steps import run_to_end

    def steps():
        for i in range(3):
            yield i + 1, 3
        return "done"
    seen = []
    assert run_to_end(steps(), lambda d, t: seen.append((d, t))) == "done" and seen == [(1, 3), (2, 3), (3, 3)]
    assert run_to_end(steps()) == "done"
