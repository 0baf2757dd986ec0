# SPDX-License-Identifier: GPL-3.0-or-later
"""Test scenes built through the public API, each with its reference tree and
camera rays written independently of the add-on (reference.py)."""
from __future__ import annotations

import math

import numpy as np

import reference as ref


def matrix(obj) -> np.ndarray:
    return np.array([list(r) for r in obj.matrix_world], dtype=np.float64)


def camera_rays(scene, width, height):
    cam = scene.camera
    d = cam.data
    return ref.camera_rays(matrix(cam), width, height, type=d.type, lens_mm=d.lens, sensor_width=d.sensor_width,
                           sensor_height=d.sensor_height, sensor_fit=d.sensor_fit, shift_x=d.shift_x,
                           shift_y=d.shift_y, ortho_scale=d.ortho_scale, clip_start=d.clip_start,
                           persp_origin="CLIP", pixel_aspect=(scene.render.pixel_aspect_x, scene.render.pixel_aspect_y))


def params(obj) -> dict:
    s = obj.sdf
    return {"SPHERE": dict(radius=s.radius), "BOX": dict(size=tuple(s.size), rounding=s.rounding),
            "TORUS": dict(radius=s.radius, minor_radius=s.minor_radius),
            "CYLINDER": dict(radius=s.radius, height=s.height), "CAPSULE": dict(radius=s.radius, height=s.height),
            "PLANE": dict()}[s.primitive]


def prim(obj) -> ref.Prim:
    return ref.Prim(obj.sdf.primitive, params(obj), matrix(obj))


def build_csg(b):
    """Thirteen primitives; every operation hard and smooth, a DIFFERENCE with
    three operands. Returns the reference tree (roots unioned) and the scene
    size."""
    e = b.empty
    ground = e("Ground", "PRIMITIVE", location=(0, 0, -1.2), primitive="BOX", size=(3.2, 3.0, 0.2), rounding=0.05)
    cut = e("Cut", "OPERATION", location=(-1.6, 0.4, 0.0), operation="DIFFERENCE")
    box = e("Cut.1 Box", "PRIMITIVE", parent=cut, rotation=(0, 0, 0.4), primitive="BOX", size=(0.8, 0.8, 0.8), rounding=0.08)
    hole = e("Cut.2 Sphere", "PRIMITIVE", parent=cut, location=(0.3, -0.3, 0.4), primitive="SPHERE", radius=0.75)
    drill = e("Cut.3 Drill", "PRIMITIVE", parent=cut, location=(-0.3, 0.35, 0.0), primitive="CYLINDER", radius=0.28,
              height=3.0)
    soft_lens = e("Soft lens", "OPERATION", location=(-2.2, -1.9, -0.4), rotation=(0, 0, 0.6), operation="INTERSECTION",
                  blend=0.25)
    sl1 = e("Soft lens.1", "PRIMITIVE", parent=soft_lens, location=(0.4, 0, 0), primitive="SPHERE", radius=0.85)
    sl2 = e("Soft lens.2", "PRIMITIVE", parent=soft_lens, location=(-0.4, 0, 0), primitive="SPHERE", radius=0.85)
    soft_cut = e("Soft cut", "OPERATION", location=(2.3, 0.7, -0.55), operation="DIFFERENCE", blend=0.2)
    sc1 = e("Soft cut.1", "PRIMITIVE", parent=soft_cut, primitive="BOX", size=(0.5, 0.5, 0.45))
    sc2 = e("Soft cut.2", "PRIMITIVE", parent=soft_cut, location=(0.25, -0.3, 0.35), primitive="SPHERE", radius=0.45)
    lens = e("Lens", "OPERATION", location=(0.9, 1.3, 0.0), operation="INTERSECTION")
    cyl = e("Lens.1 Cylinder", "PRIMITIVE", parent=lens, rotation=(0.3, 0, 0), primitive="CYLINDER", radius=0.7, height=1.6)
    ball = e("Lens.2 Sphere", "PRIMITIVE", parent=lens, primitive="SPHERE", radius=0.85)
    blob = e("Blob", "OPERATION", location=(1.3, -1.2, -0.2), operation="UNION", blend=0.4)
    cap = e("Blob.1 Capsule", "PRIMITIVE", parent=blob, rotation=(0, 1.2, 0.3), primitive="CAPSULE", radius=0.3, height=2.0)
    tor = e("Blob.2 Torus", "PRIMITIVE", parent=blob, location=(0, 0, 0.4), rotation=(0.5, 0, 0), scale=(0.8, 0.8, 0.8),
            primitive="TORUS", radius=0.7, minor_radius=0.2)
    hard = e("Hard", "OPERATION", operation="UNION")
    e("Hard.1 Ellipsoid", "PRIMITIVE", parent=hard, location=(-0.6, -1.6, -0.4), scale=(1.3, 0.7, 0.6),
      primitive="SPHERE", radius=0.6)
    e("Hard.2 Box", "PRIMITIVE", parent=hard, location=(-0.2, -1.9, -0.6), rotation=(0.2, 0.3, 0.9),
      primitive="BOX", size=(0.35, 0.25, 0.45))
    b.camera((5.5, -7.0, 6.5), _look(((5.5, -7.0, 6.5)), (0, 0, -0.3)), lens=45, width=320, height=240)
    b.update()
    hard_ref = ref.Op("UNION", [prim(o) for o in sorted(hard.children, key=lambda o: o.name)])
    tree = ref.Op("UNION", [
        prim(ground),
        ref.Op("DIFFERENCE", [prim(box), prim(hole), prim(drill)]),
        ref.Op("INTERSECTION", [prim(sl1), prim(sl2)], blend=0.25),
        ref.Op("DIFFERENCE", [prim(sc1), prim(sc2)], blend=0.2),
        ref.Op("INTERSECTION", [prim(cyl), prim(ball)]),
        ref.Op("UNION", [prim(cap), prim(tor)], blend=0.4),
        hard_ref,
    ])
    return tree, 5.0


def _look(location, target):
    d = np.asarray(target, float) - np.asarray(location, float)
    d /= np.linalg.norm(d)
    return (math.atan2(math.hypot(d[0], d[1]), -d[2]), 0.0, math.atan2(d[1], d[0]) - math.pi / 2)


look_at = _look


def p99(values: np.ndarray, what: str, strict: bool = True) -> float:
    """The 99th percentile of an error statistic. An empty comparison fails
    (``strict``) or gives NaN (benchmarks, where an estimator may hit nothing)."""
    values = np.asarray(values)
    if values.size == 0:
        assert not strict, f"no pixels compared for {what}"
        return float("nan")
    return float(np.percentile(values, 99))


def silhouette_band(hit: np.ndarray) -> np.ndarray:
    """Pixels within one pixel of a hit/miss change in the reference mask."""
    pad = np.pad(hit, 1, mode="edge")
    h, w = hit.shape
    band = np.zeros_like(hit)
    for dy in (0, 1, 2):
        for dx in (0, 1, 2):
            band |= pad[dy:dy + h, dx:dx + w] != hit
    return band


def depth_edges(depth: np.ndarray, hit: np.ndarray, jump: float) -> np.ndarray:
    """Pixels next to a depth discontinuity (one surface in front of another)."""
    d = np.where(hit, depth, 0.0)
    pad = np.pad(d, 1, mode="edge")
    h, w = d.shape
    edge = np.zeros(hit.shape, bool)
    for dy in (0, 1, 2):
        for dx in (0, 1, 2):
            edge |= np.abs(pad[dy:dy + h, dx:dx + w] - d) > jump
    return edge


def build_meta(b, radius: float = 0.35):
    """The paper's Figure 2b content: a meta-surface of two spheres, a box,
    a torus and a ground plane, field radius ``radius``. Returns the
    reference tree and the scene size."""
    e = b.empty
    meta = e("Meta", "OPERATION", operation="META", blend=radius)
    parts = [
        e("Meta.1 Sphere", "PRIMITIVE", parent=meta, location=(-0.9, 0.0, 0.1), primitive="SPHERE", radius=0.7),
        e("Meta.2 Sphere", "PRIMITIVE", parent=meta, location=(0.35, 0.3, 0.25), primitive="SPHERE", radius=0.5),
        e("Meta.3 Box", "PRIMITIVE", parent=meta, location=(1.2, -0.5, -0.1), rotation=(0.2, 0.1, 0.5),
          primitive="BOX", size=(0.45, 0.4, 0.5), rounding=0.05),
        e("Meta.4 Torus", "PRIMITIVE", parent=meta, location=(0.1, -1.1, -0.35), rotation=(1.1, 0.0, 0.3),
          primitive="TORUS", radius=0.55, minor_radius=0.16),
        e("Meta.5 Ground", "PRIMITIVE", parent=meta, location=(0.0, 0.0, -0.8), primitive="PLANE"),
    ]
    b.camera((3.6, -4.6, 2.6), _look((3.6, -4.6, 2.6), (0.1, -0.3, -0.2)), lens=45, width=240, height=180)
    b.update()
    return ref.Op("META", [prim(o) for o in parts], blend=radius), 3.0
