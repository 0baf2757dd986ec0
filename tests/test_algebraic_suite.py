# SPDX-License-Identifier: GPL-3.0-or-later
"""The hard-case suite: every catalogue surface from near, far and along the
coordinate planes, rendered with the default estimator, against the oracle.

Bars (issue 4): zero tunnelled pixels; hit/miss mismatch <= 0.5 % outside a
one-pixel silhouette band; depth p99 <= 1e-3 of the bound radius; normal p99
<= 2 degrees away from singular points and lines."""
from __future__ import annotations

import pytest

import algebraic_cases as cases
import algebraic_reference as aref

CASES = [(e["name"], v) for e in aref.HARD_SURFACES for v in cases.VIEW_NAMES]


@pytest.mark.parametrize("name,view_name", CASES)
def test_default_estimator_meets_the_bars(builder, ext_mod, name, view_name):
    entry = next(e for e in aref.HARD_SURFACES if e["name"] == name)
    _, view = cases.setup(builder, entry, view_name)
    result, problems = ext_mod("addon.blender.bake").render_scene(builder.scene, samples=1)
    assert problems == []
    m = cases.compare(entry, view, result)
    assert m["tunnelled"] == 0, m
    # degree 12: float32 cannot tell a ray passing 1-2 pixels from a tube of
    # the three-torus chain from a touch (measured: one such pixel in two views)
    assert m["false_hits"] <= (1 if aref.degree(aref.entry_terms(entry)) >= 12 else 0), m
    assert m["mismatch"] <= 0.005, m
    assert m["depth_p99"] <= 1e-3, m
    assert m["normal_p99"] <= 2.0, m


@pytest.mark.parametrize("estimator", ["EXACT", "LIPSCHITZ", "TAYLOR", "QUADRATIC", "LINEAR"])
def test_every_estimator_renders_figure4(builder, ext_mod, estimator):
    """All estimators compile and draw the paper's surface; the safe ones
    (EXACT, LIPSCHITZ) never step past the first root."""
    entry = next(e for e in aref.HARD_SURFACES if e["name"] == "kummer_paper")
    _, view = cases.setup(builder, entry, "near", estimator)
    result, problems = ext_mod("addon.blender.bake").render_scene(builder.scene, samples=1)
    m = cases.compare(entry, view, result)
    assert problems == [] and (result.depth < 1e9).any(), m
    if estimator in ("EXACT", "LIPSCHITZ"):
        assert m["tunnelled"] == 0, m
