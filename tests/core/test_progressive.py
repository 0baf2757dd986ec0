# SPDX-License-Identifier: GPL-3.0-or-later
"""The progressive schedule and the viewport's target sizes (pure logic)."""
from __future__ import annotations

import math

from hypothesis import given, settings
from hypothesis import strategies as st

from addon.core import progressive as pg


def _run(schedule: pg.Schedule) -> list[pg.Pass]:
    passes = []
    while (p := schedule.next_pass()) is not None:
        passes.append(p)
        schedule.complete(p, 0.01)
        assert len(passes) < 1000
    return passes


@settings(max_examples=60, deadline=None, derandomize=True)
@given(target=st.integers(1, 64))
def test_preview_then_centre_then_mirrored_pairs(target):
    s = pg.Schedule()
    s.update("a", target)
    passes = _run(s)
    assert passes[0] == pg.Pass(pg.PREVIEW)
    assert passes[1] == pg.Pass(pg.SAMPLE, 0, 1)  # the pixel-centre ray alone
    samples = passes[1:]
    assert [p.index for p in samples] == [sum(q.count for q in samples[:i]) for i in range(len(samples))]
    assert all(p.count == 2 for p in samples[1:-1])  # mirrored pairs
    assert sum(p.count for p in samples) == target and s.samples_done == target
    assert s.converged and not s.showing_preview
    assert len(samples) == 1 + math.ceil((target - 1) / 2)


def test_a_new_key_starts_over_and_a_higher_target_continues():
    s = pg.Schedule()
    assert s.update("a", 5) and s.resets == 1
    _run(s)
    assert not s.update("a", 5) and s.converged
    assert not s.update("a", 9)  # raising the target keeps the samples done
    assert s.samples_done == 5 and s.next_pass() == pg.Pass(pg.SAMPLE, 5, 2)
    assert s.update("b", 9) and s.resets == 2
    assert s.samples_done == 0 and not s.preview_done and s.showing_preview
    assert s.next_pass() == pg.Pass(pg.PREVIEW)
    assert s.update("c", 0) and s.target_samples == 1  # at least one sample


def test_a_new_schedule_starts_with_the_preview():
    s = pg.Schedule(16)
    assert s.target_samples == 16 and s.key is None and s.resets == 0
    assert s.next_pass() == pg.Pass(pg.PREVIEW) and not s.converged and s.showing_preview
    assert s.samples_done == 0 and s.last_pass_seconds == 0.0 and not s.preview_done
    assert pg.Schedule(0).target_samples == 1
    assert s.update(None, 16) is False  # the same (empty) key: nothing to start over


def test_finish_marks_the_work_done():
    s = pg.Schedule()
    s.update("nothing", 4)
    s.finish()
    assert s.converged and s.next_pass() is None and s.samples_done == 4


def test_complete_records_the_time():
    s = pg.Schedule()
    s.update("a", 2)
    s.complete(s.next_pass(), 0.25)
    assert s.last_pass_seconds == 0.25 and s.preview_done and s.samples_done == 0


@settings(max_examples=80, deadline=None, derandomize=True)
@given(w=st.integers(1, 9000), h=st.integers(1, 6000), divisor=st.integers(1, 16),
       cap=st.sampled_from([640 * 360, 3840 * 2160]))
def test_scaled_size_keeps_aspect_and_caps_pixels(w, h, divisor, cap):
    sw, sh = pg.scaled_size(w, h, cap, divisor)
    assert sw >= 1 and sh >= 1
    assert sw * sh <= cap * 1.01 + sw + sh  # rounding of each side
    assert sw <= max(1, round(w / divisor)) + 1 and sh <= max(1, round(h / divisor)) + 1
    if sw > 4 and sh > 4:
        assert abs(sw / sh - w / h) <= 0.5 * (w / h) * (1 / sw + 1 / sh) + 1e-9 + (w / h) * 2 / min(sw, sh)


def test_scaled_size_examples():
    assert pg.scaled_size(1920, 1080, 640 * 360, 4) == (480, 270)
    assert pg.scaled_size(7680, 4320, 3840 * 2160) == (3840, 2160)
    assert pg.scaled_size(7680, 4320, 640 * 360, 4) == (640, 360)
    assert pg.scaled_size(0, 0, 100) == (1, 1)
    assert pg.scaled_size(300, 200, 10**9) == (300, 200)


def test_fingerprint_is_stable_and_separates_parts():
    a = pg.fingerprint(["ab", b"c"])
    assert a == pg.fingerprint(["ab", b"c"]) and len(a) == 40
    assert a != pg.fingerprint(["a", "bc"])  # parts are delimited
    assert a != pg.fingerprint(["ab", b"d"])
