# SPDX-License-Identifier: GPL-3.0-or-later
"""Conservative bounding spheres of SDF subtrees, for culling.

A bound is a world-space sphere (centre, radius) that contains the whole
surface and solid of a subtree; ``None`` means unbounded (planes, or an
operation over an unbounded operand where no other operand bounds it).
Outside its sphere, the distance to the sphere is a lower bound of the
distance to the subtree, so map() may return it instead of evaluating the
subtree (see codegen).
"""
from __future__ import annotations

from typing import Optional

import numpy as np

from .ir import Algebraic, Custom, Fractal, Instance, Node, Operation, Primitive, Problem

Sphere = tuple[np.ndarray, float]


def local_radius(prim: Primitive) -> Optional[float]:
    """Radius about the local origin of a sphere holding the primitive."""
    s = prim.shape
    if s == "SPHERE":
        return abs(prim.radius)
    if s == "BOX":
        return float(np.linalg.norm(np.abs(prim.size)))
    if s == "TORUS":
        return abs(prim.radius) + abs(prim.minor_radius)
    if s == "CYLINDER":
        return float(np.hypot(prim.radius, 0.5 * prim.height))
    if s == "CAPSULE":
        return max(0.5 * abs(prim.height), abs(prim.radius))
    return None  # PLANE


def _placed(matrix: np.ndarray, radius: Optional[float]) -> Optional[Sphere]:
    if radius is None:
        return None
    m = np.asarray(matrix, dtype=np.float64)
    if not np.all(np.isfinite(m)):
        return None  # when in doubt, never cull (numpy 2's SVD raises on inf and nan)
    sigma_max = float(np.linalg.svd(m[:3, :3], compute_uv=False)[0])
    if not np.isfinite(sigma_max):
        return None
    return m[:3, 3].copy(), radius * sigma_max


def enclose(spheres: list[Sphere]) -> Sphere:
    """A sphere holding all of ``spheres`` (not the smallest: centred on the
    mean of the centres, grown to reach every sphere)."""
    centres = np.array([c for c, _ in spheres])
    radii = np.array([r for _, r in spheres])
    centre = centres.mean(axis=0)
    reach = np.linalg.norm(centres - centre, axis=1) + radii
    return centre, float(reach.max())


def _anisotropy(node: Node) -> Optional[float]:
    """Largest sigma_max / sigma_min over the leaves: how far below the true
    distance a leaf's field may lie. None under an algebraic leaf, whose
    field is not a distance bound at all."""
    if isinstance(node, Algebraic):
        return None
    if isinstance(node, (Primitive, Fractal, Custom, Instance)):
        lin = np.asarray(node.matrix, dtype=np.float64)[:3, :3]
        if not np.all(np.isfinite(lin)):
            return None
        sv = np.linalg.svd(lin, compute_uv=False)
        if not sv[-1] > 0.0:
            return None
        if isinstance(node, Instance):  # the placement's own ratio times the assembly's
            inner = [_anisotropy(c) for c in node.assembly.roots]
            return None if any(r is None for r in inner) else float(sv[0] / sv[-1]) * max(inner, default=1.0)
        return float(sv[0] / sv[-1])
    ratios = [_anisotropy(c) for c in node.children]
    return None if any(r is None for r in ratios) else max(ratios, default=1.0)


def modified_bound(inner: Sphere, mod, ratio: Optional[float] = 1.0) -> Optional[Sphere]:
    """The bounding sphere of a modified assembly, in its coordinates, from
    the assembly's (``inner``; ``ratio``: how far below the true distance
    its field may lie, _anisotropy)."""
    c, r = np.asarray(inner[0], dtype=np.float64), float(inner[1])
    if mod.kind == "DISPLACE":
        # the noise is below 2 amplitudes: the surface moves where the field is below
        # that, at most that times ratio beyond the assembly's
        return None if ratio is None else (c, r + 2.0 * abs(float(mod.amount)) * ratio)
    if mod.kind == "ROUND":
        return c, r + max(float(mod.amount), 0.0)
    if mod.kind == "SHELL":
        return c, r + 0.5 * abs(float(mod.amount))
    if mod.kind == "ELONGATE":
        return c, r + float(np.linalg.norm(np.asarray(mod.size, dtype=np.float64)))
    if mod.kind == "MIRROR":
        flip = np.where(np.asarray(mod.axes, dtype=bool), -1.0, 1.0)
        corners = [(c * s, r) for s in _sign_combinations(flip)]
        return enclose(corners)
    if mod.kind in ("TWIST", "BEND"):
        # both keep the distance from the warp's axis and the coordinate along it
        along = c[int(mod.axis)]
        across = float(np.hypot(*np.delete(c, int(mod.axis)))) + r
        centre = np.zeros(3)
        centre[int(mod.axis)] = along
        return centre, float(np.hypot(across, r))
    if mod.kind == "ARRAY":
        o = np.asarray(mod.offset, dtype=np.float64)
        return enclose([(c, r), (c + (int(mod.count) - 1) * o, r)])
    # RADIAL: every copy lies within the circle of the centre's distance from Z
    rho = float(np.hypot(c[0], c[1]))
    return np.array([0.0, 0.0, c[2]]), rho + r


def _sign_combinations(flip: np.ndarray) -> list[np.ndarray]:
    out = [np.ones(3)]
    for axis in range(3):
        if flip[axis] < 0.0:
            out += [s * np.where(np.arange(3) == axis, -1.0, 1.0) for s in out]
    return out


def bound(node: Node) -> Optional[Sphere]:
    """The bounding sphere of a subtree, or None where it has none."""
    if isinstance(node, Primitive):
        return _placed(node.matrix, local_radius(node))
    if isinstance(node, Algebraic):
        return _placed(node.matrix, abs(node.bound_radius))
    if isinstance(node, Fractal):
        return _placed(node.matrix, node.reach)
    if isinstance(node, Custom):
        return None  # user GLSL: its extent is unknown
    if isinstance(node, Instance):
        inner = assembly_bound(node.assembly)
        if inner is not None and node.modifier is not None:
            ratios = [_anisotropy(c) for c in node.assembly.roots]
            ratio = None if any(x is None for x in ratios) else max(ratios, default=1.0)
            inner = modified_bound(inner, node.modifier, ratio)
        if inner is None:
            return None
        m = np.asarray(node.matrix, dtype=np.float64)
        placed = _placed(m, inner[1])
        return None if placed is None else (m[:3, :3] @ inner[0] + m[:3, 3], placed[1])
    kids = [bound(c) for c in node.children]
    if not kids:
        return None
    if node.op in ("UNION", "META"):
        if any(k is None for k in kids):
            return None
        centre, radius = enclose(kids)
        if node.blend > 0.0:
            # a soft union lies at most k/4 below min(a, b) of its operands'
            # fields, and opMeta's fold -r log(sum exp(-d_i / r)) at most
            # r log n below min d_i; the fields are at least 1/ratio of the
            # true distances, so the surface reaches that much times ratio
            # beyond the operands'
            ratio = _anisotropy(node)
            if ratio is None:
                return None
            below = float(np.log(len(node.children))) if node.op == "META" else 0.25
            radius += below * node.blend * ratio
        return centre, radius
    # intersections lie inside every operand, differences inside the first;
    # their soft forms only ever lie inside the hard ones (smax >= max)
    candidates = kids if node.op == "INTERSECTION" else kids[:1]
    bounded = [k for k in candidates if k is not None]
    return min(bounded, key=lambda k: k[1]) if bounded else None


def assembly_bound(assembly) -> Optional[Sphere]:
    """The bounding sphere of an assembly's roots in its own coordinates
    (cached on the assembly: every instance asks)."""
    cached = getattr(assembly, "_bound", False)
    if cached is not False:
        return cached
    kids = [bound(c) for c in assembly.roots]
    out = None if not kids or any(k is None for k in kids) else enclose(kids)
    assembly._bound = out
    return out


# Largest magnitude a scene value may have: float32 (the GPU's floats) holds
# 3.4e38, and a distance computation squares lengths.
MAX_SCENE_VALUE = 1e18


def value_range_problem(prim: Primitive) -> Optional[Problem]:
    """A fatal problem where a primitive's transform or sizes are not finite
    or too large for the GPU's 32-bit floats, which would overflow to
    infinities; None when they are fine."""
    values = np.concatenate([np.ravel(prim.matrix), np.ravel(prim.size),
                             [prim.radius, prim.rounding, prim.minor_radius, prim.height]])
    largest = float(np.max(np.abs(values))) if np.all(np.isfinite(values)) else float("inf")
    if largest <= MAX_SCENE_VALUE:
        return None
    return Problem(prim.name, f"a transform or size of {largest:.3g} is too large for the GPU's 32-bit floats "
                              f"(at most {MAX_SCENE_VALUE:.0e}); it draws nothing", fatal=True)


def blend_problems(op: Operation) -> list[Problem]:
    """A warning where a soft operation's blend radius exceeds every
    operand's size: the blend then swallows its operands whole."""
    if op.blend <= 0.0:
        return []
    sizes = [b[1] * 2.0 for b in (bound(c) for c in op.children) if b is not None]
    if not sizes or op.blend <= max(sizes):
        return []
    return [Problem(op.name, f"blend radius {op.blend:.3g} is larger than its operands (the largest is "
                             f"{max(sizes):.3g} across): the blend swallows them; use a smaller Blend")]


def beyond_reach(roots: list[Node], eye: np.ndarray, max_distance: float) -> list[Problem]:
    """A warning for each root whose bound lies wholly beyond ``max_distance``
    of the camera at ``eye``: rays stop before it, so it is not drawn."""
    out = []
    for root in roots:
        b = bound(root)
        if b is None:
            continue
        gap = float(np.linalg.norm(np.asarray(b[0]) - np.asarray(eye))) - b[1]
        if gap > max_distance:
            out.append(Problem(root.name, f"lies {gap:.3g} units from the camera, beyond the max distance "
                                          f"({max_distance:.3g}): it is not drawn; raise Max Distance"))
    return out


def _thickness(prim: Primitive) -> Optional[float]:
    """The primitive's thinnest local extent (None for a plane)."""
    if prim.shape == "SPHERE":
        return 2.0 * abs(prim.radius)
    if prim.shape == "BOX":
        return 2.0 * float(np.min(np.abs(prim.size)))
    if prim.shape == "TORUS":
        return 2.0 * abs(prim.minor_radius)
    if prim.shape == "CYLINDER":
        return min(2.0 * abs(prim.radius), abs(prim.height))
    if prim.shape == "CAPSULE":
        return 2.0 * abs(prim.radius)
    return None


def thin_leaves(roots: list[Node], size: float) -> list[tuple[str, float]]:
    """The primitives thinner than ``size`` in the world (their thinnest
    local extent times their placement's smallest singular value), with
    that thickness: what a grid of that spacing may lose (Convert to Mesh
    names them)."""
    from .ir import affine_inverse_and_scale, flattened

    out = []
    todo = [flattened(r) for r in roots]
    while todo:
        n = todo.pop()
        if isinstance(n, Operation):
            todo += n.children
        elif isinstance(n, Instance):  # a modified assembly: its own leaves, placed
            todo += [_placed_in(c, n.matrix) for c in n.assembly.roots]
        elif isinstance(n, Primitive):
            t = _thickness(n)
            if t is not None:
                t *= affine_inverse_and_scale(n.matrix)[1]
                if t < size:
                    out.append((n.name, t))
    return sorted(out)


def _placed_in(node: Node, m: np.ndarray) -> Node:
    from .ir import transformed

    return transformed(node, m)
