# SPDX-License-Identifier: GPL-3.0-or-later
"""Dual contouring of a sampled distance bound into a triangle mesh.

The field is sampled on a grid of nodes; every grid edge whose ends differ
in sign crosses the surface once (as far as the grid resolves it). The
crossing is placed by regula falsi on the field itself, and the field's
gradient there (central differences of the same field) is the surface
normal. Each cell holding crossings gets one vertex, the minimiser of the
quadratic error sum_i (n_i . (x - p_i))^2 over its crossings (Ju et al.,
"Dual Contouring of Hermite Data", SIGGRAPH 2002), pulled towards the mean
crossing where the normals leave directions free, and clamped into the
cell grown by half a voxel (CLAMP_SLACK), so no triangle strays far from
the cells it joins. Every crossing edge becomes
a quad of the four cells around it, wound so the surface faces outwards
(towards larger field values), and split along the diagonal whose midpoint
the field puts nearer the surface. Sharp edges and corners survive where the
normals on either side differ: the minimiser sits on the crease.


A cell holding several sheets of the surface (features about a voxel
apart) gets a vertex for each, the sheets told apart by its faces' sign
patterns (_component_table), so the mesh stays a 2-manifold there.

Pure numpy: the field is any callable from (N, 3) float64 points to (N,)
values (the GPU probe of the generated program in the product, float64
references in the tests).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Generator, Iterator

import numpy as np

from . import simplify

Field = Callable[[np.ndarray], np.ndarray]

# bytes a sampled node costs while its chunk is meshed (indices, samples,
# signs, edge masks; the field's own copies aside), a brick in the first
# pass, and a brick near the surface for the crossings and vertices it
# leaves (measured with tracemalloc, tools/bench_mesh.py): grids beyond what
# a machine holds are refused (mesh_grid's memory_limit)
BYTES_PER_NODE = 140
BYTES_PER_BRICK = 100
BYTES_PER_NEAR_BRICK = 40_000
CHUNK_NODES = 1 << 21  # nodes sampled at once
DEFAULT_MEMORY_LIMIT = 4 << 30
# weight of the mean crossing against the planes (relative to one plane):
# small enough to leave a crease where two planes meet, large enough to fix
# the directions the planes leave free
MASS_WEIGHT = 0.01
CROSSING_STEPS = 3  # regula falsi steps on each crossing edge
BRICK = 8  # cells along a brick's edge: the grid is sampled brick by brick near the surface
# how far (in voxels) a vertex may leave its cell: a crease that crosses a
# cell none of whose edges change sign has no vertex there, and its
# neighbours' vertices must reach it; clamped to the cells themselves, the
# turned box of tests/core/test_mesher.py lost 0.28 voxels along its edges
# (p99), at half a voxel 0.033 (no further gain beyond)
CLAMP_SLACK = 0.5


def _edge_corners(e: int) -> tuple[int, int]:
    """The corners (dx + 2 dy + 4 dz) of a cell's edge e = 4 axis + o1 + 2 o2,
    o1 and o2 its offsets along the next two axes."""
    ax, o1, o2 = e // 4, e % 2, (e // 2) % 2
    c = [0, 0, 0]
    c[(ax + 1) % 3], c[(ax + 2) % 3] = o1, o2
    lo = c[0] + 2 * c[1] + 4 * c[2]
    return lo, lo + (1 << ax)


def _root(parent: dict, e: int) -> int:
    """The root of e in a union-find forest held as a parent map."""
    while parent[e] != e:
        e = parent[e]
    return e


def _component_table(split: bool = False) -> np.ndarray:
    """For each of the 256 inside/outside patterns of a cell's corners, the
    surface sheet (0..3) each crossing edge belongs to, -1 where the edge
    does not cross. Two crossings on a face of the cell bound one sheet; on
    a face with four (its inside corners diagonal), each inside corner's
    two edges pair up, so the rule depends on the face alone and the two
    cells sharing a face agree: each sheet gets its own vertex, and the
    mesh stays manifold where sheets come within a cell of each other."""
    table = -np.ones((256, 12), dtype=np.int8)
    for config in range(256):
        inside = [(config >> c) & 1 for c in range(8)]
        crossing = [e for e in range(12) if inside[_edge_corners(e)[0]] != inside[_edge_corners(e)[1]]]
        parent = {e: e for e in crossing}

        def find(e):
            return _root(parent, e)

        steps = []  # (face, edge, edge): the sheet's boundary passes from one edge to the other on that face
        for axis in range(3):
            for side in (0, 1):
                corners = [c for c in range(8) if (c >> axis) & 1 == side]
                edges = [e for e in crossing if all(((c >> axis) & 1) == side for c in _edge_corners(e))]
                if len(edges) == 2:
                    steps.append((2 * axis + side, edges[0], edges[1]))
                elif len(edges) == 4:
                    for c in corners:
                        if inside[c]:
                            pair = [e for e in edges if c in _edge_corners(e)]
                            steps.append((2 * axis + side, pair[0], pair[1]))
        for _, a, b in steps:
            parent[find(a)] = find(b)
        # (split) a sheet whose boundary crosses one face twice is cut in two
        # between the crossings, each part a vertex (see _double_faces)
        for root in sorted({find(e) for e in crossing}) if split else ():
            mine = [st for st in steps if find(st[1]) == root]
            per_face = [sum(1 for st in mine if st[0] == face) for face in range(6)]
            if 2 not in per_face:
                continue
            twice = per_face.index(2)
            part = {e: e for e in crossing if find(e) == root}

            def find_part(e):
                return _root(part, e)
            for face, a, b in mine:
                if face != twice:
                    part[find_part(a)] = find_part(b)
            for e in part:
                parent[e] = find_part(e)
        roots = sorted({find(e) for e in crossing})
        for e in crossing:
            table[config, e] = roots.index(find(e))
    return table


def _double_faces() -> np.ndarray:
    """For each corner pattern, the face (2 axis + side) that one sheet's
    boundary crosses twice, or -1. Where the cells on both sides of that face
    have such a sheet, each sheet's vertex would meet the other's along an
    edge of four triangles; both are cut in two there instead
    (_component_table(split=True)). The two cells cut alike, since their
    boundaries run the face's two crossings in opposite directions, so each
    part meets one part across the face, along an edge of two triangles."""
    out = -np.ones(256, dtype=np.int8)
    for config in range(256):
        for sheet in range(4):
            edges = set(np.flatnonzero(_COMPONENT[config] == sheet).tolist())
            for axis in range(3):
                for side in (0, 1):
                    on = [e for e in range(12) if all(((c >> axis) & 1) == side for c in _edge_corners(e))]
                    if edges.issuperset(on):
                        out[config] = 2 * axis + side
    return out


_COMPONENT = _component_table()
_SPLIT = _component_table(split=True)
_DOUBLE_FACE = _double_faces()


class MeshError(ValueError):
    """A grid that cannot be meshed (too large, empty bounds)."""


@dataclass
class Mesh:
    vertices: np.ndarray  # (V, 3) float64
    triangles: np.ndarray  # (T, 3) int64, counter-clockwise seen from outside
    stats: dict = field(default_factory=dict)
    colors: np.ndarray | None = None  # (V, 3) linear RGB albedo, or None
    shading: np.ndarray | None = None  # (V, 2) specular and roughness, or None
    thin: list = field(default_factory=list)  # (name, thickness) of parts thinner than a voxel

    def warnings(self) -> list[str]:
        """What the mesh does not hold as the field does, one line each."""
        out = [f"'{name}' is {t:.3g} thick, thinner than the voxel size {self.stats.get('voxel', 0.0):.3g}: the mesh "
               "may lose or thicken it" for name, t in self.thin]
        n = self.stats.get("non_manifold_edges", 0)
        if n:
            out.append(f"{n} edge{'s join' if n > 1 else ' joins'} more than two triangles: features about a voxel "
                       "thin meet there (a smaller voxel separates them)")
        n = self.stats.get("open_edges", 0)
        if n:
            out.append(f"{n} edge{'s are' if n > 1 else ' is'} open")
        return out

    def edge_use(self) -> np.ndarray:
        """How many triangles use each undirected edge (2 everywhere: closed)."""
        return _edge_use(self.triangles, len(self.vertices))

    def signed_volume(self) -> float:
        """The enclosed volume (positive when the faces point outwards)."""
        a, b, c = (self.vertices[self.triangles[:, i]] for i in range(3))
        return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)


def _edge_use(triangles: np.ndarray, n: int) -> np.ndarray:
    """How many of ``triangles`` (over n vertices) use each undirected edge."""
    a, b = triangles.astype(np.int64), np.roll(triangles, -1, axis=1).astype(np.int64)
    key = np.minimum(a, b) * np.int64(n) + np.maximum(a, b)
    del a, b
    key = key.ravel()
    key.sort()
    starts = np.flatnonzero(np.concatenate([[True], key[1:] != key[:-1]]))
    return np.diff(np.append(starts, len(key)))


def grid_shape(lo, hi, voxel: float) -> tuple[int, int, int]:
    """Nodes per axis of a grid of ``voxel`` spacing covering [lo, hi]."""
    extent = np.asarray(hi, dtype=np.float64) - np.asarray(lo, dtype=np.float64)
    if voxel <= 0.0 or not np.all(extent > 0.0):
        raise MeshError("the bounds are empty or the voxel size is not positive")
    return tuple(int(np.ceil(e / voxel)) + 1 for e in extent)


def check_grid(lo, hi, voxel: float, memory_limit: int = DEFAULT_MEMORY_LIMIT) -> tuple[int, int, int]:
    """The grid's shape; MeshError, naming its estimated memory, where even
    the first pass over its bricks (one value each) would pass
    ``memory_limit``."""
    shape = grid_shape(lo, hi, voxel)
    bricks = int(np.prod([-(-(n - 1) // BRICK) for n in shape], dtype=np.float64))
    need = bricks * BYTES_PER_BRICK
    if need > memory_limit:
        raise MeshError(f"a {shape[0]} x {shape[1]} x {shape[2]} grid's first pass over its {bricks:.3g} bricks "
                        f"needs about {need / 2**30:.1f} GiB (the limit is {memory_limit / 2**30:.1f} GiB): use a "
                        "larger voxel size")
    return shape


def estimate_bytes(near_bricks: int, chunk_nodes: int = CHUNK_NODES) -> int:
    """Peak memory of meshing ``near_bricks`` bricks near the surface: one
    chunk's samples and every brick's crossings and vertices."""
    nodes = min(near_bricks * (BRICK + 1) ** 3, max(chunk_nodes, (BRICK + 1) ** 3))
    return int(nodes * BYTES_PER_NODE + near_bricks * BYTES_PER_NEAR_BRICK)


def _crossings(f: Field, a: np.ndarray, b: np.ndarray, fa: np.ndarray, fb: np.ndarray) -> np.ndarray:
    """Points where the field changes sign on segments a-b (fa < 0 <= fb or
    the reverse): regula falsi, Illinois variant (an end kept twice running
    has its value halved), on the field itself."""
    def fraction(fa, fb):
        span = fa - fb
        return np.clip(np.divide(fa, span, out=np.full_like(fa, 0.5), where=span != 0.0), 0.0, 1.0)

    kept = np.zeros(len(a), dtype=np.int8)  # 1: a was kept last step, -1: b
    for _ in range(CROSSING_STEPS):
        t = fraction(fa, fb)
        x = a + t[:, None] * (b - a)
        fx = f(x)
        left = np.signbit(fx) == np.signbit(fa)  # x replaces a; b is kept
        a = np.where(left[:, None], x, a)
        b = np.where(left[:, None], b, x)
        fa_new = np.where(left, fx, fa * np.where(kept == 1, 0.5, 1.0))
        fb = np.where(left, fb * np.where(kept == -1, 0.5, 1.0), fx)
        fa = fa_new
        kept = np.where(left, -1, 1).astype(np.int8)
    t = fraction(fa, fb)
    return a + t[:, None] * (b - a)


def _gradients(f: Field, p: np.ndarray, h: float) -> np.ndarray:
    """Unit gradients of the field at p, by central differences of step h."""
    offsets = np.eye(3) * h
    pts = np.concatenate([p + o for o in offsets] + [p - o for o in offsets])
    v = f(pts).reshape(6, len(p))
    g = (v[:3] - v[3:]).T / (2.0 * h)
    n = np.linalg.norm(g, axis=1, keepdims=True)
    return np.where(n > 0.0, g / np.maximum(n, 1e-30), 0.0)


def mesh_grid(f: Field, lo, hi, voxel: float, memory_limit: int = DEFAULT_MEMORY_LIMIT,
              progress: Callable[[str], None] | None = None, sharp: bool = True,
              adaptivity: float = 0.0, chunk_nodes: int = CHUNK_NODES) -> Mesh:
    """Dual-contour the surface f = 0 inside the box [lo, hi] at ``voxel``
    spacing, sampling only the bricks of BRICK^3 cells that the field's bound
    at their centre does not rule out. The box cuts the surface and closes
    it. Refuses (MeshError) a grid whose estimated memory passes
    ``memory_limit``, naming the estimate. ``progress`` is told each stage
    as it starts. ``sharp`` False places each vertex at its crossings' mean
    instead (surface nets: no creases; tools/bench_mesh.py compares).
    ``adaptivity`` (0 to 1) merges triangles on flat areas while the field
    puts the merged surface within simplify.tolerance of the true one."""
    return drive(mesh_steps(f, lo, hi, voxel, memory_limit, sharp, adaptivity, chunk_nodes), progress)


def drive(steps: Iterator, progress: Callable[[str], None] | None = None):
    """Run a stepwise job (a generator yielding stage names, or None between
    steps) to its end, telling ``progress`` each stage; returns its result."""
    while True:
        try:
            stage = next(steps)
        except StopIteration as done:
            return done.value
        if stage is not None and progress is not None:
            progress(stage)


def mesh_steps(f: Field, lo, hi, voxel: float, memory_limit: int = DEFAULT_MEMORY_LIMIT,
               sharp: bool = True, adaptivity: float = 0.0,
               chunk_nodes: int = CHUNK_NODES) -> Generator[str | None, None, Mesh]:
    """mesh_grid in steps, for work that must not hold the interface (the
    live proxy): each ``next`` does one stage, or one axis of the crossings,
    and yields its name (None between a chunk's samples, of ``chunk_nodes``
    nodes, and each axis of its crossings);
    the Mesh is the generator's return value."""
    if not 0.0 <= adaptivity <= 1.0:
        raise MeshError(f"the adaptivity must lie between 0 and 1, got {adaptivity:g}")
    lo = np.asarray(lo, dtype=np.float64)
    shape = np.asarray(check_grid(lo, hi, voxel, memory_limit))
    # the grid in bricks of BRICK cells, padded to whole bricks
    bricks = -(-(shape - 1) // BRICK)
    nodes_shape = tuple(int(n) for n in bricks * BRICK + 1)
    cell_shape = tuple(n - 1 for n in nodes_shape)
    # the field cut by the grid's box, which closes what it cuts; its faces'
    # nodes lie just outside
    box_lo, box_hi = lo, np.asarray(hi, dtype=np.float64)
    surface = f

    def f(p: np.ndarray) -> np.ndarray:
        box = np.maximum(box_lo - p, p - box_hi).max(axis=1) + 1e-3 * voxel
        return np.maximum(np.asarray(surface(p), dtype=np.float64), box)

    yield f"finding the surface's bricks among {int(np.prod(bricks))}"
    # a brick holds no surface where the field's bound at its centre passes
    # its half diagonal: |f| never exceeds the distance to the surface
    # (a 1-Lipschitz field with the surface as its zero set)
    bidx = np.stack(np.meshgrid(*[np.arange(n) for n in bricks], indexing="ij"), axis=-1).reshape(-1, 3)
    reach = 0.5 * BRICK * voxel * np.sqrt(3.0)
    centre_values = f(lo + voxel * BRICK * (bidx + 0.5))
    bidx = bidx[np.abs(centre_values) <= reach * (1.0 + 1e-6) + 1e-12]
    need = estimate_bytes(len(bidx), chunk_nodes)
    if need > memory_limit:
        raise MeshError(f"a {nodes_shape[0]} x {nodes_shape[1]} x {nodes_shape[2]} grid's {len(bidx)} bricks near "
                        f"the surface need about {need / 2**30:.1f} GiB (the limit is {memory_limit / 2**30:.1f} "
                        "GiB): use a larger voxel size")
    # the bricks in chunks of CHUNK_NODES nodes, so the samples of a chunk
    # are all a grid's nodes ever hold at once; what a chunk leaves behind is
    # its crossings and the corner patterns of its cells the surface crosses
    edge_points, edge_normals, edge_lower, edge_axis, edge_inside = [], [], [], [], []
    mixed_ids, mixed_config = [], []
    local = np.stack(np.meshgrid(*[np.arange(BRICK + 1)] * 3, indexing="ij"), axis=-1).reshape(-1, 3)
    per_chunk = max(1, chunk_nodes // (BRICK + 1) ** 3)
    if len(bidx):
        yield f"sampling {len(bidx)} bricks of {BRICK}^3 cells ({len(bidx) * (BRICK + 1) ** 3} nodes)"
    for first in range(0, len(bidx), per_chunk):
        chunk = bidx[first:first + per_chunk]
        node = (chunk[:, None, :] * BRICK + local[None]).reshape(-1, 3)  # global node indices
        values = f(lo + voxel * node).reshape(len(chunk), BRICK + 1, BRICK + 1, BRICK + 1)
        inside = values < 0.0
        # each cell's corner pattern, kept where the surface crosses the cell
        config = np.zeros((len(chunk), BRICK, BRICK, BRICK), dtype=np.uint8)
        for c in range(8):
            dx, dy, dz = c & 1, (c >> 1) & 1, (c >> 2) & 1
            config |= inside[:, dx:dx + BRICK, dy:dy + BRICK, dz:dz + BRICK].astype(np.uint8) << c
        at = np.argwhere((config != 0) & (config != 255))
        mixed_ids.append(np.ravel_multi_index(tuple((chunk[at[:, 0]] * BRICK + at[:, 1:]).T), cell_shape))
        mixed_config.append(config[tuple(at.T)])
        yield None
        for ax in range(3):
            lo_s = [slice(None)] * 4
            hi_s = [slice(None)] * 4
            lo_s[ax + 1], hi_s[ax + 1] = slice(0, -1), slice(1, None)
            crossing = inside[tuple(lo_s)] != inside[tuple(hi_s)]
            # a brick owns the edges from its nodes below its upper faces: an
            # edge on a face two bricks share is found once (the other brick
            # is sampled too: the surface touches its closed box)
            for other in (ax + 1) % 3, (ax + 2) % 3:
                top = [slice(None)] * 4
                top[other + 1] = BRICK
                crossing[tuple(top)] = False
            where = np.argwhere(crossing)  # (brick, i, j, k) of each crossing edge's lower end
            if len(where) == 0:
                yield None
                continue
            step = np.zeros(4, dtype=np.int64)
            step[ax + 1] = 1
            idx = chunk[where[:, 0]] * BRICK + where[:, 1:]
            fa, fb = values[tuple(where.T)], values[tuple((where + step).T)]
            a = lo + voxel * idx
            b = a + voxel * step[1:]
            p = _crossings(f, a, b, fa, fb)
            edge_points.append(p)
            edge_normals.append(_gradients(f, p, 0.05 * voxel))
            edge_lower.append(idx)
            edge_axis.append(np.full(len(idx), ax, dtype=np.int8))
            edge_inside.append(inside[tuple(where.T)])
            yield None
    shape = nodes_shape
    if not edge_points:
        return Mesh(np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64),
                    {"grid": shape, "voxel": voxel, "cells": 0, "crossings": 0, "open_edges": 0,
                     "non_manifold_edges": 0})
    yield f"placing the vertices of {sum(len(e) for e in edge_points)} crossings"
    points = np.concatenate(edge_points)
    normals = np.concatenate(edge_normals)
    idx = np.concatenate(edge_lower)
    axis = np.concatenate(edge_axis).astype(np.int64)
    inside_low = np.concatenate(edge_inside)
    del edge_points, edge_normals, edge_lower, edge_axis, edge_inside
    # the four cells around each edge, in the order that winds the quad
    # counter-clockwise about +axis
    du = np.eye(3, dtype=np.int64)[(axis + 1) % 3]
    dv = np.eye(3, dtype=np.int64)[(axis + 2) % 3]
    cells = np.stack([idx - du - dv, idx - dv, idx, idx - du], axis=1)  # (E, 4, 3)
    edge_local = 4 * axis[:, None] + np.array([3, 2, 0, 1])
    # crossings are interior to the box (its faces are outside), so every
    # edge's four cells exist
    flat = np.ravel_multi_index(tuple(cells.reshape(-1, 3).T), cell_shape).reshape(-1, 4)
    del cells
    # each cell's corner pattern, from its chunk (a cell around a crossing
    # lies in a sampled brick: the crossing is in its closure)
    cell_ids, cell_of = np.unique(flat.ravel(), return_inverse=True)  # flat (numpy 2 keeps the input shape)
    mixed = np.concatenate(mixed_ids)
    mixed_order = np.argsort(mixed)
    found = mixed_order[np.minimum(np.searchsorted(mixed[mixed_order], cell_ids), len(mixed) - 1)]
    assert np.all(mixed[found] == cell_ids), "a crossing's cell the surface does not cross"
    config = np.concatenate(mixed_config)[found].astype(np.int64)
    del mixed, mixed_order, mixed_ids, mixed_config
    # one vertex per surface sheet of a cell, the sheets that cross a face
    # twice cut in two where the cell across it has one too
    double = _DOUBLE_FACE[config]
    cut = np.zeros(len(cell_ids), dtype=bool)
    twice = np.flatnonzero(double >= 0)
    if len(twice):
        axis_, side = double[twice] // 2, double[twice] % 2
        across = np.stack(np.unravel_index(cell_ids[twice], cell_shape), axis=1)
        across[np.arange(len(twice)), axis_] += 2 * side - 1
        inside_grid = np.all((across >= 0) & (across < np.array(cell_shape)), axis=1)
        key = np.ravel_multi_index(tuple(np.clip(across, 0, np.array(cell_shape) - 1).T), cell_shape)
        at = np.minimum(np.searchsorted(cell_ids, key), len(cell_ids) - 1)
        cut[twice] = inside_grid & (cell_ids[at] == key) & (double[at] == 2 * axis_ + 1 - side)
    table = np.where(cut[cell_of][:, None], _SPLIT[config[cell_of]], _COMPONENT[config[cell_of]])
    sheet = table[np.arange(len(cell_of)), edge_local.reshape(-1)].astype(np.int64)
    assert np.all(sheet >= 0), "a crossing edge its cell's pattern does not cross"
    used, inverse = np.unique(cell_of * 4 + sheet, return_inverse=True)
    inverse = inverse.reshape(-1, 4)
    used_cells = cell_ids[used // 4]
    m = len(used)
    n_cells, n_crossings, n_cut = len(cell_ids), len(points), int(np.count_nonzero(cut))
    del flat, cell_of, sheet, cell_ids, config, edge_local, used
    nn = (normals[:, :, None] * normals[:, None, :]).reshape(-1, 9)
    nb = normals * np.einsum("ij,ij->i", normals, points)[:, None]
    # every crossing adds its plane to the four cells around its edge
    per = np.concatenate([nn, nb, points, np.ones((len(points), 1))], axis=1)  # (E, 16)
    sums = np.stack([np.bincount(inverse.ravel(), weights=np.repeat(per[:, c], 4), minlength=m)
                     for c in range(per.shape[1])], axis=1)
    del nn, nb, per, points, normals, idx, axis
    ata, atb, mass, count = sums[:, :9].reshape(-1, 3, 3), sums[:, 9:12], sums[:, 12:15], sums[:, 15]
    mass /= count[:, None]
    w = np.full(m, MASS_WEIGHT)
    lhs = ata + w[:, None, None] * np.eye(3)
    rhs = atb + w[:, None] * mass
    x = np.linalg.solve(lhs, rhs[:, :, None])[:, :, 0] if sharp else mass
    cell_lo = lo + voxel * np.stack(np.unravel_index(used_cells, cell_shape), axis=1)
    clamped = np.clip(x, cell_lo - CLAMP_SLACK * voxel, cell_lo + (1 + CLAMP_SLACK) * voxel)
    moved = int(np.count_nonzero(np.any(np.abs(clamped - x) > 1e-9 * voxel, axis=1)))

    # inside at an edge's lower end, the surface faces +ax there: wind the
    # quad as listed, else reversed
    q = np.where(inside_low[:, None], inverse, inverse[:, ::-1])
    # split each quad along the diagonal whose midpoint lies nearer the
    # surface: across a crease that is the diagonal along it, and the other
    # would cut the edge off
    mid = f(np.concatenate([0.5 * (clamped[q[:, 0]] + clamped[q[:, 2]]),
                            0.5 * (clamped[q[:, 1]] + clamped[q[:, 3]])])).reshape(2, -1)
    # on a flat area the two differ by rounding alone: there the choice is
    # a hash of the quad's vertices, the same on every machine, and
    # scattered (a mesh of parallel diagonals stalled the simplifier)
    gap = np.abs(mid[0]) - np.abs(mid[1])
    scatter = ((q.sum(axis=1) * np.int64(2654435761)) >> np.int64(16)) & np.int64(1)
    along = np.where(np.abs(gap) > 1e-6 * voxel, gap < 0.0, scatter == 1)[:, None]
    first = np.where(along, q[:, [0, 1, 2]], q[:, [0, 1, 3]])
    second = np.where(along, q[:, [0, 2, 3]], q[:, [1, 2, 3]])
    triangles = np.concatenate([first, second])
    del q, mid, along, first, second, inverse, x
    stats = {"grid": shape, "voxel": voxel, "cells": n_cells, "vertices": m, "crossings": n_crossings,
             "clamped": moved, "cut_sheets": n_cut}
    if adaptivity > 0.0:
        yield f"merging flat areas of {len(triangles)} triangles"
        stats["triangles_before_adaptivity"] = len(triangles)
        clamped, triangles = yield from simplify.simplify_steps(clamped, triangles, f,
                                                                simplify.tolerance(adaptivity, voxel))
        stats["vertices"] = len(clamped)
    mesh = Mesh(clamped, triangles, stats)
    use = mesh.edge_use()
    stats["open_edges"] = int(np.count_nonzero(use == 1))
    stats["non_manifold_edges"] = int(np.count_nonzero(use > 2))
    return mesh
