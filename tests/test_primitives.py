# SPDX-License-Identifier: GPL-3.0-or-later
"""Each primitive's generated GLSL distance against the float64 closed forms
of reference.py (themselves held to the distance to the shapes' parametric
surfaces by test_references.py), evaluated on the GPU at random points and
random placements."""
from __future__ import annotations

import zlib

import numpy as np
import pytest

import reference as ref
from addon.core import codegen, ir

SHAPES = {
    "SPHERE": dict(radius=0.8),
    "BOX": dict(size=(0.9, 0.5, 0.3), rounding=0.0),
    "ROUNDED_BOX": dict(size=(0.9, 0.5, 0.4), rounding=0.15),
    "TORUS": dict(radius=0.8, minor_radius=0.25),
    "CYLINDER": dict(radius=0.6, height=1.4),
    "CAPSULE": dict(radius=0.35, height=1.8),
    "PLANE": dict(),
}


def _rotation(rng) -> np.ndarray:
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q *= np.sign(np.diag(r))
    if np.linalg.det(q) < 0:
        q[:, 0] *= -1
    return q


def _placement(rng, scale) -> np.ndarray:
    m = np.eye(4)
    m[:3, :3] = _rotation(rng) @ np.diag(scale)
    m[:3, 3] = rng.uniform(-2, 2, size=3)
    return m


def _prim(name: str, matrix: np.ndarray) -> ir.Primitive:
    shape = "BOX" if name == "ROUNDED_BOX" else name
    return ir.Primitive(name, shape, matrix, **SHAPES[name])


def _ref_params(name: str) -> tuple[str, dict]:
    shape = "BOX" if name == "ROUNDED_BOX" else name
    return shape, dict(SHAPES[name])


def _gpu_distances(ext_mod, prim: ir.Primitive, points: np.ndarray) -> np.ndarray:
    renderer = ext_mod("addon.gpu.renderer").get_renderer()
    program = codegen.generate(ir.SceneTree([prim]), entry="probe")
    return renderer.probe(program, points).astype(np.float64)


@pytest.mark.parametrize("name", list(SHAPES))
def test_exact_distance_rigid_and_uniform_scale(ext_mod, name):
    rng = np.random.default_rng(zlib.crc32(name.encode()))  # the same points in every run
    for scale in (1.0, 2.5, 0.4):
        m = _placement(rng, (scale,) * 3)
        pts = m[:3, 3] + rng.uniform(-3, 3, size=(4000, 3)) * scale
        shape, params = _ref_params(name)
        exact, _ = ref.world_sdf(shape, params, m, pts)
        got = _gpu_distances(ext_mod, _prim(name, m), pts)
        err = np.abs(got - exact)
        tol = 5e-7 * (1.0 + np.abs(exact) + np.linalg.norm(pts, axis=1))  # measured: at most 1.4e-7 (float32)
        assert np.all(err <= tol), f"{name} scale {scale}: max error {err.max():.3g}"
        assert np.all(np.sign(got[np.abs(exact) > 1e-3]) == np.sign(exact[np.abs(exact) > 1e-3]))


@pytest.mark.parametrize("name", ["SPHERE", "BOX", "ROUNDED_BOX", "TORUS", "CYLINDER", "CAPSULE"])
def test_non_uniform_scale_never_oversteps(ext_mod, name):
    """Under non-uniform scale and shear the bound stays below the true
    distance, which dense surface samples bound from above."""
    rng = np.random.default_rng(7 + len(name))
    m = _placement(rng, (1.8, 0.6, 1.1))
    m[:3, :3] = m[:3, :3] @ np.array([[1, 0.3, 0], [0, 1, 0], [0, 0, 1]])  # shear too
    shape, params = _ref_params(name)
    samples = ref.surface_samples(shape, params, m, n=60000)
    pts = m[:3, 3] + rng.uniform(-4, 4, size=(3000, 3))
    got = _gpu_distances(ext_mod, _prim(name, m), pts)
    upper = ref.min_sample_distance(pts, samples)
    outside = got > 0
    assert np.all(got[outside] <= upper[outside] + 1e-4), "a scaled primitive overstepped its surface"
    # still a useful bound, not a collapse to zero
    assert np.median(got[outside] / np.maximum(upper[outside], 1e-9)) > 0.6  # measured: 0.67 to 0.73
