# SPDX-License-Identifier: GPL-3.0-or-later
"""Camera-relative rendering: world placements re-based on an origin (the
camera) in float64 before they become float32 GPU values.

A shader that works in world coordinates rounds every point to float32,
whose spacing at 10,000 units is 1e-3: normals and edges of a scene far
from the world origin fall apart, whatever the scene's own size. Re-based
on the camera, the shader's points are the offsets from the camera, as
small as the view, and each object's placement is computed on the CPU in
float64 (as large-world renderers do: Unreal's Large World Coordinates,
Cesium's relative-to-eye rendering). Two kinds of slot change with the
origin o:

- a row (r, t) of an inverse world matrix, which maps p to r . p + t: with
  p = o + p', it maps p' to r . p' + (t + r . o);
- a world point c (a bounding sphere's or box's centre): c - o.

Everything else (sizes, blend radii, rotations, an assembly's internal
placements) is the same in both frames.

Which origin: float32 resolves a point to a fraction of its distance from
the origin, and the normal stencil's samples around a hit are as consistent
as that resolution. On the camera, a hit 8 units away is resolved 4x more
coarsely than it was in world coordinates of a scene at the world origin
(the symmetric stencils' p99 error rose from 0.024 to 0.031 degrees), so
the origin is the point of the view's axis nearest the scene's content (its
bounding sphere's centre, no nearer than the camera): hits lie about a
scene's size from it, wherever the scene and camera are.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class Rebasable:
    """vec4 slots in float64, and which of them hold world rows and points."""

    values: np.ndarray  # (n, 4) float64
    rows: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    points: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))

    def __post_init__(self) -> None:
        self.values = np.asarray(self.values, dtype=np.float64).reshape(-1, 4)
        self.rows = np.asarray(self.rows, dtype=np.int64).reshape(-1)
        self.points = np.asarray(self.points, dtype=np.int64).reshape(-1)

    def at(self, origin=(0.0, 0.0, 0.0)) -> np.ndarray:
        """The slots as float32 for a shader whose points are offsets from ``origin``."""
        o = np.asarray(origin, dtype=np.float64).reshape(3)
        out = self.values.copy()
        if o.any():
            if len(self.rows):
                out[self.rows, 3] += out[self.rows, :3] @ o
            if len(self.points):
                out[self.points, :3] -= o
        with np.errstate(over="ignore"):
            return out.astype(np.float32)


def translation(offset) -> np.ndarray:
    """The 4x4 matrix that adds ``offset``."""
    m = np.eye(4)
    m[:3, 3] = np.asarray(offset, dtype=np.float64).reshape(3)
    return m


def content_bound(roots) -> tuple[np.ndarray, float] | None:
    """The bounding sphere (centre, radius) of the bounded ``roots`` (None
    when none is bounded)."""
    from .bounds import bound, enclose

    spheres = [b for b in (bound(r) for r in roots) if b is not None]
    if not spheres:
        return None
    centre, radius = enclose(spheres)
    return np.asarray(centre, dtype=np.float64), float(radius)


def content_centre(roots) -> np.ndarray | None:
    """The centre of the bounding sphere of the bounded ``roots`` (None when
    none is bounded)."""
    b = content_bound(roots)
    return None if b is None else b[0]


# the origin snaps to a grid of the power of two at or below this share of
# the content's radius: within 0.11 radii of the axis point, so the hits'
# float32 resolution hardly changes, and views whose axis points share a
# cell share the folded program (views aimed at a surface at the world
# origin once each compiled their own, 0.1 um apart)
SNAP_SHARE = 1.0 / 8.0


def focus_point(cam_to_world, centre, radius: float = 0.0) -> np.ndarray:
    """The origin a view is re-based on: the point of the camera's axis
    nearest the scene content's ``centre`` (content_centre), never behind
    the camera; the camera itself without a centre. With the content's
    ``radius`` (content_bound) it snaps to a grid of about an eighth of it,
    the world origin among its points."""
    c2w = np.asarray(cam_to_world, dtype=np.float64)
    eye = c2w[:3, 3].copy()
    if centre is None:
        return eye
    forward = -c2w[:3, 2] / max(float(np.linalg.norm(c2w[:3, 2])), 1e-300)
    point = eye + forward * max(float(np.dot(np.asarray(centre, dtype=np.float64) - eye, forward)), 0.0)
    if not (radius > 0.0 and np.isfinite(radius)):
        return point
    cell = 2.0 ** np.floor(np.log2(radius * SNAP_SHARE))
    return np.round(point / cell) * cell


def focus_on_content(cam_to_world, roots) -> np.ndarray:
    """The origin a bake re-bases its view on: focus_point on the bounding
    sphere of the bounded ``roots``, snapped."""
    b = content_bound(roots)
    return focus_point(cam_to_world, None) if b is None else focus_point(cam_to_world, *b)
