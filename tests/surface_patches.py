# SPDX-License-Identifier: GPL-3.0-or-later
"""Primitive surfaces as unions of parametric patches, and distances to them
by a method that shares nothing with a closed-form distance: the nearest of
dense samples of each patch, refined by searching ever finer grids of the
patch parameters around it (a local minimisation of |S(u, v) - p|), then the
minimum over patches. The sign comes from the shape's definition as a set (inside the box,
within r of the core circle...), not from a distance formula.

``tests/test_references.py`` holds the closed forms of ``reference.py``
to these distances at 1e-9, so either can serve as the reference; the
closed forms are the fast one.

A patch is (S, lo, hi, periodic): S maps parameters (N, 2) to points (N, 3);
parameters live in [lo, hi], or wrap around in the periodic ones. Charts have
no poles (spheres are cube faces pushed out to the sphere), so a small step
in the parameters is a small step on the surface everywhere.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np


@dataclass
class Patch:
    S: Callable[[np.ndarray], np.ndarray]
    lo: tuple[float, float]
    hi: tuple[float, float]
    periodic: tuple[bool, bool] = (False, False)


_E = np.eye(3)


def _rect(origin, eu, ev, lo, hi) -> Patch:
    """The flat rectangle origin + u eu + v ev, (u, v) in [lo, hi]."""
    o, a, b = (np.asarray(x, float) for x in (origin, eu, ev))
    return Patch(lambda uv: o + uv[:, :1] * a + uv[:, 1:] * b, lo, hi)


def _cyl_side(centre, axis_u, axis_v, axis_w, r, t0, t1, a0, a1) -> Patch:
    """centre + r (cos a axis_u + sin a axis_v) + t axis_w."""
    c, U, V, W = (np.asarray(x, float) for x in (centre, axis_u, axis_v, axis_w))

    def S(ta):
        t, a = ta[:, :1], ta[:, 1:]
        return c + r * (np.cos(a) * U + np.sin(a) * V) + t * W

    return Patch(S, (t0, a0), (t1, a1), (False, a1 - a0 >= 2 * math.pi - 1e-12))


def _sphere_face(centre, r, axis, sign, lo, hi) -> Patch:
    """The part of the sphere seen through one face of a cube: centre + r *
    normalize(v) with v[axis] = sign and the other two components (u, w) in
    [lo, hi] (within [-1, 1])."""
    c = np.asarray(centre, float)
    others = [i for i in range(3) if i != axis]

    def S(uv):
        v = np.empty((len(uv), 3))
        v[:, axis] = sign
        v[:, others[0]], v[:, others[1]] = uv[:, 0], uv[:, 1]
        return c + r * v / np.linalg.norm(v, axis=1, keepdims=True)

    return Patch(S, lo, hi)


def _hemisphere(centre, r, axis, sign) -> list[Patch]:
    """The half of the sphere where coordinate ``axis`` has ``sign``."""
    out = [_sphere_face(centre, r, axis, sign, (-1.0, -1.0), (1.0, 1.0))]
    for side in (i for i in range(3) if i != axis):
        others = [i for i in range(3) if i != side]
        k = others.index(axis)  # which parameter is the hemisphere's axis
        lo, hi = [-1.0, -1.0], [1.0, 1.0]
        lo[k], hi[k] = (0.0, 1.0) if sign > 0 else (-1.0, 0.0)
        for s in (-1.0, 1.0):
            out.append(_sphere_face(centre, r, side, s, tuple(lo), tuple(hi)))
    return out


def _octant(centre, r, signs) -> list[Patch]:
    """The eighth of the sphere where each coordinate has ``signs``."""
    out = []
    for axis in range(3):
        others = [i for i in range(3) if i != axis]
        lo = tuple(0.0 if signs[i] > 0 else -1.0 for i in others)
        hi = tuple(1.0 if signs[i] > 0 else 0.0 for i in others)
        out.append(_sphere_face(centre, r, axis, signs[axis], lo, hi))
    return out


def _disk(centre, radius) -> Patch:
    """The flat disk |(x, y)| <= radius at height centre.z, through the
    elliptical square-to-disk map (regular everywhere inside)."""
    c = np.asarray(centre, float)

    def S(uv):
        u, v = uv[:, :1], uv[:, 1:]
        x = u * np.sqrt(1.0 - 0.5 * v * v)
        y = v * np.sqrt(1.0 - 0.5 * u * u)
        return c + radius * np.concatenate([x, y, 0.0 * x], -1)

    return Patch(S, (-1.0, -1.0), (1.0, 1.0))


def box_patches(size, rounding=0.0) -> list[Patch]:
    """The rounded box: the inner box (size - r) grown by a ball of radius r:
    six faces pushed out by r, twelve quarter cylinders along the edges and
    eight sphere octants at the corners (only faces when r = 0)."""
    b = np.asarray(size, float)
    r = float(np.clip(rounding, 0.0, b.min()))
    inner = b - r
    out = []
    for ax in range(3):
        u, v = [i for i in range(3) if i != ax]
        for s in (-1.0, 1.0):
            o = np.zeros(3)
            o[ax] = s * b[ax]
            out.append(_rect(o, _E[u], _E[v], (-inner[u], -inner[v]), (inner[u], inner[v])))
    if r > 0.0:
        for ax in range(3):  # edges parallel to ax
            u, v = [i for i in range(3) if i != ax]
            for su in (-1.0, 1.0):
                for sv in (-1.0, 1.0):
                    c = np.zeros(3)
                    c[u], c[v] = su * inner[u], sv * inner[v]
                    # the quarter facing (su, sv): cos a along su e_u, sin a along sv e_v
                    out.append(_cyl_side(c, su * _E[u], sv * _E[v], _E[ax], r, -inner[ax], inner[ax],
                                         0.0, math.pi / 2))
        for sx in (-1.0, 1.0):
            for sy in (-1.0, 1.0):
                for sz in (-1.0, 1.0):
                    out += _octant(inner * (sx, sy, sz), r, (sx, sy, sz))
    return out


def sphere_patches(radius) -> list[Patch]:
    return [_sphere_face(np.zeros(3), radius, ax, s, (-1.0, -1.0), (1.0, 1.0)) for ax in range(3) for s in (-1.0, 1.0)]


def torus_patches(radius, minor_radius) -> list[Patch]:
    R, r = float(radius), float(minor_radius)

    def S(uv):
        u, v = uv[:, :1], uv[:, 1:]
        ring = R + r * np.cos(v)
        return np.concatenate([ring * np.cos(u), ring * np.sin(u), r * np.sin(v)], -1)

    return [Patch(S, (0.0, 0.0), (2 * math.pi, 2 * math.pi), (True, True))]


def cylinder_patches(radius, height) -> list[Patch]:
    r, H = float(radius), 0.5 * float(height)
    side = _cyl_side(np.zeros(3), _E[0], _E[1], _E[2], r, -H, H, 0.0, 2 * math.pi)
    return [side] + [_disk((0.0, 0.0, s * H), r) for s in (-1.0, 1.0)]


def capsule_patches(radius, height) -> list[Patch]:
    r = float(radius)
    a = max(0.5 * float(height) - r, 0.0)
    caps = _hemisphere((0.0, 0.0, a), r, 2, 1.0) + _hemisphere((0.0, 0.0, -a), r, 2, -1.0)
    if a == 0.0:
        return caps
    return caps + [_cyl_side(np.zeros(3), _E[0], _E[1], _E[2], r, -a, a, 0.0, 2 * math.pi)]


def _project(patch: Patch, p: np.ndarray, samples: int, levels: int) -> np.ndarray:
    """Distance from points p (N, 3) to one patch: the nearest of a dense
    grid of samples, then repeatedly the nearest of a finer grid around it
    (each window a quarter of the last: still a grid step past the best), kept inside the parameter box. No
    derivatives, so it holds for points far from the patch too, where
    Gauss-Newton oscillates."""
    lo, hi = np.asarray(patch.lo, float), np.asarray(patch.hi, float)
    g = [np.linspace(lo[i], hi[i], samples, endpoint=not patch.periodic[i]) for i in range(2)]
    grid = np.stack(np.meshgrid(*g, indexing="ij"), -1).reshape(-1, 2)
    pts = patch.S(grid)
    d2 = (p * p).sum(1)[:, None] - 2.0 * p @ pts.T + (pts * pts).sum(1)[None]
    uv = grid[np.argmin(d2, axis=1)].copy()
    half = 2.0 * (hi - lo) / (samples - 1)
    offsets = np.stack(np.meshgrid(np.linspace(-1, 1, 9), np.linspace(-1, 1, 9), indexing="ij"), -1).reshape(-1, 2)
    for _ in range(levels):
        cand = uv[:, None, :] + offsets[None] * half  # (N, 81, 2)
        for i in range(2):
            if patch.periodic[i]:
                cand[..., i] = lo[i] + np.mod(cand[..., i] - lo[i], hi[i] - lo[i])
            else:
                cand[..., i] = np.clip(cand[..., i], lo[i], hi[i])
        q = patch.S(cand.reshape(-1, 2)).reshape(len(p), -1, 3)
        best = np.argmin(((q - p[:, None]) ** 2).sum(-1), axis=1)
        uv = cand[np.arange(len(p)), best]
        half = half / 4.0
    return np.linalg.norm(patch.S(uv) - p, axis=1)


def unsigned_distance(patches: list[Patch], p, samples: int = 24, levels: int = 26) -> np.ndarray:
    """Distance from points (N, 3) to the union of the patches."""
    p = np.asarray(p, float).reshape(-1, 3)
    return np.min([_project(patch, p, samples, levels) for patch in patches], axis=0)


def inside(kind: str, params: dict, p) -> np.ndarray:
    """Set membership from each shape's definition."""
    p = np.asarray(p, float).reshape(-1, 3)
    rho = np.hypot(p[:, 0], p[:, 1])
    if kind == "SPHERE":
        return np.linalg.norm(p, axis=1) < params["radius"]
    if kind == "BOX":
        b = np.asarray(params["size"], float)
        r = float(np.clip(params.get("rounding", 0.0), 0.0, b.min()))
        # within r of the inner box: the nearest point of a box is the clamped point
        return np.linalg.norm(p - np.clip(p, -(b - r), b - r), axis=1) < r if r > 0 else np.all(np.abs(p) < b, axis=1)
    if kind == "TORUS":  # within r of the core circle
        return np.hypot(rho - params["radius"], p[:, 2]) < params["minor_radius"]
    if kind == "CYLINDER":
        return (rho < params["radius"]) & (np.abs(p[:, 2]) < 0.5 * params["height"])
    if kind == "CAPSULE":  # within r of the axis segment
        a = max(0.5 * params["height"] - params["radius"], 0.0)
        return np.hypot(rho, p[:, 2] - np.clip(p[:, 2], -a, a)) < params["radius"]
    raise ValueError(kind)


PATCHES = {
    "SPHERE": lambda prm: sphere_patches(prm["radius"]),
    "BOX": lambda prm: box_patches(prm["size"], prm.get("rounding", 0.0)),
    "TORUS": lambda prm: torus_patches(prm["radius"], prm["minor_radius"]),
    "CYLINDER": lambda prm: cylinder_patches(prm["radius"], prm["height"]),
    "CAPSULE": lambda prm: capsule_patches(prm["radius"], prm["height"]),
}


def signed_distance(kind: str, params: dict, p) -> np.ndarray:
    """Signed distance (negative inside) by projection onto the patches."""
    d = unsigned_distance(PATCHES[kind](params), p)
    return np.where(inside(kind, params, p), -d, d)


def surface_points(kind: str, params: dict, spacing: float) -> np.ndarray:
    """Points on the surface from the parametrisation (no distance formula),
    about ``spacing`` apart along each parameter line."""
    out = []
    for patch in PATCHES[kind](params):
        counts = []
        for i in range(2):
            t = np.linspace(0.0, 1.0, 9)
            probe = np.tile(0.5 * (np.asarray(patch.lo) + np.asarray(patch.hi)), (9, 1))
            probe[:, i] = patch.lo[i] + t * (patch.hi[i] - patch.lo[i])
            length = np.linalg.norm(np.diff(patch.S(probe), axis=0), axis=1).sum()
            counts.append(max(2, int(np.ceil(length / spacing)) + 1))
        g = [np.linspace(patch.lo[i], patch.hi[i], counts[i], endpoint=not patch.periodic[i]) for i in range(2)]
        out.append(patch.S(np.stack(np.meshgrid(*g, indexing="ij"), -1).reshape(-1, 2)))
    return np.concatenate(out)
