# SPDX-License-Identifier: GPL-3.0-or-later
"""Independent float64 numpy reference ("oracle") for the SDF renderer tests.

Everything here is derived from the exact geometry of each shape; nothing is
ported from the shader code.  All functions are vectorised over points shaped
``(..., 3)`` and work in float64.

Conventions
-----------
* Primitive functions ``sphere``, ``box``, ``torus``, ``cylinder``, ``capsule``
  and ``plane`` take object-local points and return ``(d, grad)``: the signed
  distance (negative inside) and its analytic gradient, the unit outward
  normal (a fixed, documented choice is made where it is undefined).
* A world field of a primitive with 4x4 affine matrix ``M`` (linear part
  ``L``) is ``f(p) = c * d_local(M^-1 p)`` with ``c`` the smallest singular
  value of ``L``.  This is exact for rotation + uniform scale and a
  1-Lipschitz lower bound otherwise.  Its gradient is ``c * L^-T grad_local``
  (unit for similarity transforms, not in general).
* CSG: union = min, intersection = max, difference = max(a, -b, ...), folded
  left; with blend ``k > 0`` the quadratic soft-min: min(a, b) outside the
  band |a - b| < k, inside it the C1 quadratic (a + b)/2 - k/4 - (a - b)^2/(4k).
* Primitive distances are closed forms, held to an independent method (the
  distance to parametric surface patches, ``surface_patches.py``) at 1e-9 by
  ``test_references.py``.
* Scene nodes: :class:`Prim` / :class:`Op` or equivalent dicts
  (``{'kind':..., 'params':..., 'matrix':...}`` / ``{'op':..., 'blend':...,
  'children': [...]}``).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

_EZ = np.array([0.0, 0.0, 1.0])


# ----------------------------------------------------------------- helpers
def _pts(p):
    return np.asarray(p, dtype=np.float64)


def _unit(v, fallback):
    """Normalise along the last axis; zero-length vectors become `fallback`."""
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    ok = n > 0.0
    fb = np.broadcast_to(np.asarray(fallback, dtype=np.float64), v.shape)
    return np.where(ok, v / np.where(ok, n, 1.0), fb)


def _sgn(x):
    """Sign with sign(0) = +1 (picks a side on symmetry planes)."""
    return np.where(x >= 0.0, 1.0, -1.0)


def _radial(p):
    """Unit vector (x, y, 0)/rho away from the Z axis; +X on the axis."""
    v = np.concatenate([p[..., :2], np.zeros_like(p[..., :1])], axis=-1)
    return _unit(v, (1.0, 0.0, 0.0))


def _combine2(ca, ua, cb, ub):
    """ca * ua + cb * ub for scalar fields ca, cb and vector fields ua, ub."""
    return ca[..., None] * ua + cb[..., None] * ub


# -------------------------------------------------------------- primitives
def sphere(p, radius):
    """Sphere of `radius` at the origin. Returns (d, unit normal); +Z at 0."""
    p = _pts(p)
    return np.linalg.norm(p, axis=-1) - radius, _unit(p, _EZ)


def box(p, size, rounding=0.0):
    """Box with half extents `size` (3,) whose edges are rounded by radius
    `rounding` (clamped to [0, min(size)]); outer half extents stay `size`.
    Exact inside and outside (offset of a convex box). Returns (d, grad)."""
    p = _pts(p)
    size = np.asarray(size, dtype=np.float64)
    r = float(np.clip(rounding, 0.0, size.min()))
    q = np.abs(p) - (size - r)
    qpos = np.maximum(q, 0.0)
    n = np.linalg.norm(qpos, axis=-1)
    d = n + np.minimum(q.max(axis=-1), 0.0) - r
    outside = n > 0.0
    g_out = qpos / np.where(outside, n, 1.0)[..., None]
    g_in = (np.arange(3) == np.argmax(q, axis=-1)[..., None]).astype(np.float64)
    return d, np.where(outside[..., None], g_out, g_in) * _sgn(p)


def torus(p, radius, minor_radius):
    """Torus around the Z axis, ring in the XY plane, major `radius` R, tube
    `minor_radius` r. Exact for R >= r (for R < r exact outside, a bound
    inside). On the core circle the normal is radial."""
    p = _pts(p)
    qx = np.hypot(p[..., 0], p[..., 1]) - radius
    qz = p[..., 2]
    ql = np.hypot(qx, qz)
    ok = ql > 0.0
    cx = np.where(ok, qx / np.where(ok, ql, 1.0), 1.0)
    cz = np.where(ok, qz / np.where(ok, ql, 1.0), 0.0)
    return ql - minor_radius, _combine2(cx, _radial(p), cz, np.broadcast_to(_EZ, p.shape))


def cylinder(p, radius, height):
    """Capped cylinder, axis Z, centred, FULL height `height`. Exact."""
    p = _pts(p)
    a = np.hypot(p[..., 0], p[..., 1]) - radius
    b = np.abs(p[..., 2]) - 0.5 * height
    pa, pb = np.maximum(a, 0.0), np.maximum(b, 0.0)
    n = np.hypot(pa, pb)
    d = np.minimum(np.maximum(a, b), 0.0) + n
    out = n > 0.0
    ca = np.where(out, pa / np.where(out, n, 1.0), (a >= b).astype(np.float64))
    cb = np.where(out, pb / np.where(out, n, 1.0), (a < b).astype(np.float64))
    return d, _combine2(ca, _radial(p), cb * _sgn(p[..., 2]), np.broadcast_to(_EZ, p.shape))


def capsule(p, radius, height):
    """Capsule, axis Z, centred, `height` = total tip-to-tip length; the cap
    centres are at z = +-max(height/2 - radius, 0). Exact. On the axis
    segment the normal is radial (+X where undefined)."""
    p = _pts(p)
    a = max(0.5 * height - radius, 0.0)
    v = p.copy()
    v[..., 2] = p[..., 2] - np.clip(p[..., 2], -a, a)
    return np.linalg.norm(v, axis=-1) - radius, np.where(
        (np.linalg.norm(v, axis=-1) > 0.0)[..., None], _unit(v, _EZ), _radial(p))


def plane(p):
    """Half-space z <= 0 (inside). Returns (z, +Z)."""
    p = _pts(p)
    return p[..., 2].copy(), np.broadcast_to(_EZ, p.shape).copy()


PRIMITIVES = {
    'SPHERE': (sphere, ('radius',)),
    'BOX': (box, ('size', 'rounding')),
    'TORUS': (torus, ('radius', 'minor_radius')),
    'CYLINDER': (cylinder, ('radius', 'height')),
    'CAPSULE': (capsule, ('radius', 'height')),
    'PLANE': (plane, ()),
}


def prim_local(kind, params, p):
    """Evaluate primitive `kind` (case-insensitive) with `params` dict at local
    points. Unknown param keys are ignored. Returns (d, grad)."""
    fn, names = PRIMITIVES[kind.upper()]
    return fn(p, **{k: params[k] for k in names if k in params})


# ------------------------------------------------------------- transforms
def apply_matrix(M, p):
    """Apply the 4x4 affine matrix M to points (..., 3)."""
    M = np.asarray(M, dtype=np.float64)
    return _pts(p) @ M[:3, :3].T + M[:3, 3]


def apply_inverse(M, p):
    """Apply M^-1 to points (..., 3)."""
    M = np.asarray(M, dtype=np.float64)
    return (_pts(p) - M[:3, 3]) @ np.linalg.inv(M[:3, :3]).T


def distance_scale(M):
    """Smallest singular value of the linear part of M (the factor c)."""
    return float(np.linalg.svd(np.asarray(M, dtype=np.float64)[:3, :3], compute_uv=False).min())


def uniform_scale(M, rtol=1e-9):
    """Uniform scale s of a similarity M; raises ValueError otherwise."""
    sv = np.linalg.svd(np.asarray(M, dtype=np.float64)[:3, :3], compute_uv=False)
    if sv.max() - sv.min() > rtol * sv.max():
        raise ValueError(f'matrix is not a uniform scale (singular values {sv})')
    return float(sv.mean())


def prim_eval(kind, params, M, p):
    """World field c * d_local(M^-1 p) and its gradient c * L^-T grad_local."""
    M = np.asarray(M, dtype=np.float64)
    d, g = prim_local(kind, params, apply_inverse(M, p))
    c = distance_scale(M)
    return c * d, c * (g @ np.linalg.inv(M[:3, :3]))  # row form of L^-T g


def world_sdf(kind, params, M, p):
    """Exact world distance and unit normal for a rigid + uniform-scale M:
    s * d_local(M^-1 p), R @ grad_local. Raises for non-uniform scale."""
    uniform_scale(M)
    return prim_eval(kind, params, M, p)


# -------------------------------------------------------------------- CSG
def smin(a, ga, b, gb, k=0.0):
    """Quadratic soft-min of fields a, b with gradients ga, gb (..., 3).
    k <= 0: hard min (gradient of the selected operand, a on ties).
    Returns (value, gradient).

    Derived as the blend that the paper's Figure 2a describes: min(a, b)
    where |a - b| >= k, and inside the band the quadratic in a and b that
    meets it with matching value and slope on both edges of the band,
    (a + b) / 2 - k / 4 - (a - b)^2 / (4 k)."""
    a, b = np.asarray(a, np.float64), np.asarray(b, np.float64)
    if k <= 0.0:
        sel = a <= b
        return np.where(sel, a, b), np.where(sel[..., None], ga, gb)
    band = np.abs(a - b) < k
    blend = 0.5 * (a + b) - 0.25 * k - (a - b) ** 2 / (4.0 * k)
    wb = np.where(band, 0.5 + (a - b) / (2.0 * k), (b < a).astype(np.float64))  # d blend / d b
    return np.where(band, blend, np.minimum(a, b)), _combine2(1.0 - wb, ga, wb, gb)


def smax(a, ga, b, gb, k=0.0):
    """Soft-max = -smin(-a, -b); hard max (a on ties) for k <= 0."""
    d, g = smin(-np.asarray(a), -np.asarray(ga), -np.asarray(b), -np.asarray(gb), k)
    return -d, -g


def sdiff(a, ga, b, gb, k=0.0):
    """Smooth difference a minus b = smax(a, -b)."""
    return smax(a, ga, -np.asarray(b), -np.asarray(gb), k)


@dataclass
class Prim:
    """Primitive leaf: kind in PRIMITIVES, params dict, 4x4 world matrix,
    colour (None: inherited)."""
    kind: str
    params: dict = field(default_factory=dict)
    matrix: np.ndarray = field(default_factory=lambda: np.eye(4))
    color: tuple | None = None
    specular: float | None = None
    roughness: float | None = None


@dataclass
class Op:
    """CSG node: op in UNION / INTERSECTION / DIFFERENCE / META, blend (or
    field) radius k."""
    op: str
    children: list = field(default_factory=list)
    blend: float = 0.0
    color: tuple | None = None
    specular: float | None = None
    roughness: float | None = None


@dataclass
class Implicit:
    """An algebraic operand as a field: terms (algebraic_reference's sparse
    form) in local coordinates, bound radius R, mode, 4x4 world matrix. Its
    documented field is f / |grad f| inside the bound sphere and the distance
    to the sphere outside (SOLID: the larger of the two), scaled by the
    matrix's smallest singular value, as every other operand."""
    terms: list
    R: float
    mode: str = 'SOLID'
    matrix: np.ndarray = field(default_factory=lambda: np.eye(4))

    def field(self, p):
        import algebraic_reference as aref
        M = np.asarray(self.matrix, dtype=np.float64)
        q = apply_inverse(M, p)
        f, g = aref.poly_eval(self.terms, q), aref.poly_grad(self.terms, q)
        ball, est = np.linalg.norm(q, axis=-1) - self.R, f / np.maximum(np.linalg.norm(g, axis=-1), 1e-300)
        d = np.maximum(est, ball) if self.mode == 'SOLID' else np.where(ball > 0, ball, est)
        return distance_scale(M) * d

    def eval(self, p):
        """The field and its gradient (central differences in float64)."""
        p = _pts(p)
        h = 1e-6 * (1.0 + np.abs(p).max())
        grad = np.stack([(self.field(p + h * e) - self.field(p - h * e)) / (2 * h) for e in np.eye(3)], -1)
        return self.field(p), grad


_OPS = {'UNION': smin, 'INTERSECTION': smax, 'INTERSECT': smax,
        'DIFFERENCE': sdiff, 'SUBTRACT': sdiff, 'SUBTRACTION': sdiff}


def _node(n):
    if isinstance(n, dict):
        if 'op' in n:
            return Op(n['op'], list(n.get('children', [])), float(n.get('blend', 0.0)))
        return Prim(n['kind'], dict(n.get('params', {})), n.get('matrix', np.eye(4)))
    return n


def meta(values, grads, r):
    """Meta-surface of fields (n, ...) with gradients (n, ..., 3): Blinn's
    blobby sum, each operand's field exp(-d / r), with the surface where the
    sum is 1, written in distance units: F = -r ln sum_i exp(-d_i / r), the
    n-ary sum in one go (scaled by the smallest term so nothing underflows).
    Its gradient is the kernel-weighted mean of the operands' gradients.
    r <= 0: the hard union."""
    values = np.asarray(values, np.float64)
    if r <= 0.0:
        i = np.argmin(values, axis=0)
        return np.take_along_axis(values, i[None], 0)[0], np.take_along_axis(grads, i[None, ..., None], 0)[0]
    m = values.min(axis=0)
    w = np.exp(-(values - m) / r)
    total = w.sum(axis=0)
    return m - r * np.log(total), np.sum((w / total)[..., None] * grads, axis=0)


def _eval(node, p):
    node = _node(node)
    if isinstance(node, Prim):
        return prim_eval(node.kind, node.params, node.matrix, p)
    if isinstance(node, Implicit):
        return node.eval(p)
    if not node.children:
        raise ValueError('Op without children')
    if node.op.upper() == 'META':
        parts = [_eval(c, p) for c in node.children]
        return meta(np.stack([d for d, _ in parts]), np.stack([g for _, g in parts]), float(node.blend))
    combine = _OPS[node.op.upper()]
    d, g = _eval(node.children[0], p)
    for child in node.children[1:]:  # fold left
        dc, gc = _eval(child, p)
        d, g = combine(d, g, dc, gc, float(node.blend))
    return d, g


def scene_eval(node, p):
    """World-space field value (1-Lipschitz bound, exact where the pieces are)
    and its gradient (not normalised) at points (..., 3)."""
    p = _pts(p)
    d, g = _eval(node, p.reshape(-1, 3))
    return d.reshape(p.shape[:-1]), g.reshape(p.shape)


# -------------------------------------------------------------- ray oracle
def ball_union(node):
    """(centres (K,3), radii (K,)) where ``node`` is a hard union of
    spheres placed by translations and uniform scales; else None."""
    if not (isinstance(node, Op) and node.op == "UNION" and node.blend == 0.0 and node.children and
            all(isinstance(c, Prim) and c.kind == "SPHERE" for c in node.children)):
        return None
    centres, radii = [], []
    for c in node.children:
        m = np.asarray(c.matrix, dtype=np.float64)
        lin = m[:3, :3]
        k = np.cbrt(abs(np.linalg.det(lin)))
        if not np.allclose(lin @ lin.T, k * k * np.eye(3), rtol=1e-9, atol=1e-12):
            return None
        centres.append(m[:3, 3])
        radii.append(k * c.params["radius"])
    return np.array(centres), np.array(radii)


def trace_balls(centres, radii, origins, dirs, t_max):
    """The first hit of unit rays on a union of balls, by each ball's exact
    roots (t^2 + 2 b t + c = 0): (hit, t, point, normal) as trace returns
    them; rays starting inside hit at t = 0."""
    o = _pts(origins).reshape(-1, 3)
    v = _pts(dirs).reshape(-1, 3)
    t = np.full(len(o), np.inf)
    normal = np.full((len(o), 3), np.nan)
    for s in range(0, len(centres), 64):
        oc = o[:, None, :] - centres[None, s:s + 64]
        b = np.einsum("nki,ni->nk", oc, v)
        c = np.einsum("nki,nki->nk", oc, oc) - radii[None, s:s + 64] ** 2
        disc = b * b - c
        root = np.sqrt(np.maximum(disc, 0.0))
        near = np.where(c <= 0.0, 0.0, -b - root)  # inside: at once
        near = np.where((disc >= 0.0) & (near >= 0.0), near, np.inf)
        k = np.argmin(near, axis=1)
        tk = near[np.arange(len(o)), k]
        better = tk < t
        t[better] = tk[better]
        p = o[better] + tk[better, None] * v[better]
        normal[better] = _unit(p - centres[s + k[better]], _EZ)
    hit = t <= t_max
    t = np.where(hit, t, np.inf)
    point = np.where(hit[:, None], o + np.where(hit, t, 0.0)[:, None] * v, np.nan)
    normal[~hit] = np.nan
    return hit, t, point, normal


def trace(node, origins, dirs, t_max, *, scale=1.0, max_iter=5000,
          eps_rel=1e-9, min_step_rel=1e-5, cap_tol_rel=1e-7, bisect_iter=64):
    """Sphere-trace the scene along unit rays and refine the first root.

    Returns (hit (N,), t (N,), point (N,3), normal (N,3)); misses get t = inf
    and NaN point/normal. Rays starting inside (field < 0) hit at t = 0.
    Steps are max(d, min_step_rel*scale); a sign change is bisected, a ray with
    0 <= d < eps_rel*scale probes forward (doubling) for a sign change and is a
    (tangent) hit if none is found. Rays still active after max_iter are hits
    if d < cap_tol_rel*scale. Features thinner than min_step may be skipped.
    Bracketed roots are accurate to ~1e-15*t; tangent hits (no sign change,
    including rays leaving from a surface point) only to ~sqrt(2*R*eps).

    A hard union's first root is the nearest of its members' first roots
    (the union of the solids is entered where the first of them is), so
    its members are traced one by one: each step evaluates one member, not
    all of them (a 49-member union at 128x96 took 24 s traced whole)."""
    top = _node(node)
    if isinstance(top, Op) and top.op.upper() == "UNION" and not top.blend and len(top.children) > 1:
        parts = [trace(c, origins, dirs, t_max, scale=scale, max_iter=max_iter, eps_rel=eps_rel,
                       min_step_rel=min_step_rel, cap_tol_rel=cap_tol_rel, bisect_iter=bisect_iter)
                 for c in top.children]
        first = np.argmin(np.stack([p[1] for p in parts]), axis=0)  # the first member on a tie, as min keeps it
        out = []
        for k in range(4):  # hit, t, point, normal of the nearest member
            stacked = np.stack([p[k] for p in parts])
            at = first[None] if stacked.ndim == first.ndim + 1 else first[None, ..., None]
            out.append(np.take_along_axis(stacked, at, 0)[0])
        return tuple(out)
    o = _pts(origins).reshape(-1, 3)
    v = _pts(dirs).reshape(-1, 3)
    n = len(o)
    eps, min_step = eps_rel * scale, min_step_rel * scale
    f = lambda idx, t: scene_eval(node, o[idx] + t[:, None] * v[idx])[0]  # noqa: E731
    t = np.zeros(n)
    t_prev = np.zeros(n)
    active = f(np.arange(n), t) >= 0.0
    hit = ~active                      # starts inside: hit at t = 0
    bracket = np.zeros(n, bool)
    near = np.zeros(n, bool)
    for _ in range(max_iter):
        idx = np.flatnonzero(active)
        if idx.size == 0:
            break
        d = f(idx, t[idx])
        neg, close = d < 0.0, (d >= 0.0) & (d < eps)
        escaped = ~neg & ~close & (t[idx] >= t_max)
        bracket[idx[neg]] = True
        near[idx[close]] = True
        active[idx[neg | close | escaped]] = False
        go = idx[~neg & ~close & ~escaped]
        t_prev[go] = t[go]
        t[go] = np.minimum(t[go] + np.maximum(d[~neg & ~close & ~escaped], min_step), t_max)
    idx = np.flatnonzero(active)       # iteration cap reached
    if idx.size:
        near[idx[f(idx, t[idx]) < cap_tol_rel * scale]] = True
    # near rays: look a little further for the sign change
    lo, hi = t_prev.copy(), t.copy()
    idx = np.flatnonzero(near)
    lo[idx] = t[idx]
    pending = idx.copy()
    delta = eps
    while pending.size and delta <= 1e-4 * scale:
        neg = f(pending, t[pending] + delta) < 0.0
        found = pending[neg]
        hi[found] = t[found] + delta
        bracket[found] = True
        pending = pending[~neg]
        lo[pending] = t[pending] + delta
        delta *= 2.0
    hit[pending] = True                # tangent hits: keep t
    idx = np.flatnonzero(bracket)
    for _ in range(bisect_iter):
        if idx.size == 0:
            break
        mid = 0.5 * (lo[idx] + hi[idx])
        inside = f(idx, mid) < 0.0
        hi[idx[inside]] = mid[inside]
        lo[idx[~inside]] = mid[~inside]
    t[idx] = 0.5 * (lo[idx] + hi[idx])
    hit[idx] = True
    hit &= t <= t_max
    t = np.where(hit, t, np.inf)
    point = np.where(hit[:, None], o + np.where(hit, t, 0.0)[:, None] * v, np.nan)
    normal = np.full((n, 3), np.nan)
    if hit.any():
        normal[hit] = _unit(scene_eval(node, point[hit])[1], _EZ)
    shape = _pts(origins).shape[:-1]
    return hit.reshape(shape), t.reshape(shape), point.reshape(shape + (3,)), normal.reshape(shape + (3,))


# ---------------------------------------------------------- surface samples
def _fibonacci_sphere(m):
    i = np.arange(m) + 0.5
    z = 1.0 - 2.0 * i / m
    phi = np.pi * (3.0 - np.sqrt(5.0)) * i
    s = np.sqrt(np.maximum(0.0, 1.0 - z * z))
    return np.stack([s * np.cos(phi), s * np.sin(phi), z], axis=-1)


def _count(length, h):
    return max(2, int(np.ceil(length / h)) + 1)


def _disk(radius, z, h):
    pts = [np.array([[0.0, 0.0, z]])]
    for rho in np.linspace(0.0, radius, _count(radius, h))[1:]:
        a = np.linspace(0.0, 2 * np.pi, _count(2 * np.pi * rho, h), endpoint=False)
        pts.append(np.stack([rho * np.cos(a), rho * np.sin(a), np.full_like(a, z)], -1))
    return np.concatenate(pts)


def _tube(radius, z0, z1, h):
    a = np.linspace(0.0, 2 * np.pi, _count(2 * np.pi * radius, h), endpoint=False)
    A, Z = np.meshgrid(a, np.linspace(z0, z1, _count(z1 - z0, h)))
    return np.stack([radius * np.cos(A), radius * np.sin(A), Z], -1).reshape(-1, 3)


def surface_samples(kind, params, M=None, n=20000):
    """About `n` (or more) points on the world surface M(local surface) of a
    primitive, for any affine M (non-uniform scale included). PLANE samples
    the square |x|, |y| <= params.get('extent', 10). min |p - sample| is then
    an upper bound (up to the sample spacing) of the true world distance."""
    kind = kind.upper()
    M = np.eye(4) if M is None else np.asarray(M, dtype=np.float64)
    if kind == 'SPHERE':
        pts = params['radius'] * _fibonacci_sphere(n)
    elif kind == 'BOX':  # faces, edge quarter-cylinders and corner octants
        import surface_patches
        s = np.asarray(params['size'], dtype=np.float64)
        h = np.sqrt(8.0 * (s[0] * s[1] + s[1] * s[2] + s[0] * s[2]) / n)
        pts = surface_patches.surface_points('BOX', params, h)
    elif kind == 'TORUS':
        R, r = params['radius'], params['minor_radius']
        nu = max(8, int(np.sqrt(n * R / max(r, 1e-12))))
        U, V = np.meshgrid(np.linspace(0, 2 * np.pi, nu, endpoint=False),
                           np.linspace(0, 2 * np.pi, max(8, n // nu), endpoint=False))
        pts = np.stack([(R + r * np.cos(V)) * np.cos(U), (R + r * np.cos(V)) * np.sin(U),
                        r * np.sin(V)], -1).reshape(-1, 3)
    elif kind == 'CYLINDER':
        R, H = params['radius'], 0.5 * params['height']
        h = np.sqrt((2 * np.pi * R * 2 * H + 2 * np.pi * R * R) / n)
        pts = np.concatenate([_tube(R, -H, H, h), _disk(R, -H, h), _disk(R, H, h)])
    elif kind == 'CAPSULE':
        r = params['radius']
        a = max(0.5 * params['height'] - r, 0.0)
        area = 4 * np.pi * r * r + 2 * np.pi * r * 2 * a
        cap = r * _fibonacci_sphere(max(16, int(n * 4 * np.pi * r * r / area)))
        cap[:, 2] += np.where(cap[:, 2] >= 0.0, a, -a)
        pts = np.concatenate([cap, _tube(r, -a, a, np.sqrt(area / n))]) if a > 0 else cap
    elif kind == 'PLANE':
        e = float(params.get('extent', 10.0))
        m = max(2, int(np.sqrt(n)))
        X, Y = np.meshgrid(np.linspace(-e, e, m), np.linspace(-e, e, m))
        pts = np.stack([X, Y, np.zeros_like(X)], -1).reshape(-1, 3)
    else:
        raise ValueError(f'unknown primitive kind {kind!r}')
    return apply_matrix(M, pts)


def min_sample_distance(points, samples, chunk=256):
    """min_j |points_i - samples_j| for points (N, 3), computed in chunks
    (of 256 points: 60,000 samples make 123 MB rows, which stay in cache
    far better than 2,048 points' 1 GB; 3,000 points took 0.7 s, not 5.6)."""
    p = _pts(points).reshape(-1, 3)
    s = _pts(samples).reshape(-1, 3)
    out = np.empty(len(p))
    for i in range(0, len(p), chunk):
        q = p[i:i + chunk]
        d2 = (q * q).sum(1)[:, None] - 2.0 * q @ s.T + (s * s).sum(1)[None, :]
        out[i:i + chunk] = np.sqrt(np.maximum(d2.min(axis=1), 0.0))
    return out.reshape(_pts(points).shape[:-1])



def distance_to_triangles(points, vertices, triangles, reach=None):
    """Distance from each point (N, 3) to the nearest triangle of a mesh,
    by the triangle's regions (Ericson, Real-Time Collision Detection
    5.1.5): the plane's foot where it lies inside, else the nearest edge
    point. With ``reach``, only triangles whose centroid lies within it of
    the point (per axis) are tried, inf where none does."""
    p = _pts(points).reshape(-1, 3)
    v = np.asarray(vertices, dtype=np.float64)
    t = np.asarray(triangles)
    a, b, c = v[t[:, 0]], v[t[:, 1]], v[t[:, 2]]
    centroid = (a + b + c) / 3.0
    best = np.full(len(p), np.inf)
    rows = [np.arange(len(p))] if reach is None else [np.array([i]) for i in range(len(p))]
    for r in rows:
        near = np.arange(len(a)) if reach is None else np.flatnonzero(np.all(np.abs(centroid - p[r[0]]) < reach, axis=1))
        P = p[r][:, None]
        for s in range(0, len(near), 512 if reach is None else 8192):
            pick = near[s:s + (512 if reach is None else 8192)]
            A, B, C = a[None, pick], b[None, pick], c[None, pick]
            n = np.cross(B - A, C - A)
            nn = np.maximum(np.einsum("...i,...i", n, n), 1e-300)
            h = np.einsum("...i,...i", P - A, n) / nn
            foot = P - h[..., None] * n

            def left(u, w):
                return np.einsum("...i,...i", np.cross(w - u, foot - u), n) >= 0

            d = np.where(left(A, B) & left(B, C) & left(C, A), np.abs(h) * np.sqrt(nn), np.inf)
            for u, w in ((A, B), (B, C), (C, A)):
                e = w - u
                k = np.clip(np.einsum("...i,...i", P - u, e) / np.maximum(np.einsum("...i,...i", e, e), 1e-300), 0, 1)
                d = np.minimum(d, np.linalg.norm(P - (u + k[..., None] * e), axis=-1))
            best[r] = np.minimum(best[r], d.min(axis=1))
    return best


def vertex_fans(triangles, n: int) -> np.ndarray:
    """For each vertex, how many separate fans of triangles meet there (1
    everywhere on a 2-manifold: the triangles around a vertex close into one
    disk)."""
    nxt: dict[int, dict[int, int]] = {}
    for a, b, c in np.asarray(triangles).tolist():
        for v, x, y in ((a, b, c), (b, c, a), (c, a, b)):
            nxt.setdefault(v, {})[x] = y
    fans = np.zeros(n, dtype=np.int64)
    for v, ring in nxt.items():
        left = set(ring)
        while left:
            x = start = left.pop()
            fans[v] += 1
            while ring.get(x) is not None and ring[x] != start and ring[x] in left:
                x = ring[x]
                left.discard(x)
    return fans


# ------------------------------------------------------------------ camera
def _cam_frame(cam_matrix_world):
    M = np.asarray(cam_matrix_world, dtype=np.float64)
    R = M[:3, :3] / np.linalg.norm(M[:3, :3], axis=0)  # drop object scale
    return R, M[:3, 3]


def camera_rays(cam_matrix_world, width, height, type='PERSP', lens_mm=50.0,
                sensor_width=36.0, sensor_height=24.0, sensor_fit='AUTO',
                shift_x=0.0, shift_y=0.0, ortho_scale=7.314, clip_start=0.1,
                persp_origin='CAMERA', pixel_aspect=(1.0, 1.0)):
    """Rays through pixel centres, (origins, unit dirs) each (height, width, 3);
    row 0 = top, column 0 = left. Camera looks down local -Z, +Y up, +X right.
    The fit picks the fitted image dimension F (AUTO: the larger one, sensor
    size sensor_width; HORIZONTAL: width / sensor_width; VERTICAL: height /
    sensor_height). Perspective: F spans sensor/lens_mm at unit distance;
    ORTHO: F spans ortho_scale, origins on the camera plane z = -clip_start.
    Shifts are in units of F. persp_origin 'CLIP' moves perspective origins
    along each ray to the plane z = -clip_start (default: camera position).
    pixel_aspect (x, y): non-square pixels; the image-plane height of a row is
    y/x of a column's width, and the AUTO fit compares x*width with y*height."""
    R, pos = _cam_frame(cam_matrix_world)
    fit = sensor_fit.upper()
    sensor = sensor_height if fit == 'VERTICAL' else sensor_width
    ax, ay = pixel_aspect
    ycor = ay / ax  # a pixel is ycor times as tall as it is wide, in the image plane
    if fit == 'AUTO':
        fit = 'HORIZONTAL' if ax * width >= ay * height else 'VERTICAL'
    view = float(width) if fit == 'HORIZONTAL' else ycor * height
    pix = (ortho_scale if type.upper() == 'ORTHO' else sensor / lens_mm) / view
    x = (np.arange(width) + 0.5 - 0.5 * width + shift_x * view) * pix
    y = ((0.5 * height - (np.arange(height) + 0.5)) * ycor + shift_y * view) * pix
    X, Y = np.meshgrid(x, y)
    if type.upper() == 'ORTHO':
        local = np.stack([X, Y, np.full_like(X, -clip_start)], -1)
        return local @ R.T + pos, np.broadcast_to(-R[:, 2], X.shape + (3,)).copy()
    local = np.stack([X, Y, -np.ones_like(X)], -1)
    length = np.linalg.norm(local, axis=-1, keepdims=True)
    dirs = (local / length) @ R.T
    origins = np.broadcast_to(pos, dirs.shape).copy()
    if persp_origin.upper() == 'CLIP':
        origins = origins + dirs * (clip_start * length)
    return origins, dirs


def planar_depth(cam_matrix_world, points):
    """Depth along the camera's forward axis (-Z): dot(p - cam_pos, forward)."""
    R, pos = _cam_frame(cam_matrix_world)
    return (_pts(points) - pos) @ (-R[:, 2])


# ------------------------------------------------------------ small helpers
def angle_deg(n1, n2):
    """Angle in degrees between vectors (normalised here), via atan2."""
    a = _unit(_pts(n1), _EZ)
    b = _unit(_pts(n2), _EZ)
    c = np.linalg.norm(np.cross(a, b), axis=-1)
    return np.degrees(np.arctan2(c, np.clip((a * b).sum(-1), -1.0, 1.0)))


def srgb_oetf(linear):
    """IEC 61966-2-1 sRGB encoding of linear values (clipped to [0, 1])."""
    x = np.clip(_pts(linear), 0.0, 1.0)
    return np.where(x <= 0.0031308, 12.92 * x,
                    1.055 * np.power(x, 1.0 / 2.4) - 0.055)


# ------------------------------------------------------------- fractals
def mandelbulb_estimate(c: np.ndarray, power: float = 8.0, iterations: int = 12, bailout: float = 2.0) -> np.ndarray:
    """The bulb's distance estimate at local points c (N, 3), from its
    definition: z <- z^n + c with the triplex power (polar angle from the z
    axis and azimuth in the xy plane both times n, the radius to the n-th
    power), the derivative |z|' <- n |z|^(n-1) |z|' + 1, stopping once
    |z| > bailout; then 0.5 ln|z| |z| / |z|'. The power is taken with
    complex numbers, not with the angles: the polar angle's multiple from
    (z + i rho)^n (rho the distance from the z axis), the azimuth's from
    ((x + i y) / rho)^n, so this is another derivation than the shader's
    trigonometry."""
    c = np.atleast_2d(np.asarray(c, dtype=np.float64))
    z, dz = c.copy(), np.ones(len(c))
    for _ in range(iterations):
        r = np.linalg.norm(z, axis=1)
        going = r <= bailout
        if not going.any():
            break
        rho = np.hypot(z[:, 0], z[:, 1])
        meridian = (z[:, 2] + 1j * rho) ** power  # r^n (cos n theta + i sin n theta)
        # on the z axis the azimuth is 0, as atan2(0, 0) has it
        turn = np.where(rho > 0.0, (z[:, 0] + 1j * z[:, 1]) / np.where(rho > 0.0, rho, 1.0), 1.0 + 0j) ** power
        nxt = np.stack([meridian.imag * turn.real, meridian.imag * turn.imag, meridian.real], 1) + c
        dz = np.where(going, power * r ** (power - 1.0) * dz + 1.0, dz)
        z = np.where(going[:, None], nxt, z)
    r = np.maximum(np.linalg.norm(z, axis=1), 1e-30)
    return 0.5 * np.log(r) * r / dz


# ---------------------------------------------------------------- colour
CLAY = (0.72, 0.70, 0.66)


def _dependence(value, a, b):
    """How much of ``value(a, b)`` comes from b, as the share of its partial
    derivatives, |d/db| / (|d/da| + |d/db|), taken by central differences of
    the operation's own value: an operation's colour follows the operand
    its value depends on, derived from its definition rather than from a
    weight formula (the shader's)."""
    h = 1e-6 * (1.0 + np.abs(a) + np.abs(b))
    da = np.abs(value(a + h, b) - value(a - h, b))
    db = np.abs(value(a, b + h) - value(a, b - h))
    total = da + db
    return np.where(total > 0.0, db / np.where(total > 0.0, total, 1.0), 0.0)


# the surface of what sets nothing: the clay, Principled's IOR Level and roughness
CLAY_SURFACE = (*CLAY, 0.5, 0.5)


def scene_surface(node, p, inherited=CLAY_SURFACE):
    """The surface (r, g, b, specular, roughness) at points (N, 3): each
    value a leaf's own or the nearest ancestor's that sets it (else the
    clay's), carried through every operation with the weights of its value's
    dependence on each operand: selection for the hard ones, the soft
    minimum's partial derivatives for the soft ones (an intersection is
    -smin(-a, -b), a difference -smin(-a, b)), and the kernel weights of the
    n-ary blobby sum for META. Returns (field, surface)."""
    node = _node(node)
    own = np.array(inherited, np.float64)
    if getattr(node, "color", None) is not None:
        own[:3] = node.color
    for i, name in ((3, "specular"), (4, "roughness")):
        if getattr(node, name, None) is not None:
            own[i] = getattr(node, name)
    if not isinstance(node, Op):
        d = _eval(node, p)[0]
        return d, np.broadcast_to(own, d.shape + (5,))
    parts = [scene_surface(c, p, tuple(own)) for c in node.children]
    if node.op.upper() == "META" and node.blend > 0.0:
        # the blobby sum's dependence on each operand, by central differences of the n-ary value
        values = np.stack([d for d, _ in parts])
        r = float(node.blend)

        def meta(v):
            m = v.min(axis=0)
            return m - r * np.log(np.exp(-(v - m) / r).sum(axis=0))
        h = 1e-6 * (1.0 + np.abs(values))
        w = np.empty_like(values)
        for i in range(len(values)):
            up, down = values.copy(), values.copy()
            up[i] += h[i]
            down[i] -= h[i]
            w[i] = np.abs(meta(up) - meta(down)) / (2.0 * h[i])
        w /= w.sum(axis=0)
        return _eval(node, p)[0], np.sum(w[..., None] * np.stack([c for _, c in parts]), axis=0)
    d, col = parts[0]
    k = float(node.blend)
    for db, cb in parts[1:]:
        op = node.op.upper()
        op = op if op != "META" else "UNION"
        if k > 0.0:
            zero = np.zeros(np.shape(d) + (3,))
            wb = _dependence(lambda x, y: _OPS[op](x, zero, y, zero, k)[0], d, db)
        elif op == "UNION":  # hard: the operand the value is, the first on ties
            wb = (db < d).astype(np.float64)
        elif op == "INTERSECTION":
            wb = (db > d).astype(np.float64)
        else:
            wb = (-db > d).astype(np.float64)
        col = (1.0 - wb)[..., None] * col + wb[..., None] * cb
        d = _OPS[op](d, np.zeros(d.shape + (3,)), db, np.zeros(d.shape + (3,)), k)[0]
    return d, col


def scene_color(node, p, inherited=CLAY):
    """The albedo at points (N, 3) (scene_surface's first three values).
    Returns (field, colour)."""
    d, surface = scene_surface(node, p, (*inherited, *CLAY_SURFACE[3:]))
    return d, surface[..., :3]
