# SPDX-License-Identifier: GPL-3.0-or-later
"""Dual contouring (addon/core/mesher.py) against exact float64 distance
functions: closed, outward meshes; vertices on the surface; sharp box edges
kept; grids refused before they outgrow memory."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from addon.core import mesher
from reference import distance_to_triangles, vertex_fans


def _sphere(c, r):
    c = np.asarray(c, dtype=np.float64)
    return lambda p: np.linalg.norm(p - c, axis=1) - r


def _box(half, rot=np.eye(3)):
    half = np.asarray(half, dtype=np.float64)

    def f(p):
        q = np.abs(p @ rot) - half
        return np.linalg.norm(np.maximum(q, 0.0), axis=1) + np.minimum(q.max(axis=1), 0.0)
    return f


def _rotation(ax, ay):
    cx, sx, cy, sy = np.cos(ax), np.sin(ax), np.cos(ay), np.sin(ay)
    return np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]]) @ np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])


def _check_closed(m: mesher.Mesh) -> None:
    use = m.edge_use()
    assert len(m.triangles) > 0 and np.all(use == 2), "every edge joins exactly two triangles"
    assert m.stats["open_edges"] == 0 and m.stats["non_manifold_edges"] == 0
    # oriented consistently: each directed edge appears once
    d = np.concatenate([m.triangles[:, [0, 1]], m.triangles[:, [1, 2]], m.triangles[:, [2, 0]]])
    assert len(np.unique(d, axis=0)) == len(d), "two triangles run an edge the same way"
    assert np.all(vertex_fans(m.triangles, len(m.vertices)) == 1), "the triangles around each vertex close into one disk"


def test_a_sphere_is_closed_outward_and_on_the_surface():
    h = 0.1
    f = _sphere((0.03, -0.02, 0.01), 1.0)
    m = mesher.mesh_grid(f, (-1.3,) * 3, (1.3,) * 3, h)
    _check_closed(m)
    # measured: volume 1.0018 of the sphere's; vertices 0.031 voxels off at worst
    assert abs(m.signed_volume() / (4 / 3 * np.pi) - 1.0) < 0.004
    assert np.abs(f(m.vertices)).max() < 0.04 * h
    # two-sided: points on the true sphere to the mesh (measured max 0.021 voxels)
    rng = np.random.default_rng(1)
    u = rng.normal(size=(400, 3))
    on = np.array([0.03, -0.02, 0.01]) + u / np.linalg.norm(u, axis=1, keepdims=True)
    v, t = m.vertices, m.triangles
    gap = distance_to_triangles(on, v, t)
    assert gap.max() < 0.04 * h


def test_a_turned_box_keeps_its_sharp_edges():
    """Dual contouring places a vertex on each crease: points along the true
    edges of a box turned off the grid axes lie within a few hundredths of a
    voxel of the mesh (marching cubes would cut them by up to a voxel)."""
    h = 0.08
    rot = _rotation(0.4, 0.7)
    half = np.array([0.7, 0.5, 0.4])
    f = _box(half, rot)
    m = mesher.mesh_grid(f, (-1.2,) * 3, (1.2,) * 3, h)
    _check_closed(m)
    assert abs(m.signed_volume() / np.prod(2 * half) - 1.0) < 0.01
    # points along the 12 edges, in the box's frame then turned
    s = np.linspace(-1, 1, 41)[:, None]
    pts = []
    for ax in range(3):
        others = [i for i in range(3) if i != ax]
        for sa in (-1, 1):
            for sb in (-1, 1):
                q = np.zeros((len(s), 3))
                q[:, ax] = 0.9 * s[:, 0] * half[ax]  # leave the corners to the corner test below
                q[:, others[0]], q[:, others[1]] = sa * half[others[0]], sb * half[others[1]]
                pts.append(q)
    edge = np.concatenate(pts) @ rot.T
    v, t = m.vertices, m.triangles
    gap = distance_to_triangles(edge, v, t)
    # measured: p99 0.033 voxels, max 0.036 (0.28 and 0.33 with vertices held in their cells)
    assert np.percentile(gap, 99) < 0.05 * h and gap.max() < 0.06 * h
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]) * half @ rot.T
    assert distance_to_triangles(corners, v, t).max() < 0.5 * h


def test_a_difference_is_closed_with_the_cut_volume():
    box, ball = _box((1.0, 1.0, 1.0)), _sphere((0.0, 0.0, 1.0), 0.6)
    f = lambda p: np.maximum(box(p), -ball(p))  # noqa: E731
    m = mesher.mesh_grid(f, (-1.25,) * 3, (1.25,) * 3, 0.05)
    _check_closed(m)
    exact = 8.0 - 2.0 / 3.0 * np.pi * 0.6 ** 3  # the box less the half ball inside it
    assert abs(m.signed_volume() / exact - 1.0) < 0.003


def test_a_surface_cut_by_the_box_is_closed_there():
    """A slab wider than the grid: the box's faces close it."""
    f = lambda p: np.abs(p[:, 2]) - 0.3  # noqa: E731
    m = mesher.mesh_grid(f, (-1.0,) * 3, (1.0,) * 3, 0.1)
    _check_closed(m)
    assert 0.5 < m.signed_volume() / (2 * 2 * 0.6) <= 1.0


@settings(max_examples=25, deadline=None)
@given(st.lists(st.tuples(st.floats(-0.5, 0.5), st.floats(-0.5, 0.5), st.floats(-0.5, 0.5),
                          st.floats(0.3, 0.6)), min_size=1, max_size=3),
       st.floats(0.06, 0.12))
def test_unions_of_balls_give_closed_meshes_with_vertices_in_their_cells(balls, h):
    fs = [_sphere(b[:3], b[3]) for b in balls]
    f = lambda p: np.min([g(p) for g in fs], axis=0)  # noqa: E731
    lo = np.full(3, -1.2)
    m = mesher.mesh_grid(f, lo, -lo, h)
    use = m.edge_use()
    assert np.all(use >= 2) and m.stats["open_edges"] == 0
    assert m.signed_volume() > 0.0
    # each vertex lies within half a voxel of its cell (mesher.CLAMP_SLACK), so a
    # triangle edge, which joins neighbouring cells, spans at most three voxels
    v, t = m.vertices, m.triangles
    assert np.all(v >= lo - 0.5 * h - 1e-9) and np.all(v <= -lo + 0.5 * h + 1e-9)
    span = np.abs(v[t[:, [1, 2, 0]]] - v[t]).max()
    assert span <= 3 * h + 1e-9
    assert np.abs(f(v)).max() < 0.5 * h


def test_grids_too_large_are_refused_with_their_size():
    """Only the bricks near the surface are sampled: the memory they need
    is named when it passes the limit, and a grid whose first pass alone
    would is refused before any sampling."""
    ball = _sphere((0, 0, 0), 1.0)
    # the bricks near the surface, counted here: 25 a side of 8 cells, those
    # whose centre lies within half a brick's diagonal of the sphere
    centres = -1.0 + 0.08 * (np.stack(np.meshgrid(*[np.arange(25)] * 3, indexing="ij"), -1).reshape(-1, 3) + 0.5)
    near = int(np.count_nonzero(np.abs(ball(centres)) <= 0.04 * np.sqrt(3.0) * (1 + 1e-6)))
    need_near = mesher.estimate_bytes(near, mesher.CHUNK_NODES) / 2 ** 30
    with pytest.raises(mesher.MeshError, match=rf"201 x 201 x 201 grid's {near} bricks near the surface need about "
                                               rf"{need_near:.1f} GiB \(the limit is 0\.0 GiB\)"):
        mesher.mesh_grid(ball, (-1,) * 3, (1,) * 3, 0.01, memory_limit=50 << 20)
    calls = []
    # 25,000 bricks a side of 100 bytes each in the first pass: 1.42 million GiB
    need = 25_000 ** 3 * 100 / 2 ** 30
    with pytest.raises(mesher.MeshError, match=rf"^a 200001 x 200001 x 200001 grid's first pass over its 1\.56e\+13 "
                                               rf"bricks needs about {need:.1f} GiB \(the limit is 4\.0 GiB\): use a "
                                               rf"larger voxel size$"):
        mesher.mesh_grid(lambda p: calls.append(1) or ball(p), (-1,) * 3, (1,) * 3, 1e-5)
    assert calls == []
    with pytest.raises(mesher.MeshError, match="voxel size is not positive"):
        mesher.grid_shape((0, 0, 0), (1, 1, 1), 0.0)


def test_only_bricks_near_the_surface_are_sampled():
    """A ball at 128 cells a side: the field is asked at far fewer points
    than the grid's nodes, and the mesh is the same closed surface."""
    ball = _sphere((0.01, 0.02, -0.03), 1.0)
    asked = []
    m = mesher.mesh_grid(lambda p: asked.append(len(p)) or ball(p), (-1.2,) * 3, (1.2,) * 3, 2.4 / 128)
    _check_closed(m)
    # measured: 966 bricks, 704,214 nodes of 2,146,689 (the field was asked at
    # 1,297,580 points in all, with the crossings and their normals)
    assert asked[0] == 16 ** 3 and asked[1] < 0.35 * 129 ** 3 and sum(asked) < 0.65 * 129 ** 3
    assert abs(m.signed_volume() / (4 / 3 * np.pi) - 1.0) < 1e-3


def test_no_surface_gives_no_triangles():
    m = mesher.mesh_grid(_sphere((5, 5, 5), 0.5), (-1,) * 3, (1,) * 3, 0.1)
    assert len(m.triangles) == 0 and len(m.vertices) == 0
    assert m.vertices.shape == (0, 3) and m.triangles.shape == (0, 3) and m.triangles.dtype == np.int64
    assert {k: m.stats[k] for k in ("cells", "crossings", "open_edges", "non_manifold_edges")} == dict.fromkeys(
        ("cells", "crossings", "open_edges", "non_manifold_edges"), 0)
    assert m.stats["voxel"] == 0.1 and tuple(m.stats["grid"]) == (25, 25, 25)  # 21 nodes padded to whole bricks


def test_adaptivity_outside_zero_to_one_is_refused():
    for bad in (-0.1, 1.5):
        with pytest.raises(mesher.MeshError, match=rf"^the adaptivity must lie between 0 and 1, got {bad:g}$"):
            mesher.mesh_grid(_sphere((0, 0, 0), 0.5), (-1,) * 3, (1,) * 3, 0.1, adaptivity=bad)


@pytest.mark.parametrize("n", [9, 10, 17, 18, 25])
def test_the_stats_count_what_the_grid_holds(n):
    """Against a dense numpy sampling of the same field on the same nodes:
    the grid's nodes (whole bricks, covering the bounds), the crossing edges,
    the cells around them and the vertices; a ball's vertices need no clamp.
    Grid sizes on either side of a whole number of bricks, with the ball
    reaching the bounds' upper faces (so the last brick holds surface)."""
    lo, h = np.array([-1.0, -1.0, -1.0]), 2.0 / (n - 1)
    hi = lo + h * (n - 1)
    f = _sphere((0.35, 0.3, 0.32), 0.7)  # reaches past hi on every axis
    m = mesher.mesh_grid(f, lo, hi, h)
    grid = np.array(m.stats["grid"])
    assert np.all(grid >= n) and np.all((grid - 1) % mesher.BRICK == 0) and np.all(grid - n < mesher.BRICK)
    idx = np.stack(np.meshgrid(*[np.arange(g) for g in grid], indexing="ij"), axis=-1)
    p = lo + h * idx
    # the bounds' own faces are outside: the box closes the surface it cuts there
    strictly = np.all((p > lo + 1e-6 * h) & (p < hi - 1e-6 * h), axis=-1)
    inside = (f(p.reshape(-1, 3)).reshape(tuple(grid)) < 0) & strictly
    crossings, cells = 0, set()
    for ax in range(3):
        a = [slice(None)] * 3
        b = [slice(None)] * 3
        a[ax], b[ax] = slice(0, -1), slice(1, None)
        edges = np.argwhere(inside[tuple(a)] != inside[tuple(b)])
        crossings += len(edges)
        u, v = np.eye(3, dtype=int)[(ax + 1) % 3], np.eye(3, dtype=int)[(ax + 2) % 3]
        for d in (0 * u, u, v, u + v):
            cells.update(map(tuple, edges - d))
    assert m.stats["crossings"] == crossings and m.stats["cells"] == len(cells)
    assert m.stats["vertices"] == len(m.vertices) and m.stats["clamped"] == 0 and m.stats["voxel"] == h
    _check_closed(m)


def test_without_sharp_features_vertices_sit_at_their_crossings_mean():
    """sharp=False (surface nets) rounds a turned box's edges: its vertices
    lie off the true edges where the sharp mesh keeps them (measured 0.86
    voxels at the worst edge point against 0.046)."""
    h, half, rot = 0.1, np.array([0.6, 0.5, 0.4]), _rotation(0.3, 0.5)
    f = _box(half, rot)
    edge = _box_edge_points(half, rot)
    errs = {}
    for sharp in (True, False):
        m = mesher.mesh_grid(f, (-1.1,) * 3, (1.1,) * 3, h, sharp=sharp)
        _check_closed(m)
        errs[sharp] = distance_to_triangles(edge, m.vertices, m.triangles).max() / h
    assert errs[True] < 0.06 and errs[False] > 0.5, errs


def test_a_cell_with_two_sheets_gets_two_vertices():
    """Corners 0 and 3 inside, diagonal on the face z = 0 (ambiguous there):
    the two corners' surfaces are separate sheets, each corner's three
    crossing edges one sheet; a single inside corner is one sheet."""
    corners = mesher._edge_corners
    table = mesher._component_table()
    sheets = {}
    for e in range(12):
        if table[0b1001, e] >= 0:
            inside_end = [c for c in corners(e) if c in (0, 3)]
            sheets.setdefault(inside_end[0], set()).add(int(table[0b1001, e]))
    assert sorted(sheets) == [0, 3] and all(len(s) == 1 for s in sheets.values())
    assert sheets[0] != sheets[3]
    assert sorted(set(table[0b1].tolist()) - {-1}) == [0]


def _mesh_points(m: mesher.Mesh, per: int = 4, seed: int = 0) -> np.ndarray:
    """Random points over every triangle of m."""
    rng = np.random.default_rng(seed)
    bc = rng.dirichlet((1.0, 1.0, 1.0), size=(len(m.triangles), per))
    return np.einsum("tkc,tcj->tkj", bc, m.vertices[m.triangles]).reshape(-1, 3)


def _lattice_points(m: mesher.Mesh, n: int = 4) -> np.ndarray:
    """The points (i, j, k) / n (i + j + k = n) of every triangle of m."""
    bc = np.array([(i, j, n - i - j) for i in range(n + 1) for j in range(n + 1 - i)], dtype=np.float64) / n
    return np.einsum("kc,tcj->tkj", bc, m.vertices[m.triangles]).reshape(-1, 3)


def _box_edge_points(half, rot, n=41):
    s = np.linspace(-0.9, 0.9, n)
    pts = []
    for ax in range(3):
        others = [i for i in range(3) if i != ax]
        for sa in (-1, 1):
            for sb in (-1, 1):
                q = np.zeros((n, 3))
                q[:, ax] = s * half[ax]
                q[:, others[0]], q[:, others[1]] = sa * half[others[0]], sb * half[others[1]]
                pts.append(q)
    return np.concatenate(pts) @ rot.T


def test_adaptivity_merges_a_boxs_faces_and_keeps_its_edges():
    """A turned box has six flat faces: adaptivity 1 leaves a few dozen of
    its thousands of triangles, closed, on the surface, with points along
    its true edges still on the mesh (a vertex on a crease only slides
    along it)."""
    h = 0.08
    rot = _rotation(0.4, 0.7)
    half = np.array([0.7, 0.5, 0.4])
    f = _box(half, rot)
    dense = mesher.mesh_grid(f, (-1.2,) * 3, (1.2,) * 3, h)
    m = mesher.mesh_grid(f, (-1.2,) * 3, (1.2,) * 3, h, adaptivity=1.0)
    _check_closed(m)
    # measured: 3,004 triangles to 32; volume within 1.5e-3
    assert m.stats["triangles_before_adaptivity"] == len(dense.triangles)
    assert len(m.triangles) < len(dense.triangles) / 50
    assert abs(m.signed_volume() / np.prod(2 * half) - 1.0) < 0.002
    # the mesh on the surface (measured max 0.008 voxels; the tolerance is 0.5)
    assert np.abs(f(_mesh_points(m))).max() < 0.03 * h
    # the edges kept: true edge points to the mesh (measured p95 0.008, max 0.009 voxels;
    # before creases were held, 0.19 and 0.26 on some machines)
    gap = distance_to_triangles(_box_edge_points(half, rot), m.vertices, m.triangles) / h
    assert np.percentile(gap, 95) < 0.02 and gap.max() < 0.02
    # no degenerate triangles (measured: the smallest has 0.002 square voxels)
    a, b, c = (m.vertices[m.triangles[:, i]] for i in range(3))
    assert np.linalg.norm(np.cross(b - a, c - a), axis=1).min() > 1e-4 * h * h


def test_an_adaptive_mesh_does_not_depend_on_rounding():
    """The same box turned by 1e-13 radians more (below what a different
    BLAS kernel or CPU changes in the field) gives the same mesh: ties
    between the diagonals of a flat quad and between equal collapses are
    settled by the mesh's indices, not by rounding (they once gave 16 to 46
    triangles and volumes 0.2 to 0.9 % off, by the last bits)."""
    h = 0.08
    half = np.array([0.7, 0.5, 0.4])
    meshes = [mesher.mesh_grid(_box(half, _rotation(0.4 + k * 1e-13, 0.7)), (-1.2,) * 3, (1.2,) * 3, h,
                               adaptivity=1.0) for k in range(4)]
    for m in meshes[1:]:
        np.testing.assert_array_equal(m.triangles, meshes[0].triangles)
        np.testing.assert_allclose(m.vertices, meshes[0].vertices, atol=1e-9)


@pytest.mark.parametrize("adaptivity", [0.25, 1.0])
def test_adaptivity_keeps_a_ball_within_its_tolerance_both_ways(adaptivity):
    """A curved surface merges only as far as the tolerance lets it: points
    on the mesh lie within it of the sphere, and points on the sphere within
    it of the mesh."""
    h = 0.05
    f = _sphere((0.03, -0.02, 0.01), 1.0)
    dense = mesher.mesh_grid(f, (-1.3,) * 3, (1.3,) * 3, h)
    m = mesher.mesh_grid(f, (-1.3,) * 3, (1.3,) * 3, h, adaptivity=adaptivity)
    _check_closed(m)
    tol = 0.5 * adaptivity * h
    off = np.abs(f(_mesh_points(m)))
    # measured (0.25 / 1.0): max 0.124 / 0.504 voxels off, p99 0.096 / 0.42, where the
    # tolerance is 0.125 / 0.5 (the field checks the merged triangles at points, not everywhere)
    assert off.max() < 1.05 * tol and np.percentile(off, 99) < 0.9 * tol
    rng = np.random.default_rng(3)
    u = rng.normal(size=(600, 3))
    on = np.array([0.03, -0.02, 0.01]) + u / np.linalg.norm(u, axis=1, keepdims=True)
    # measured 0.114 / 0.482 voxels
    assert distance_to_triangles(on, m.vertices, m.triangles).max() < 1.05 * tol
    # fewer triangles the larger the tolerance (measured 15,112 to 2,114 / 540)
    assert len(m.triangles) < len(dense.triangles) / (5 if adaptivity < 0.5 else 20)


@settings(max_examples=15, deadline=None)
@given(st.lists(st.tuples(st.floats(-0.5, 0.5), st.floats(-0.5, 0.5), st.floats(-0.5, 0.5),
                          st.floats(0.3, 0.6)), min_size=1, max_size=3),
       st.floats(0.07, 0.12), st.floats(0.05, 1.0))
def test_adaptive_meshes_of_balls_stay_closed_and_within_tolerance(balls, h, adaptivity):
    fs = [_sphere(b[:3], b[3]) for b in balls]
    f = lambda p: np.min([g(p) for g in fs], axis=0)  # noqa: E731
    dense = mesher.mesh_grid(f, (-1.2,) * 3, (1.2,) * 3, h)
    m = mesher.mesh_grid(f, (-1.2,) * 3, (1.2,) * 3, h, adaptivity=adaptivity)
    dense_bad = dense.stats["non_manifold_edges"]
    use = m.edge_use()
    assert np.all(use >= 2) and m.stats["open_edges"] == 0 and dense_bad == np.count_nonzero(use > 2)
    d = np.concatenate([m.triangles[:, [0, 1]], m.triangles[:, [1, 2]], m.triangles[:, [2, 0]]])
    assert dense_bad or len(np.unique(d, axis=0)) == len(d)
    assert m.signed_volume() > 0.0
    # the merged surface strays from the dense one's own error by about the
    # tolerance at most, at the same fixed points of every triangle (concave
    # creases between balls put the dense mesh itself up to a tenth of a voxel
    # off; the field checks a merged triangle at its centre and edges only,
    # so 0.05 voxels of slack)
    dense_off = np.abs(f(_lattice_points(dense))).max()
    assert np.abs(f(_lattice_points(m))).max() <= dense_off + 1.05 * 0.5 * adaptivity * h + 0.05 * h


def _pillow(n: int, x0: float) -> tuple[np.ndarray, np.ndarray]:
    """A closed, flat, two-sided square of n x n cells on each side (its rim
    vertices shared), at x from x0 to x0 + 1."""
    g = np.linspace(0.0, 1.0, n + 1)
    xx, yy = np.meshgrid(g + x0, g, indexing="ij")
    top = np.stack([xx, yy, np.full_like(xx, 0.01)], -1).reshape(-1, 3)
    bottom = top * [1, 1, -1]
    rim = (xx == x0) | (xx == x0 + 1) | (yy == 0) | (yy == 1)
    index_bottom = np.where(rim.ravel(), np.arange(top.shape[0]), top.shape[0] + np.arange(top.shape[0]))
    idx = np.arange((n + 1) ** 2).reshape(n + 1, n + 1)
    quads = np.stack([idx[:-1, :-1], idx[1:, :-1], idx[1:, 1:], idx[:-1, 1:]], -1).reshape(-1, 4)
    # split along a diagonal that is not between two rim vertices (which the
    # two sides would share)
    other = rim.ravel()[quads[:, 0]] & rim.ravel()[quads[:, 2]]
    up = np.concatenate([np.where(other[:, None], quads[:, [0, 1, 3]], quads[:, [0, 1, 2]]),
                         np.where(other[:, None], quads[:, [1, 2, 3]], quads[:, [0, 2, 3]])])
    down = index_bottom[up[:, ::-1]]
    return np.concatenate([top, bottom]), np.concatenate([up, down])


def test_adaptivity_leaves_edges_shared_by_more_than_two_triangles_alone():
    """Two closed pillows glued along one rim edge: that edge joins four
    triangles. Merging (with a field that allows anything) leaves it and
    its neighbourhood as they were, and closes everything else."""
    from addon.core import simplify
    va, ta = _pillow(8, 0.0)
    vb, tb = _pillow(8, 1.0)
    # glue b's rim vertices at x = 1 (its first row) onto a's at x = 1 (a's last row)
    n1 = 9
    glue = {i: (n1 - 1) * n1 + i for i in range(n1)}
    remap = np.arange(len(vb)) + len(va)
    for i, j in glue.items():
        remap[i] = j
    assert np.all(mesher.Mesh(va, ta).edge_use() == 2)
    v = np.concatenate([va, vb])
    t = np.concatenate([ta, remap[tb]])
    before = mesher.Mesh(v, t).edge_use()
    assert np.count_nonzero(before > 2) == 8  # the glued rim: 8 edges of 4 triangles
    nv, nt = simplify.simplify(v, t, lambda p: np.zeros(len(p)), 1.0)
    after = mesher.Mesh(nv, nt)
    use = after.edge_use()
    assert np.count_nonzero(use > 2) == 8 and np.all(use >= 2)
    assert len(nt) < len(t) / 2
    # the vertices within two edges of the glued rim are all still there
    near = {(n1 - 1) * n1 + i for i in range(n1)}
    for _ in range(2):
        near |= {int(x) for tri in t for x in tri if near & set(tri.tolist())}
    kept = v[sorted(near)]
    assert len(kept) > 3 * n1
    assert np.all(np.min(np.linalg.norm(nv[None] - kept[:, None], axis=2), axis=1) == 0.0)


def _torus(p):
    q = np.stack([np.linalg.norm(p[:, :2], axis=1) - 0.7, p[:, 2]], axis=1)
    return np.linalg.norm(q, axis=1) - 0.25


@pytest.mark.parametrize("f, euler", [(_sphere((0, 0, 0), 1.0), 2), (_torus, 0)], ids=["ball", "torus"])
def test_merging_all_a_field_allows_keeps_topology_and_orientation(f, euler):
    """With a field that lets every collapse through, only the link
    condition and the fold check stand: the ball and the torus shrink to a
    few triangles and stay closed, oriented outwards, of their genus
    (V - E + F = 2 and 0)."""
    from addon.core import simplify
    dense = mesher.mesh_grid(f, (-1.3,) * 3, (1.3,) * 3, 0.1)
    v, t = simplify.simplify(dense.vertices, dense.triangles, lambda p: np.zeros(len(p)), 10.0)
    m = mesher.Mesh(v, t)
    use = m.edge_use()
    assert np.all(use == 2)
    d = np.concatenate([t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]])
    assert len(np.unique(d, axis=0)) == len(d)
    assert len(v) - len(use) + len(t) == euler
    # measured: 3,660 triangles to 6 (ball), 2,016 to 20 (torus), both of positive volume
    assert len(t) < len(dense.triangles) / 50 and m.signed_volume() > 0.0


def test_meshing_in_chunks_gives_the_same_mesh_in_less_memory():
    """The bricks are sampled a chunk at a time: small chunks give the same
    mesh as one chunk, with a lower peak, and both peaks stay under the
    estimate the memory limit is checked against."""
    import tracemalloc
    ball = _sphere((0.01, 0.02, -0.03), 1.0)
    meshes, peaks, near = [], [], []
    for chunk in (mesher.CHUNK_NODES, 20 * (mesher.BRICK + 1) ** 3):
        tracemalloc.start()
        m = mesher.mesh_grid(ball, (-1.2,) * 3, (1.2,) * 3, 2.4 / 112, chunk_nodes=chunk,
                             progress=lambda s: near.append(int(s.split()[1])) if s.startswith("sampling") else None)
        peaks.append(tracemalloc.get_traced_memory()[1])
        tracemalloc.stop()
        _check_closed(m)
        meshes.append(m)
    a, b = meshes
    assert len(a.triangles) == len(b.triangles) and len(a.vertices) == len(b.vertices)

    # vertices are numbered by their cells, whatever the chunks (their planes'
    # sums run in another order: equal to rounding); the same triangles, each
    # wound the same way, in another order
    np.testing.assert_allclose(a.vertices, b.vertices, rtol=0, atol=1e-12)

    def faces(m):
        t = m.triangles
        turn = np.argmin(t, axis=1)[:, None]
        return set(map(tuple, np.take_along_axis(t, (turn + np.arange(3)) % 3, axis=1).tolist()))
    assert faces(a) == faces(b)
    # measured: 742 bricks near the surface; peaks 65 and 27 MB against estimates 105 and 32 MB
    assert peaks[1] < 0.5 * peaks[0]
    # the estimates hold the peaks, and not by more than twice
    for peak, estimate in zip(peaks, (mesher.estimate_bytes(near[0]), mesher.estimate_bytes(near[1], 20 * 729))):
        assert peak < estimate < 2 * peak


@pytest.mark.parametrize("perm", [(0, 1, 2), (1, 2, 0), (2, 0, 1)])
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_necks_are_cut_whichever_face_they_cross(perm, sign):
    """The neck below turned to each axis and mirrored, so it crosses a face
    of each axis from either side: the mesh stays a closed 2-manifold."""
    c = np.array([[-0.8715759996677928, 0.03755246812058988, 0.5149198127644041],
                  [-0.9714576206307788, 0.25692389573258145, 0.5860473161960682]])
    r = np.array([0.1480776103548191, 0.10041045029913964])
    inv = np.argsort(perm)

    def f(p):
        q = sign * p[:, inv]  # back into the neck's own frame
        return (np.linalg.norm(q[:, None, :] - c[None], axis=2) - r[None]).min(axis=1)
    lo, hi = np.array([-1.2, -0.2, 0.2]), np.array([-0.6, 0.5, 0.9])
    lo, hi = (lo[list(perm)], hi[list(perm)]) if sign > 0 else (-hi[list(perm)], -lo[list(perm)])
    m = mesher.mesh_grid(f, lo, hi, 0.025)
    assert m.stats["cut_sheets"] >= 2  # 4 in the neck's own frame
    _check_closed(m)


def test_a_sheet_crossing_a_face_twice_is_cut_so_the_mesh_stays_manifold(monkeypatch):
    """Two balls meeting at a neck a voxel wide (from 300 random balls, where
    4 edges joined four triangles): the cells on either side of a face have
    each one sheet whose boundary crosses that face twice. One vertex each
    would meet along an edge of four triangles; both are cut in two, and the
    mesh is a 2-manifold at every edge and every vertex."""
    c = np.array([[-0.8715759996677928, 0.03755246812058988, 0.5149198127644041],
                  [-0.9714576206307788, 0.25692389573258145, 0.5860473161960682]])
    r = np.array([0.1480776103548191, 0.10041045029913964])
    f = lambda p: (np.linalg.norm(p[:, None, :] - c[None], axis=2) - r[None]).min(axis=1)  # noqa: E731
    # the tables made afresh (as the module makes them on import)
    monkeypatch.setattr(mesher, "_COMPONENT", mesher._component_table())
    monkeypatch.setattr(mesher, "_SPLIT", mesher._component_table(split=True))
    monkeypatch.setattr(mesher, "_DOUBLE_FACE", mesher._double_faces())
    m = mesher.mesh_grid(f, (-1.2, -0.2, 0.2), (-0.6, 0.5, 0.9), 0.025)
    # measured: 4 sheets cut (2 edges of four triangles without the cut)
    assert m.stats["cut_sheets"] == 4
    _check_closed(m)
    assert np.all(vertex_fans(m.triangles, len(m.vertices)) == 1)
    assert np.abs(f(m.vertices)).max() < 0.5 * 0.025
    # no cut sheet crosses a face twice; 36 uncut ones do
    face_edges = [[e for e in range(12) if all(((k >> ax) & 1) == side for k in mesher._edge_corners(e))]
                  for ax in range(3) for side in (0, 1)]

    def twice(table):
        return sum(set(np.flatnonzero(table[cfg] == s).tolist()).issuperset(on)
                   for cfg in range(256) for s in range(4) for on in face_edges)
    assert twice(mesher._COMPONENT) == 36 and twice(mesher._SPLIT) == 0


def test_the_sheet_tables_keep_their_rules():
    """The tables the mesher is built on, made afresh and checked against
    their rules from the corner signs alone: every crossing edge of a cell
    has a sheet; each sheet's edges close into one loop, passing from edge
    to edge across the cell's faces; the two cells of a face pair its
    crossings alike (a face's rule depends on the face alone); the cut
    table leaves no sheet crossing a face twice and cuts only the sheets
    that do, in two."""
    corners = [mesher._edge_corners(e) for e in range(12)]
    faces = [(ax, side, [e for e in range(12) if all(((k >> ax) & 1) == side for k in corners[e])])
             for ax in range(3) for side in (0, 1)]
    whole, cut, double = mesher._component_table(), mesher._component_table(split=True), mesher._double_faces()

    def face_pairs(table, config, ax, side, on):
        """The face's crossings grouped by sheet, as sets of the face's own corners' edges."""
        return sorted(sorted(e for e in on if table[config, e] == s) for s in set(table[config, on]) - {-1})

    for config in range(256):
        inside = [(config >> k) & 1 for k in range(8)]
        crossing = {e for e in range(12) if inside[corners[e][0]] != inside[corners[e][1]]}
        assert {e for e in range(12) if whole[config, e] >= 0} == crossing
        assert {e for e in range(12) if cut[config, e] >= 0} == crossing
        for s in set(whole[config].tolist()) - {-1}:
            edges = {e for e in crossing if whole[config, e] == s}
            # one loop: every edge of the sheet meets the sheet on both its faces
            for e in edges:
                on_faces = [on for _, _, on in faces if e in on]
                assert len(on_faces) == 2 and all(len(edges & set(on)) in (2, 4) for on in on_faces)
            assert len(edges) >= 3
        twice = [2 * ax + side for ax, side, on in faces
                 if any(set(on) <= {e for e in crossing if whole[config, e] == s} for s in range(4))]
        assert double[config] == (twice[0] if twice else -1) and len(twice) <= 1
        for ax, side, on in faces:
            assert not any(set(on) <= {e for e in crossing if cut[config, e] == s} for s in range(4))
            # the cell across the face: its corners on the face are these corners
            other = 0
            for k in range(8):
                mirror = k ^ (1 << ax)
                bit = inside[k] if (k >> ax) & 1 == side else 0
                other |= bit << mirror
            # edges of this face seen from the other cell
            mapped = {e: next(f for f in range(12) if {c ^ (1 << ax) for c in corners[e]} == set(corners[f]))
                      for e in on}
            mine = face_pairs(whole, config, ax, side, on)
            theirs = face_pairs(whole, other, ax, 1 - side, [mapped[e] for e in on])
            inverse = {v: k for k, v in mapped.items()}
            if len(on) and sum(1 for e in on if e in crossing) in (2, 4) and \
                    all(len(p) == 2 for p in mine) and all(len(p) == 2 for p in theirs):
                assert sorted(sorted(inverse[f] for f in p) for p in theirs) == mine
        # the cut table cuts a sheet in two where it crosses a face twice, else keeps the sheets
        n_whole, n_cut = len(set(whole[config].tolist()) - {-1}), len(set(cut[config].tolist()) - {-1})
        assert n_cut == n_whole + (1 if double[config] >= 0 else 0)


def test_warnings_name_thin_parts_and_bad_edges_in_the_singular_and_plural():
    empty = (np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64))
    assert mesher.Mesh(*empty, {"voxel": 0.1}).warnings() == []
    m = mesher.Mesh(*empty, {"voxel": 0.1, "non_manifold_edges": 1, "open_edges": 2}, thin=[("Needle", 0.012)])
    assert m.warnings() == [
        "'Needle' is 0.012 thick, thinner than the voxel size 0.1: the mesh may lose or thicken it",
        "1 edge joins more than two triangles: features about a voxel thin meet there (a smaller voxel separates "
        "them)",
        "2 edges are open"]
    m = mesher.Mesh(*empty, {"voxel": 0.1, "non_manifold_edges": 3, "open_edges": 1})
    assert m.warnings() == [
        "3 edges join more than two triangles: features about a voxel thin meet there (a smaller voxel separates "
        "them)", "1 edge is open"]


def test_coarse_merges_never_turn_a_triangle_against_the_surface():
    """A merge may turn a triangle at most 60 degrees from the triangle it
    first was (simplify.MIN_COS_TURN), so turns cannot add up: merged with a
    tolerance of 7.5 voxels, every triangle of a ball still faces outwards,
    its normal against the sphere's at its centroid."""
    from addon.core import simplify
    h = 0.04
    f = _sphere((0, 0, 0), 1.0)
    dense = mesher.mesh_grid(f, (-1.3,) * 3, (1.3,) * 3, h)
    v, t = simplify.simplify(dense.vertices, dense.triangles, f, 7.5 * h)
    a, b, c = (v[t[:, k]] for k in range(3))
    n = np.cross(b - a, c - a)
    centre = (a + b + c) / 3.0
    cos = np.einsum("ij,ij->i", n / np.linalg.norm(n, axis=1, keepdims=True),
                    centre / np.linalg.norm(centre, axis=1, keepdims=True))
    # measured: least cosine 0.30 over 170 triangles; checked against each
    # triangle's current normal instead of its first, one turned inwards (-0.18)
    assert len(t) < len(dense.triangles) / 20, len(t)
    assert cos.min() > 0.15, cos.min()
