# SPDX-License-Identifier: GPL-3.0-or-later
"""Adaptivity: fewer triangles where the surface is flat, checked against
the field the mesh came from.

A closed triangle mesh loses vertices by half-edge collapses: a vertex v
moves onto a neighbour u, its two triangles along the edge vanish, and its
other triangles take u in its place. A collapse is made only when

- the mesh stays a closed 2-manifold: u and v share exactly the two
  neighbours of the triangles along their edge (the link condition, Dey
  et al., "Topology preserving edge contraction", 1999), and v has more
  than three neighbours; vertices within two edges of an edge that joins
  other than two triangles are left alone;
- no new triangle folds over (its normal stays within 60 degrees of the
  first normal of the triangle whose place it takes) or degenerates (its
  shape quality stays above MIN_QUALITY);
- the field itself puts the new triangles' centres and edge midpoints
  within ``tolerance`` of the surface. Flat areas pass; a collapse across
  a crease moves the triangles off the surface there and is refused, so
  creases keep their vertices; a vertex on a crease moves at most a fifth
  of the tolerance off its triangles' planes, so it only slides along it
  (at the full tolerance a box's edges were bevelled by a quarter voxel).

Collapses are made in rounds. Each round takes, vertex by vertex, the
cheapest allowed collapse (the largest distance of u from the planes of
v's triangles, the local quadric of Garland and Heckbert, 1997), and makes
at once a set of them whose vertices lie three or more edges apart, so
none changes what another checked. Costs that differ by rounding alone tie
and the vertex index settles them, so the mesh does not change with the
last bits of the field (a different BLAS kernel gave a box 16 to 46
triangles). Vectorised numpy throughout.
"""
from __future__ import annotations

from typing import Callable, Generator

import numpy as np

Field = Callable[[np.ndarray], np.ndarray]

MIN_QUALITY = 0.1  # 4 sqrt(3) area / sum of squared edges: 1 for an equilateral triangle
MIN_COS_TURN = 0.5  # a new triangle's normal stays within 60 degrees of the one it replaces
MAX_ROUNDS = 256
# a vertex with a triangle 30 degrees from their mean normal (on a crease of
# about 60 degrees or sharper) moves at most this share of the tolerance off
# its triangles' planes: it slides along the crease, and the crease stays
CREASE_SPREAD = 1.0 - np.cos(np.radians(30.0))
CREASE_SHARE = 0.2
SELECT_PASSES = 4  # passes that grow each round's set of far-apart collapses


def tolerance(adaptivity: float, voxel: float) -> float:
    """How far (in scene units) adaptivity lets the surface move: 0 keeps
    every vertex, 1 allows half a voxel."""
    return 0.5 * float(adaptivity) * voxel


def _normals(v: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit normals and quality (4 sqrt(3) area / sum of squared edges) of triangles t."""
    a, b, c = v[t[:, 0]], v[t[:, 1]], v[t[:, 2]]
    cr = np.cross(b - a, c - a)
    twice_area = np.linalg.norm(cr, axis=1)
    edges = ((b - a) ** 2).sum(1) + ((c - b) ** 2).sum(1) + ((a - c) ** 2).sum(1)
    quality = 2.0 * np.sqrt(3.0) * twice_area / np.maximum(edges, 1e-300)
    return cr / np.maximum(twice_area, 1e-300)[:, None], quality


def _csr(keys: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Order sorting ``keys`` (values below n) and each key's start in it."""
    order = np.argsort(keys, kind="stable")
    start = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(np.bincount(keys, minlength=n), out=start[1:])
    return order, start


def _segment_min(values: np.ndarray, start: np.ndarray, fill: float) -> np.ndarray:
    """The minimum of values[start[i]:start[i+1]] for each i (``fill`` where empty)."""
    out = np.full(len(start) - 1, fill, dtype=values.dtype)
    nonempty = start[1:] > start[:-1]
    if len(values):
        out[nonempty] = np.minimum.reduceat(values, start[:-1][nonempty])
    return out


def simplify_steps(vertices: np.ndarray, triangles: np.ndarray, f: Field, tol: float
                   ) -> Generator[None, None, tuple[np.ndarray, np.ndarray]]:
    """Collapse what ``tol`` allows, one round per ``next``; the generator
    returns (vertices, triangles) with unused vertices dropped."""
    v = np.asarray(vertices, dtype=np.float64)
    t = np.asarray(triangles, dtype=np.int64).copy()
    n = len(v)
    frozen = np.zeros(n, dtype=bool)  # checked and refused since its neighbourhood last changed
    fixed = _near_open_or_shared_edges(t, n)
    # each triangle's normal where the mesh began: a triangle that inherits
    # a place keeps its normal, so turns cannot add up to a fold
    first_normal = _normals(v, t)[0]
    for _ in range(MAX_ROUNDS if tol > 0.0 and len(t) else 0):
        accepted = _round(v, t, f, tol, frozen, fixed, first_normal)
        if accepted is None:
            break
        kept, first_normal = accepted
        # drop the vertices collapsed away, so each round costs what is left
        used, t = np.unique(t[kept] if kept is not None else t, return_inverse=True)
        v, frozen, fixed, t = v[used], frozen[used], fixed[used], t.reshape(-1, 3)
        yield None
    return v, t


def _near_open_or_shared_edges(t: np.ndarray, n: int) -> np.ndarray:
    """Vertices within two edges of an edge that does not join exactly two
    triangles: they stay where they are, and the collapses elsewhere see
    only closed 2-manifold neighbourhoods."""
    e = np.sort(np.concatenate([t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]]), axis=1)
    edges, use = np.unique(e, axis=0, return_counts=True)
    near = np.zeros(n, dtype=bool)
    near[edges[use != 2].ravel()] = True
    for _ in range(2):
        grow = near.copy()
        grow[edges[near[edges[:, 0]], 1]] = True
        grow[edges[near[edges[:, 1]], 0]] = True
        near = grow
    return near


def simplify(vertices, triangles, f: Field, tol: float) -> tuple[np.ndarray, np.ndarray]:
    """simplify_steps run to its end."""
    steps = simplify_steps(vertices, triangles, f, tol)
    while True:
        try:
            next(steps)
        except StopIteration as done:
            return done.value


def _round(v: np.ndarray, t: np.ndarray, f: Field, tol: float, frozen: np.ndarray, fixed: np.ndarray,
           first_normal: np.ndarray) -> tuple[np.ndarray | None, np.ndarray] | None:
    """One round of collapses on the closed mesh (v, t), changing t in
    place: the rows of t left (None: all) and their first normals, or None
    where no vertex is left to try. Updates ``frozen``."""
    n = len(v)
    # half-edges a -> b; on a closed mesh each undirected edge is two of them
    ha, hb = t.ravel(), t[:, [1, 2, 0]].ravel()
    h_order, h_start = _csr(ha, n)
    nbr = hb[h_order]  # each vertex's neighbours, grouped by vertex
    vfaces = h_order // 3  # each vertex's triangles, in the same groups
    degree = np.diff(h_start)
    normal, _ = _normals(v, t)

    def ring_min(x):
        return np.minimum(x, _segment_min(x[nbr], h_start, np.inf))

    def ring_any(x):
        return x | (_segment_min((~x[nbr]).astype(np.int8), h_start, 1) == 0)

    # the flattest vertices first: the spread of their triangles' normals
    live = (degree > 3) & ~frozen & ~fixed
    if not live.any():
        return None
    mean = np.zeros((n, 3))
    np.add.at(mean, ha, normal[np.repeat(np.arange(len(t)), 3)])
    mean /= np.maximum(np.linalg.norm(mean, axis=1), 1e-300)[:, None]
    spread = -_segment_min(-(1.0 - np.einsum("ij,ij->i", normal[vfaces], mean[np.repeat(np.arange(n), degree)])),
                           h_start, 0.0)
    ids = np.flatnonzero(live)
    rank = np.full(n, np.inf)
    # ties (flat areas) broken by a hash of the index: far-apart choices
    # come quicker from scattered priorities than from ordered ones
    scatter = (ids * np.int64(2654435761)) % np.int64(1 << 32)
    rank[ids[np.lexsort((scatter, np.round(spread[ids] * 1e3)))]] = np.arange(len(ids), dtype=np.float64)
    # a set of vertices three or more edges apart: no collapse changes what
    # another checks
    chosen = np.zeros(n, dtype=bool)
    blocked = np.zeros(n, dtype=bool)
    for _ in range(SELECT_PASSES):
        r = np.where(blocked, np.inf, rank)
        new = np.isfinite(r) & (r == ring_min(ring_min(r)))
        if not new.any():
            break
        chosen |= new
        blocked |= ring_any(ring_any(new))
    # each chosen v against each neighbour u, and each of v's triangles
    cv = np.flatnonzero(chosen)
    pv = np.repeat(cv, degree[cv])
    pu = nbr[_ranges(h_start[cv], degree[cv])]
    reps = degree[pv]
    pair = np.repeat(np.arange(len(pv)), reps)
    at = _ranges(h_start[pv], reps)
    faces, w = vfaces[at], nbr[at]
    # link condition: u and v share exactly two neighbours
    edge_keys = np.sort(ha * n + hb)
    key = pu[pair] * n + w
    hit = edge_keys[np.minimum(np.searchsorted(edge_keys, key), len(edge_keys) - 1)] == key
    common = np.bincount(pair, weights=hit, minlength=len(pv))
    # the triangles v keeps, with u in its place
    tri = t[faces]
    keeps_u = np.any(tri == pu[pair][:, None], axis=1)
    moved = np.where(tri == pv[pair][:, None], pu[pair][:, None], tri)
    new_normal, quality = _normals(v, moved)
    turn_ok = keeps_u | ((np.einsum("ij,ij->i", new_normal, first_normal[faces]) >= MIN_COS_TURN)
                         & (quality >= MIN_QUALITY))
    cost = np.abs(np.einsum("ij,ij->i", normal[faces], v[pu[pair]] - v[pv[pair]]))
    seg = np.concatenate([[0], np.cumsum(reps)])
    ok = (common == 2) & (_segment_min(turn_ok.astype(np.int8), seg, 1) == 1)
    pcost = -_segment_min(-cost, seg, 0.0)
    # a vertex on a crease only slides along it
    crease = spread[pv] >= CREASE_SPREAD
    ok &= pcost <= np.where(crease, CREASE_SHARE * tol, tol)
    # each chosen vertex's cheapest allowed collapse
    cand = np.flatnonzero(ok)
    # costs equal but for rounding (on a flat area) tie, and the index decides
    order = cand[np.lexsort((cand, np.round(pcost[cand] / (tol * 1e-6)), pv[cand]))]
    first = np.ones(len(order), dtype=bool)
    first[1:] = pv[order][1:] != pv[order][:-1]
    sel = order[first]
    # the field checks it: the new triangles' centres and u's new edges' midpoints
    mine = np.isin(pair, sel)
    sp, sf, sw = pair[mine], moved[mine], w[mine]
    away = ~keeps_u[mine]
    centres = v[sf[away]].mean(axis=1)
    mids = 0.5 * (v[pu[sp]] + v[sw])
    values = np.abs(np.asarray(f(np.concatenate([centres, mids])), dtype=np.float64))
    worst = np.zeros(len(pv))
    np.maximum.at(worst, np.concatenate([sp[away], sp]), values)
    good = sel[worst[sel] <= tol]
    frozen[cv] = True  # refused, until a collapse nearby changes them
    if len(good) == 0:
        return None, first_normal
    remap = np.arange(n)
    remap[pv[good]] = pu[good]
    t[:] = remap[t]
    kept = (t[:, 0] != t[:, 1]) & (t[:, 1] != t[:, 2]) & (t[:, 2] != t[:, 0])
    touched = np.zeros(n, dtype=bool)
    touched[pv[good]] = True
    frozen &= ~ring_any(ring_any(touched))
    return kept, first_normal[kept]


def _ranges(starts: np.ndarray, counts: np.ndarray) -> np.ndarray:
    """The concatenated ranges starts[i] .. starts[i] + counts[i] - 1."""
    total = int(counts.sum())
    return np.repeat(starts - np.concatenate([[0], np.cumsum(counts)[:-1]]), counts) + np.arange(total)
