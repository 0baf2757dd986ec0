# SPDX-License-Identifier: GPL-3.0-or-later
"""The hard-case suite: every catalogue surface from near, far and along the
coordinate planes, rendered with the default estimator, against the oracle;
and every estimator on two benign surfaces.

Zero tunnelled pixels everywhere (a rendered hit more than 1e-3 R behind the
first root, or a missed root, silhouette band included). Every other bar is
3x the figure measured on llvmpipe (LLVM 15.0.6, 256 bits) with
``.venv/bin/python tools/hardcase_figures.py``; the README lists the same
figures.
"""
from __future__ import annotations

import pytest

import algebraic_cases as cases
import algebraic_reference as aref

# worst view: depth p99 / R (all views but far), far view, normal p99
# (degrees), grazing pixels, false hits
MEASURED = {
    'kummer_paper': (3.5e-05, 7.5e-05, 0.43, 31, 0),
    'heart': (2.8e-05, 8.4e-05, 0.73, 2, 0),
    'barth_sextic': (3.2e-05, 0.00011, 0.79, 3, 0),
    'cayley_cubic': (3.9e-05, 9.4e-05, 0.29, 0, 0),
    'double_cone': (3.1e-05, 0.00012, 0.04, 0, 0),
    'whitney_umbrella': (3.1e-05, 9.6e-05, 0.24, 3, 0),
    'pluecker_conoid': (4.5e-05, 0.0002, 0.25, 30, 0),
    'needle': (4.7e-05, 0.0002, 22.0, 0, 0),
    'saddle': (4.2e-05, 0.00012, 0.028, 0, 0),
    'shallow_sheet': (4.3e-05, 0.00013, 0.028, 0, 0),
    'near_spheres': (3.2e-05, 0.00013, 0.28, 1, 0),
    'torus': (4.2e-05, 0.00013, 0.18, 0, 0),
    'shell12': (1.6e-05, 0.00011, 0.96, 6, 0),
    # one ray passing 1-2 pixels from a tube, which float32 cannot tell from a touch
    'torus_chain12': (2.3e-05, 0.00011, 0.74, 0, 1),
    'chmutov_octic': (2.4e-05, 0.00019, 1.0, 8, 0),
    'barth_decic': (3e-05, 0.00025, 2.8, 13, 0),
    'chmutov_dodecic': (1.9e-05, 0.00016, 2.4, 15, 0),
    'shell12_plane13': (1.7e-05, 9.8e-05, 0.89, 5, 0),
    'shell14': (1.5e-05, 9.9e-05, 0.87, 0, 0),
    'shell14_plane15': (1.9e-05, 9.8e-05, 0.83, 2, 0),
    'shell16': (1.7e-05, 0.00011, 1.3, 4, 0),
}

# near view: mismatch, depth p99 / R, normal p99 (degrees), false hits, tunnelled
ESTIMATORS = {
    ('EXACT', 'torus'): (0, 4.2e-05, 0.15, 0, 0),
    ('EXACT', 'kummer_paper'): (0, 3.5e-05, 0.39, 0, 0),
    ('LIPSCHITZ', 'torus'): (0.14, 0.97, 89, 488, 0),
    ('LIPSCHITZ', 'kummer_paper'): (0.24, 9.8e-05, 0.39, 817, 0),
    ('TAYLOR', 'torus'): (0.012, 0.00012, 0.15, 57, 0),
    ('TAYLOR', 'kummer_paper'): (0.026, 0.0001, 0.39, 95, 0),
    ('QUADRATIC', 'torus'): (0.016, 0.00017, 0.15, 61, 0),
    ('QUADRATIC', 'kummer_paper'): (0.029, 0.00013, 0.38, 103, 0),
    ('LINEAR', 'torus'): (0.018, 0.11, 18, 71, 21),
    ('LINEAR', 'kummer_paper'): (0.021, 0.00015, 0.38, 71, 0),
}

ENTRIES = {e["name"]: e for e in aref.HARD_SURFACES + aref.HIGH_DEGREE}
CASES = [(name, v) for name, e in ENTRIES.items() for v in cases.views_of(e)]


def _render(builder, ext_mod, entry, view_name, estimator="EXACT"):
    _, view = cases.setup(builder, entry, view_name, estimator)
    result, problems = ext_mod("addon.blender.bake").render_scene(builder.scene, samples=1)
    assert problems == []
    m = cases.compare(entry, view, result)
    print(entry["name"], view_name, estimator, m)
    return m


@pytest.mark.parametrize("name,view_name", CASES)
def test_default_estimator_meets_the_bars(builder, ext_mod, name, view_name):
    entry = ENTRIES[name]
    depth, depth_far, normal, grazing, false_hits = MEASURED[name]
    m = _render(builder, ext_mod, entry, view_name)
    assert m["tunnelled"] == 0, m
    assert m["false_hits"] <= false_hits, m
    assert m["mismatch"] <= 0.002, m  # measured: at most 0.063 % (whitney_umbrella far)
    assert m["depth_p99"] <= 3 * (depth_far if view_name == "far" else depth), m
    assert m["grazing"] <= 3 * grazing + 3, m
    if not entry["thin"]:  # the normal of a feature thinner than a pixel is not defined at pixel scale
        assert m["normal_p99"] <= 3 * normal, m
    assert m["checked"] > 0 and (not entry["thin"] or m["band_hits"] > 0), m


def test_gap_between_near_spheres_is_resolved(builder, ext_mod):
    """In the close-up view the 0.02 gap between the spheres is several
    pixels of background: fused spheres fail the mismatch bar there."""
    entry = ENTRIES["near_spheres"]
    _, view = cases.setup(builder, entry, "gap")
    hit = cases.oracle(entry, view)[0]
    gap_columns = (~hit).all(axis=0).sum()  # background from the top row to the bottom
    assert gap_columns >= 3, gap_columns  # measured: 5 columns of 63
    m = _render(builder, ext_mod, entry, "gap")
    assert m["mismatch"] == 0.0 and m["tunnelled"] == 0, m


@pytest.mark.parametrize("estimator,surface", list(ESTIMATORS))
def test_every_estimator_meets_its_figures(builder, ext_mod, estimator, surface):
    """Each estimator on benign surfaces, against its own measured figures:
    the safe ones never tunnel; the point estimators' overshoot stays where
    it was measured, so a step ten times too long fails."""
    mismatch, depth, normal, false_hits, tunnelled = ESTIMATORS[(estimator, surface)]
    m = _render(builder, ext_mod, ENTRIES[surface], "near", estimator)
    assert m["tunnelled"] <= 3 * tunnelled, m
    assert m["false_hits"] <= 3 * false_hits, m
    assert m["mismatch"] <= 3 * mismatch + 1e-3, m
    assert m["depth_p99"] <= 3 * depth, m
    assert m["normal_p99"] <= 3 * normal, m
    if estimator in ("EXACT", "LIPSCHITZ"):
        assert m["tunnelled"] == 0, m
