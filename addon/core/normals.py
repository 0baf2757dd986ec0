# SPDX-License-Identifier: GPL-3.0-or-later
"""Normal stencils of Balint & Valasek 2018, section 5, as data.

A stencil is a list of sample offsets ``at`` (unit vectors, scaled by the
stencil radius e in the shader) and weight vectors ``weight``; the normal is
``normalize(sum_i weight_i * map(p + e * at_i))``. The generator writes the
chosen stencil into the shader as a generated constant
(``SDF_NORMAL_STENCIL``, glsl/normal_stencil.glsl), so only that one is
compiled in.

- FORWARD: the one-sided difference, f(p + e x_i) - f(p) per axis (4 samples);
- CENTRAL: the symmetric difference (5.1) (6 samples);
- TETRAHEDRON: alternate vertices of a cube, the paper's stencil (4 samples);
- OCTAHEDRON: the octahedron's vertices, the paper's (5.2): the same six
  points and weights as CENTRAL (the paper notes they are equivalent), kept
  under the paper's name;
- CUBE, ICOSAHEDRON, DODECAHEDRON: the vertices of those Platonic solids
  (8, 12 and 20 samples).

Every stencil's weights sum to zero and its moment sum_i weight_i at_i^T is
a multiple of the identity, so it is exact for linear fields. The centrally
symmetric ones (all but FORWARD and TETRAHEDRON) also cancel the curvature
term: their angular error is O(e^2) where the other two are O(e); the
icosahedron's and dodecahedron's vertices (spherical 5-designs) cancel the
third derivatives as well, O(e^4) (tests/core/test_normals.py).
"""
from __future__ import annotations

import itertools

import numpy as np

NORMAL_METHODS = ("FORWARD", "CENTRAL", "TETRAHEDRON", "OCTAHEDRON", "CUBE", "ICOSAHEDRON", "DODECAHEDRON")
DEFAULT_NORMAL_METHOD = "TETRAHEDRON"
# Stencil radius as a fraction of the pixel footprint at the hit: the
# tetrahedron's radius of earlier versions (0.05 x the default hit threshold
# 0.25, times the cube diagonal sqrt(3)), rounded.
DEFAULT_NORMAL_EPSILON = 0.02

_PHI = (1.0 + 5.0 ** 0.5) / 2.0


def _cyclic(v: tuple[float, float, float]) -> list[tuple[float, float, float]]:
    """The three cyclic permutations of a coordinate triple."""
    return [v, (v[2], v[0], v[1]), (v[1], v[2], v[0])]


def _signs(v: tuple[float, float, float]) -> list[tuple[float, float, float]]:
    """Every sign change of the non-zero coordinates, without repeats."""
    choices = [(c, -c) if c != 0.0 else (0.0,) for c in v]
    return list(dict.fromkeys(itertools.product(*choices)))


def _vertices(name: str) -> list[tuple[float, float, float]]:
    if name in ("CENTRAL", "OCTAHEDRON"):
        return [(1.0, 0.0, 0.0), (-1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, -1.0, 0.0), (0.0, 0.0, 1.0), (0.0, 0.0, -1.0)]
    if name == "TETRAHEDRON":
        return [(1.0, -1.0, -1.0), (-1.0, -1.0, 1.0), (-1.0, 1.0, -1.0), (1.0, 1.0, 1.0)]
    if name == "CUBE":
        return _signs((1.0, 1.0, 1.0))
    if name == "ICOSAHEDRON":
        return [s for c in _cyclic((0.0, 1.0, _PHI)) for s in _signs(c)]
    if name == "DODECAHEDRON":
        return _signs((1.0, 1.0, 1.0)) + [s for c in _cyclic((0.0, 1.0 / _PHI, _PHI)) for s in _signs(c)]
    raise ValueError(f"unknown normal method {name!r}")


def stencil(name: str) -> tuple[np.ndarray, np.ndarray]:
    """(at, weight), each of shape (samples, 3), float64, ``at`` of unit length
    (FORWARD's centre sample is the zero vector)."""
    if name == "FORWARD":
        at = np.array([(1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0), (0.0, 0.0, 0.0)])
        weight = np.array([(1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0), (-1.0, -1.0, -1.0)])
        return at, weight
    v = np.array(_vertices(name), dtype=np.float64)
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    return v, v.copy()


def glsl_define(name: str, literal) -> str:
    """The ``#define SDF_NORMAL_STENCIL`` line: the stencil's weights and
    offsets as one constant array (weight_i, at_i, ...) and a loop adding
    each term to ``g`` (glsl/normal_stencil.glsl); ``literal`` formats a
    float. A loop, not one term per sample, so that map() is compiled in
    once for the normal however many samples the stencil takes (a driver
    may still unroll it where map() is small)."""
    at, weight = stencil(name)

    def vec(v: np.ndarray) -> str:
        return f"vec3({', '.join(literal(float(x)) for x in v)})"

    n = len(at)
    taps = ", ".join(f"{vec(w)}, {vec(a)}" for a, w in zip(at, weight))
    return (f"#define SDF_NORMAL_STENCIL const vec3 taps[{2 * n}] = vec3[{2 * n}]({taps}); "
            f"for (int i = 0; i < {n}; i++) {{ g += taps[2 * i] * map(p + e * taps[2 * i + 1]); }}"
            f"  // {name}, {n} samples\n")
