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
# Benign surfaces every estimator is measured on.
ESTIMATOR_SURFACES = ("torus", "kummer_paper")


def views_of(entry: dict) -> tuple[str, ...]:
    """The views an entry is tested from: the standard six (near only for
    the degree 13-16 family) plus its own."""
    base = ("near", "far", "axis_x") if entry in aref.HIGH_DEGREE else VIEW_NAMES
    return base + tuple(entry.get("extra_views", {}))


def setup(builder, entry: dict, view_name: str, estimator: str = "EXACT"):
    """The catalogue entry as an ALGEBRAIC empty at the origin, seen by the named view."""
    scene = builder.scene
    obj = builder.empty(entry["name"], "ALGEBRAIC", polynomial=entry["text"], bound_radius=entry["R"],
                        mode=entry["mode"], estimator=estimator)
    for k, v in entry["names"].items():
        obj[k] = float(v)
    view = aref.entry_views(entry)[view_name]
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


# Depth error that counts as tunnelling: the depth bar itself.
TUNNEL_TOL = 1e-3
# Float32 knows a GPU ray only to a few ulps of its length: a lateral shift of
# this many units times (|origin| + t) is within its uncertainty.
RAY_PRECISION = 2.0 ** -21


p99 = scenes_ref.p99


def _first_roots(entry, terms, o, d):
    hit, t = aref.first_root(terms, o, d, entry["R"], entry["mode"])
    return hit, np.where(hit, t, np.inf)


def _ray_stable(entry, terms, o, d, t_gpu, gpu_hit, tol):
    """For each ray: False where a ray within the GPU ray's float32
    uncertainty (shifted sideways by RAY_PRECISION (|o| + t)) has its first
    root where the GPU found one (or none where it missed): the feature is
    thinner than float32 can place the ray, and the render is not wrong."""
    stable = np.ones(len(o), bool)
    if not len(o):
        return stable
    _, t_ref = _first_roots(entry, terms, o, d)
    reach = np.where(np.isfinite(t_gpu), t_gpu, np.where(np.isfinite(t_ref), t_ref, 0.0))
    delta = RAY_PRECISION * (np.linalg.norm(o, axis=-1) + reach)
    helper = np.where(np.abs(d[:, 2:3]) < 0.9, np.array([[0.0, 0.0, 1.0]]), np.array([[1.0, 0.0, 0.0]]))
    side = np.cross(d, helper)
    side /= np.linalg.norm(side, axis=-1, keepdims=True)
    up = np.cross(d, side)
    for shift in (side, -side, up, -up):
        ok, t = _first_roots(entry, terms, o + shift * delta[:, None], d)
        agrees = np.where(gpu_hit, ok & (t >= t_gpu - tol), ~ok)
        stable &= ~agrees
    return stable


def _hit_within_precision(entry, terms, o, d) -> np.ndarray:
    """For each ray the oracle sees missing: True where a ray within its
    float32 uncertainty (shifted sideways by RAY_PRECISION (|o| + t), t the
    distance to where it passes the bound sphere's centre) meets the
    surface: a hit there is float32's, not an error."""
    out = np.zeros(len(o), bool)
    if not len(o):
        return out
    reach = np.maximum(-(o * d).sum(-1), 0.0)
    delta = RAY_PRECISION * (np.linalg.norm(o, axis=-1) + reach)
    helper = np.where(np.abs(d[:, 2:3]) < 0.9, np.array([[0.0, 0.0, 1.0]]), np.array([[1.0, 0.0, 0.0]]))
    side = np.cross(d, helper)
    side /= np.linalg.norm(side, axis=-1, keepdims=True)
    up = np.cross(d, side)
    for shift in (side, -side, up, -up, side + up, side - up, -side + up, -side - up):
        ok, _ = _first_roots(entry, terms, o + shift * delta[:, None], d)
        out |= ok
    return out


def compare(entry: dict, view, result, strict: bool = True) -> dict:
    """The issue's metrics for one rendered view.

    - tunnelled: the oracle's ray meets the surface, and the rendered ray
      missed it or hit more than TUNNEL_TOL R behind the first root; rays
      within float32 precision of a different answer do not count (reported
      as ``fragile``), nor do touches of listed singular lines. Silhouette
      pixels count too: a thin feature lies entirely in the band.
    - false_hits: rendered hits where the oracle sees no surface, farther
      than half a pixel from the zero set, and no ray within float32
      precision of the rendered one meets it either (those are ``fragile``
      too: which of them hits depends on rounding, the frame the shader
      works in included).
    - grazing: rendered hits in front of the first root but within half a
      pixel of the zero set (a ray passing within the hit threshold of a node
      or a fold stops there); left out of the depth and normal statistics.
    - mismatch: hit/miss disagreement outside the silhouette band.
    - depth_p99, normal_p99: over pixels where both hit, outside the band,
      away from singular points and lines; an empty set is an error.
    """
    hit, depth, normal, points, terms = oracle(entry, view)
    R = entry["R"]
    gpu_hit = result.depth < 1e9
    band = scenes_ref.silhouette_band(hit)
    inner = ~band
    pixel = _pixel_size(view, depth)
    o, d = aref.pixel_rays(view)
    forward = -aref.camera_matrix(view)[:3, 2]
    t_gpu = np.where(gpu_hit, result.depth, 0.0) / np.maximum((d * forward).sum(-1), 1e-12)
    p_gpu = o + d * t_gpu[..., None]
    f_gpu = aref.poly_eval(terms, p_gpu.reshape(-1, 3)).reshape(hit.shape)
    g_gpu = np.linalg.norm(aref.poly_grad(terms, p_gpu.reshape(-1, 3)), axis=-1).reshape(hit.shape)
    on_zero_set = np.abs(f_gpu) / np.maximum(g_gpu, 1e-300) <= 0.5 * pixel_at(view, result.depth)
    tol = TUNNEL_TOL * R
    touch = aref.near_singular(entry, points.reshape(-1, 3), pixel.reshape(-1)).reshape(hit.shape)
    # behind the first root (inner pixels), or missed it (anywhere: a thin
    # feature lies entirely inside the silhouette band)
    candidates = hit & ~touch & (~gpu_hit | (inner & (result.depth > depth + tol)))
    stable = np.ones(hit.shape, bool)
    idx = np.nonzero(candidates)
    stable[idx] = _ray_stable(entry, terms, o[idx], d[idx], np.where(gpu_hit, t_gpu, np.inf)[idx], gpu_hit[idx],
                              tol)
    tunnelled = candidates & stable
    off_surface = ~on_zero_set
    if entry["mode"] == "SOLID":  # SOLID caps lie on the bound sphere
        on_cap = np.linalg.norm(p_gpu, axis=-1) >= R * (1 - 1e-3)
        off_surface &= ~(on_cap & (f_gpu < 0))
    false_hit = gpu_hit & ~hit & off_surface
    idx = np.nonzero(false_hit)
    fragile_hit = np.zeros(hit.shape, bool)
    fragile_hit[idx] = _hit_within_precision(entry, terms, o[idx], d[idx])
    false_hit &= ~fragile_hit
    grazing = gpu_hit & hit & (result.depth < depth - tol) & on_zero_set
    mismatch = ((gpu_hit != hit) & inner).mean()
    # pixels near singular points and curves of f (listed ones, and wherever
    # |grad f| < 1 % of its median over the surface seen, e.g. the heart's
    # equator) are left out of the depth and normal statistics: there the
    # root's condition number is unbounded for any finite precision. They still
    # count for tunnelling, false hits and the hit/miss mismatch.
    near_sing = aref.near_singular(entry, points.reshape(-1, 3), 3.0 * pixel.reshape(-1),
                                   point_dist=pixel.reshape(-1)).reshape(hit.shape)
    weak = np.ones(hit.shape, bool)
    if hit.any():
        weak[hit] = aref.singular_mask(terms, points[hit])
    regular = ~near_sing & ~weak
    both = gpu_hit & hit & regular & ~grazing & (band if entry.get("thin") else inner)
    derr = np.abs(result.depth - depth)[both] / R
    # normals: two-sided surfaces have no preferred side
    cosang = np.abs(np.sum(result.normal * normal, axis=-1))
    nerr = np.degrees(np.arccos(np.clip(cosang, -1.0, 1.0)))[both]
    return dict(
        tunnelled=int(tunnelled.sum()), fragile=int((candidates & ~stable).sum() + fragile_hit.sum()),
        false_hits=int(false_hit.sum()),
        grazing=int(grazing.sum()), mismatch=float(mismatch),
        depth_p99=p99(derr, f"depth ({entry['name']})", strict),
        normal_p99=p99(nerr, f"normals ({entry['name']})", strict),
        hit_fraction=float(hit.mean()), checked=int(both.sum()),
        band_hits=int((gpu_hit & hit & band).sum()),
        band_depth_p99=float(np.percentile(np.abs(result.depth - depth)[gpu_hit & hit & band & ~grazing] / R, 99))
        if (gpu_hit & hit & band & ~grazing).any() else 0.0,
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
