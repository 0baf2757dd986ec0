# SPDX-License-Identifier: GPL-3.0-or-later
"""Rendering the hard algebraic surfaces of algebraic_reference.py through
Blender and comparing them with the float64 oracle; shared by the test suite
and the benchmark."""
from __future__ import annotations

import math

import bpy
import numpy as np
from mathutils import Matrix

import algebraic_reference as aref
import scenes_ref

VIEW_NAMES = ("near", "far", "axis_x", "axis_z", "ortho_x", "ortho_z")


def setup(builder, entry: dict, view_name: str, estimator: str = "EXACT"):
    """The catalogue entry as an ALGEBRAIC empty at the origin, seen by the named view."""
    scene = builder.scene
    obj = builder.empty(entry["name"], "ALGEBRAIC", polynomial=entry["text"], bound_radius=entry["R"],
                        mode=entry["mode"], estimator=estimator)
    for k, v in entry["names"].items():
        obj[k] = float(v)
    view = aref.views(entry["R"])[view_name]
    if view.fov is None:
        cam = builder.camera((0, 0, 0), (0, 0, 0), width=view.width, height=view.height,
                             ortho_scale=2 * view.half_height * view.width / view.height)
    else:
        cam = builder.camera((0, 0, 0), (0, 0, 0), width=view.width, height=view.height, sensor_fit="VERTICAL",
                             sensor_height=24.0, lens=24.0 / (2 * math.tan(view.fov / 2)))
    cam.matrix_world = Matrix(aref.camera_matrix(view).tolist())
    cam.data.clip_start = 1e-3 * entry["R"]
    cam.data.clip_end = 1000.0 * entry["R"]
    scene.sdf.max_distance = 1000.0 * entry["R"]
    builder.update()
    return obj, view


def oracle(entry: dict, view):
    """Reference hit mask, planar depth and unit normal (rows top to bottom)."""
    terms = aref.entry_terms(entry)
    o, d = aref.pixel_rays(view)
    h, w = o.shape[:2]
    hit, t = aref.first_root(terms, o.reshape(-1, 3), d.reshape(-1, 3), entry["R"], entry["mode"])
    hit = hit.reshape(h, w)
    t = np.where(hit, t.reshape(h, w), 0.0)
    p = o + d * t[..., None]
    forward = aref.camera_matrix(view)[:3, 2] * -1.0
    depth = np.where(hit, (p - np.asarray(view.origin, float)) @ forward, 1e10)
    normal = aref.normal(terms, p.reshape(-1, 3)).reshape(h, w, 3)
    if entry["mode"] == "SOLID":  # where the solid is clipped by the bound sphere, the cap is the surface
        radius = np.linalg.norm(p, axis=-1, keepdims=True)
        cap = hit[..., None] & (radius >= entry["R"] * (1 - 1e-6))
        normal = np.where(cap, p / np.maximum(radius, 1e-300), normal)
    return hit, depth, normal, p, terms


def compare(entry: dict, view, result) -> dict:
    """The issue's metrics for one rendered view."""
    hit, depth, normal, points, terms = oracle(entry, view)
    R = entry["R"]
    gpu_hit = result.depth < 1e9
    band = scenes_ref.silhouette_band(hit)
    inner = ~band
    pixel = _pixel_size(view, depth)
    # tunnelling: the rendered ray passed the first root (hit behind it, or
    # missed it). Touch points on listed singular lines (the Whitney handle, a
    # 1-D set that only rays crossing it exactly meet) are not counted.
    touch = aref.near_singular(entry, points.reshape(-1, 3), pixel.reshape(-1)).reshape(hit.shape)
    tol = 1e-2 * R
    tunnelled = hit & inner & ~touch & (~gpu_hit | (result.depth > depth + tol))
    # a false hit: a rendered hit where the oracle sees no surface and the
    # rendered point is farther from the zero set than the hit tolerance
    # (0.25 px, doubled), judged by the first-order distance |f| / |grad f|
    o, d = aref.pixel_rays(view)
    forward = -aref.camera_matrix(view)[:3, 2]
    t_gpu = np.where(gpu_hit, result.depth, 0.0) / np.maximum((d * forward).sum(-1), 1e-12)
    p_gpu = o + d * t_gpu[..., None]
    f_gpu = np.abs(aref.poly_eval(terms, p_gpu.reshape(-1, 3))).reshape(hit.shape)
    g_gpu = np.linalg.norm(aref.poly_grad(terms, p_gpu.reshape(-1, 3)), axis=-1).reshape(hit.shape)
    off_surface = f_gpu / np.maximum(g_gpu, 1e-300) > 0.5 * pixel_at(view, result.depth)
    on_cap = np.linalg.norm(p_gpu, axis=-1) >= R * (1 - 1e-3)  # SOLID caps lie on the bound sphere
    if entry["mode"] == "SOLID":
        off_surface &= ~(on_cap & (aref.poly_eval(terms, p_gpu.reshape(-1, 3)).reshape(hit.shape) < 0))
    false_hit = gpu_hit & ~hit & off_surface
    mismatch = ((gpu_hit != hit) & inner).mean()
    # pixels near singular points and curves of f (listed ones, and wherever
    # |grad f| < 1 % of its median over the surface seen, e.g. the heart's
    # equator) are left out of the depth and normal statistics: there the
    # root's condition number is unbounded for any finite precision. They still
    # count for tunnelling, false hits and the hit/miss mismatch.
    near_sing = aref.near_singular(entry, points.reshape(-1, 3), 3.0 * pixel.reshape(-1)).reshape(hit.shape)
    weak = np.ones(hit.shape, bool)
    if hit.any():
        weak[hit] = aref.singular_mask(terms, points[hit])
    regular = ~near_sing & ~weak
    both = gpu_hit & hit & inner & regular
    derr = np.abs(result.depth - depth)[both] / R
    # normals: two-sided surfaces have no preferred side
    ok_n = both
    cosang = np.abs(np.sum(result.normal * normal, axis=-1))
    nerr = np.degrees(np.arccos(np.clip(cosang, -1.0, 1.0)))[ok_n]
    return dict(
        tunnelled=int(tunnelled.sum()), false_hits=int(false_hit.sum()), mismatch=float(mismatch),
        depth_p99=float(np.percentile(derr, 99)) if derr.size else 0.0,
        normal_p99=float(np.percentile(nerr, 99)) if nerr.size else 0.0,
        hit_fraction=float(hit.mean()), checked=int(ok_n.sum()),
        singular_excluded=int((gpu_hit & hit & inner & ~regular).sum()),
    )


def _dilate(mask: np.ndarray, r: int) -> np.ndarray:
    """Pixels within r (Chebyshev distance) of a True pixel."""
    h, w = mask.shape
    pad = np.pad(mask, r)
    out = np.zeros_like(mask)
    for dy in range(2 * r + 1):
        for dx in range(2 * r + 1):
            out |= pad[dy:dy + h, dx:dx + w]
    return out


def pixel_at(view, depth):
    """World size of a pixel at a planar depth."""
    return _pixel_size(view, depth)


def _pixel_size(view, depth):
    if view.fov is None:
        return np.full(depth.shape, 2 * view.half_height / view.height)
    return 2 * math.tan(view.fov / 2) / view.height * np.where(depth < 1e9, depth, 0.0)
