# SPDX-License-Identifier: GPL-3.0-or-later
"""Convert to Mesh and ``sdf mesh``: the scene's own field (the generated
program, sampled on the GPU) meshed closed and on the float64 reference
surface, with the render's colours; files in every format; bad input
refused with nothing written."""
from __future__ import annotations

import json
import os
import struct
import subprocess
import textwrap

import numpy as np
import pytest

import reference as ref
import scenes_ref

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _closed(mesh) -> None:
    use = mesh.edge_use()
    assert len(mesh.triangles) > 0 and np.all(use == 2)
    d = np.concatenate([mesh.triangles[:, [0, 1]], mesh.triangles[:, [1, 2]], mesh.triangles[:, [2, 0]]])
    key = d[:, 0] * np.int64(len(mesh.vertices)) + d[:, 1]
    assert len(np.unique(key)) == len(key), "consistently oriented"
    assert np.all(ref.vertex_fans(mesh.triangles, len(mesh.vertices)) == 1), "one disk around each vertex"


def test_the_csg_scene_meshes_closed_on_the_reference_surface(builder, ext_mod):
    """Thirteen primitives, every operation hard and soft: the mesh is a
    closed, outward 2-manifold whose vertices lie on the float64 reference
    surface, and it encloses the reference's volume."""
    tree, size = scenes_ref.build_csg(builder)
    meshing = ext_mod("addon.blender.meshing")
    mesh = meshing.mesh_scene(builder.scene, resolution=96)
    h = mesh.stats["voxel"]
    _closed(mesh)
    d, _ = ref.scene_eval(tree, mesh.vertices)
    # the GPU's field matches the reference to 3e-6 voxels at the vertices; a
    # vertex lies off the surface where the surface bends within a voxel (the
    # ground's 0.05 rounding, soft seams): its planes meet outside it.
    # Measured: |reference| p99 0.148 voxels, max 0.757
    assert np.percentile(np.abs(d), 99) < 0.17 * h and np.abs(d).max() < 0.85 * h
    # the volume against a Monte Carlo count of the reference's inside
    lo, hi = mesh.vertices.min(axis=0) - h, mesh.vertices.max(axis=0) + h
    rng = np.random.default_rng(4)
    pts = lo + (hi - lo) * rng.random((400_000, 3))
    inside = ref.scene_eval(tree, pts)[0] < 0.0
    mc = inside.mean() * np.prod(hi - lo)
    se = np.sqrt(inside.mean() * (1 - inside.mean()) / len(pts)) * np.prod(hi - lo)
    # measured: 0.2 standard errors apart
    assert abs(mesh.signed_volume() - mc) < 4 * se + 1e-3 * mc
    # adaptivity: fewer triangles, still closed, within half a voxel more of the
    # reference at points all over the triangles
    coarse = meshing.mesh_scene(builder.scene, resolution=96, adaptivity=1.0)
    _closed(coarse)
    rng = np.random.default_rng(5)

    def off(m):
        bc = rng.dirichlet((1.0, 1.0, 1.0), size=len(m.triangles))
        return np.abs(ref.scene_eval(tree, np.einsum("tc,tcj->tj", bc, m.vertices[m.triangles]))[0]) / h
    # measured: 23,900 triangles to 1,524; max 0.74 voxels off against the dense mesh's 0.61
    assert coarse.stats["triangles_before_adaptivity"] == len(mesh.triangles)
    assert len(coarse.triangles) < len(mesh.triangles) / 10
    assert off(coarse).max() < off(mesh).max() + 0.5
    # no point moves by more than about the tolerance (half a voxel at 1), so the
    # volume changes by at most that over the area; chords of convex parts
    # shrink it (measured: by 0.07 of the bound, 2 % of the volume; 0.24 and 8 %
    # before a crease vertex was kept to sliding along its crease)
    a, b, c = (mesh.vertices[mesh.triangles[:, i]] for i in range(3))
    area = 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1).sum()
    assert 0.0 < mesh.signed_volume() - coarse.signed_volume() < 0.35 * area * 0.5 * h


def test_vertices_take_the_colours_the_render_shows(builder, ext_mod):
    red = builder.empty("Red", "PRIMITIVE", location=(-0.8, 0, 0), primitive="SPHERE", radius=0.6)
    blue = builder.empty("Blue", "PRIMITIVE", location=(0.8, 0, 0), primitive="BOX", size=(0.5, 0.5, 0.5))
    red.sdf.use_color, red.sdf.color = True, (0.9, 0.1, 0.1)
    blue.sdf.use_color, blue.sdf.color = True, (0.1, 0.2, 0.9)
    red.sdf.specular, red.sdf.roughness = 0.2, 0.7
    builder.update()
    mesh = ext_mod("addon.blender.meshing").mesh_scene(builder.scene, resolution=48)
    _closed(mesh)
    x = mesh.vertices[:, 0]
    assert (x < -0.4).sum() > 500 and (x > 0.4).sum() > 500
    assert np.abs(mesh.colors[x < -0.4] - [0.9, 0.1, 0.1]).max() < 1e-6
    assert np.abs(mesh.colors[x > 0.4] - [0.1, 0.2, 0.9]).max() < 1e-6
    # specular and roughness, to the probe's 1/1023 steps; the box keeps the defaults
    assert np.abs(mesh.shading[x < -0.4] - [0.2, 0.7]).max() <= 0.5 / 1023 + 1e-7
    assert np.abs(mesh.shading[x > 0.4] - [0.5, 0.5]).max() <= 0.5 / 1023 + 1e-7
    one = ext_mod("addon.blender.meshing").mesh_scene(builder.scene, resolution=48, object_name="Blue")
    _closed(one)
    assert np.abs(one.vertices - [0.8, 0.0, 0.0]).max() < 0.5 + 1e-3  # the box alone, sharp


def _read_ply(path):
    with open(path, "rb") as f:
        head = b""
        while not head.endswith(b"end_header\n"):
            head += f.readline()
        text = head.decode("ascii").splitlines()
        nv = int(next(l for l in text if l.startswith("element vertex")).split()[-1])
        nf = int(next(l for l in text if l.startswith("element face")).split()[-1])
        colors = "property uchar red" in text
        vdt = [("xyz", "<f4", (3,))] + ([("rgb", "u1", (3,))] if colors else [])
        v = np.frombuffer(f.read(np.dtype(vdt).itemsize * nv), dtype=vdt)
        fc = np.frombuffer(f.read(13 * nf), dtype=[("n", "u1"), ("i", "<i4", (3,))])
        assert f.read() == b""
    return v, fc


def test_every_format_writes_the_mesh_with_the_users_file_mode(tmp_path, ext_mod):
    mesh_io = ext_mod("addon.output.mesh_io")
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], dtype=np.float64)
    t = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
    c = np.array([[1, 0, 0], [0, 1, 0], [0, 0, 1], [0.5, 0.5, 0.5]])
    umask = os.umask(0o022)
    os.umask(umask)
    for ext in (".ply", ".obj", ".stl", ".glb"):
        path = str(tmp_path / f"m{ext}")
        mesh_io.write_mesh(path, v, t, c)
        assert os.stat(path).st_mode & 0o777 == 0o666 & ~umask
    pv, pf = _read_ply(tmp_path / "m.ply")
    np.testing.assert_array_equal(pv["xyz"], v)
    np.testing.assert_array_equal(pv["rgb"], [[255, 0, 0], [0, 255, 0], [0, 0, 255], [128, 128, 128]])
    np.testing.assert_array_equal(pf["i"], t)
    lines = (tmp_path / "m.obj").read_text().splitlines()
    assert [l.split()[0] for l in lines[1:]] == ["v"] * 4 + ["f"] * 4 and lines[-1] == "f 2 3 4"
    stl = (tmp_path / "m.stl").read_bytes()
    assert struct.unpack("<I", stl[80:84])[0] == 4 and len(stl) == 84 + 50 * 4
    n = np.frombuffer(stl[84:], dtype=[("n", "<f4", (3,)), ("v", "<f4", (3, 3)), ("a", "<u2")])["n"]
    np.testing.assert_allclose(n[3], np.ones(3) / np.sqrt(3), atol=1e-6)  # outward, by the winding
    glb = (tmp_path / "m.glb").read_bytes()
    magic, version, length = struct.unpack("<III", glb[:12])
    jlen = struct.unpack("<I", glb[12:16])[0]
    doc = json.loads(glb[20:20 + jlen])
    assert (magic, version, length) == (0x46546C67, 2, len(glb))
    assert doc["accessors"][0]["count"] == 4 and doc["accessors"][1]["count"] == 12
    assert "COLOR_0" in doc["meshes"][0]["primitives"][0]["attributes"]
    with pytest.raises(mesh_io.OutputError, match="unsupported output format '.fbx'"):
        mesh_io.write_mesh(str(tmp_path / "m.fbx"), v, t)
    assert sorted(os.listdir(tmp_path)) == ["m.glb", "m.obj", "m.ply", "m.stl"]


@pytest.mark.parametrize("case, args, message", [
    ("empty", [], "nothing to mesh: the scene has no SDF objects"),
    ("plane", [], "object 'Floor' is unbounded"),
    ("ball", ["--voxel", "1e-5"], "first pass over its"),
    ("ball", ["--object", "Nope"], "object 'Nope' is not an SDF root"),
    ("ball", ["--out-format"], "unrecognized arguments"),
    ("ball", ["--voxel", "0.1", "--resolution", "8"], "not allowed with argument"),
    ("ball", ["--resolution", "0"], "expected a positive whole number"),
    ("ball", ["--adaptivity", "1.5"], "expected a number from 0 to 1"),
    ("ball", ["--bounds", "1", "0", "0", "0", "1", "1"], "are not a box"),
])
def test_bad_mesh_input_exits_2_with_one_line_and_writes_nothing(builder, ext_mod, tmp_path, capsys, case, args,
                                                                 message):
    if case == "ball":
        builder.empty("Ball", "PRIMITIVE", primitive="SPHERE")
    elif case == "plane":
        builder.empty("Ball", "PRIMITIVE", primitive="SPHERE")
        builder.empty("Floor", "PRIMITIVE", primitive="PLANE")
    cli = ext_mod("addon.blender.cli")
    code = cli.main(["mesh", "--out", str(tmp_path / "m.ply"), "--scene", builder.scene.name, *args])
    err = [l for l in capsys.readouterr().err.splitlines() if l.startswith("sdf mesh: ") and "sampling" not in l]
    assert code == 2 and len(err) == 1 and message in err[0], err
    assert os.listdir(tmp_path) == []


def test_adaptivity_on_the_command_line_merges_a_boxs_faces(builder, ext_mod, tmp_path):
    builder.empty("Block", "PRIMITIVE", rotation=(0.3, 0.2, 0.1), primitive="BOX", size=(0.8, 0.6, 0.5))
    cli = ext_mod("addon.blender.cli")
    counts = []
    for extra in ([], ["--adaptivity", "1"]):
        out = tmp_path / f"m{len(counts)}.ply"
        assert cli.main(["mesh", "--out", str(out), "--scene", builder.scene.name, "--resolution", "32",
                         *extra]) == 0
        counts.append(len(_read_ply(out)[1]))
    # measured: 5,092 triangles to 18
    assert counts[1] < counts[0] / 20


def test_unwritable_and_unknown_outputs_are_refused_before_meshing(builder, ext_mod, tmp_path, capsys):
    builder.empty("Ball", "PRIMITIVE", primitive="SPHERE")
    cli = ext_mod("addon.blender.cli")
    for out, message in ((tmp_path / "no" / "m.ply", "does not exist"), (tmp_path / "m.fbx", "'.fbx'")):
        assert cli.main(["mesh", "--out", str(out), "--scene", builder.scene.name]) == 2
        err = capsys.readouterr().err
        assert message in err and "sampling" not in err
    assert os.listdir(tmp_path) == []


def test_the_launcher_meshes_a_scene_script(tmp_path):
    scene = tmp_path / "scene.py"
    scene.write_text(textwrap.dedent("""
        import bpy
        s = bpy.data.objects.new("Ball", None)
        bpy.context.scene.collection.objects.link(s)
        s.sdf.kind, s.sdf.primitive, s.sdf.radius = "PRIMITIVE", "SPHERE", 1.0
    """))
    out = tmp_path / "ball.ply"
    res = subprocess.run([os.path.join(ROOT, "sdf"), "mesh", str(scene), "--out", str(out), "--resolution", "32"],
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    assert "sdf mesh: wrote" in res.stdout and "sdf mesh: sampling" in res.stderr
    v, f = _read_ply(out)
    r = np.linalg.norm(v["xyz"].astype(np.float64), axis=1)
    # measured: radius within 0.0007 of 1 (a voxel is 0.0625)
    assert len(f) > 1000 and np.abs(r - 1.0).max() < 0.005
    assert sorted(os.listdir(tmp_path)) == ["ball.ply", "scene.py"]


def test_convert_to_mesh_makes_a_coloured_mesh_object_of_the_active_tree(builder, ext_mod):
    """Object ▸ Convert ▸ Convert SDF to Mesh: the active object's tree (its
    top SDF object) becomes a new, selected mesh object whose colour
    attribute the material shows; other trees and the SDF objects stay."""
    import bpy

    scene = builder.scene
    cut = builder.empty("Cut", "OPERATION", operation="DIFFERENCE")
    block = builder.empty("Block", "PRIMITIVE", parent=cut, primitive="BOX", size=(0.6, 0.6, 0.6))
    builder.empty("Hole", "PRIMITIVE", parent=cut, location=(0, 0, 0.6), primitive="SPHERE", radius=0.4)
    builder.empty("Far", "PRIMITIVE", location=(5, 0, 0), primitive="SPHERE")
    block.sdf.use_color, block.sdf.color = True, (0.2, 0.6, 0.3)
    builder.update()
    layer = scene.view_layers[0]
    with bpy.context.temp_override(scene=scene, view_layer=layer, collection=scene.collection,
                                   active_object=block, object=block):
        layer.objects.active = block
        assert bpy.ops.sdf.convert_to_mesh(resolution=40) == {"FINISHED"}
        obj = layer.objects.active
    builder.objects.append(obj)
    assert obj.type == "MESH" and obj.name == "Cut Mesh" and obj.select_get(view_layer=layer)
    me = obj.data
    v = np.empty(3 * len(me.vertices))
    me.vertices.foreach_get("co", v)
    v = v.reshape(-1, 3)
    assert np.abs(v).max() < 0.6 + 1e-3, "only the active tree, not 'Far'"
    assert len(me.polygons) > 500 and all(len(p.vertices) == 3 for p in me.polygons[:50])
    rgba = np.empty(4 * len(me.vertices))
    me.color_attributes["SDF Color"].data.foreach_get("color", rgba)
    rgb = rgba.reshape(-1, 4)[:, :3]
    # the block's colour on its faces, the cutter's (the default clay) on the cut, as the render shows them
    to_hole = np.linalg.norm(v - [0, 0, 0.6], axis=1)
    clay = ext_mod("addon.core.ir").DEFAULT_SURFACE[:3]
    bowl = (np.abs(to_hole - 0.4) < 0.01) & (v[:, 2] < 0.5)  # the cut face, away from its rim
    assert (to_hole > 0.45).sum() > 300 and bowl.sum() > 50
    assert np.abs(rgb[to_hole > 0.45] - [0.2, 0.6, 0.3]).max() < 1e-6
    assert np.abs(rgb[bowl] - clay).max() < 1e-6
    mat = me.materials[0]
    link = next(l for l in mat.node_tree.links if l.to_socket.name == "Base Color")
    assert link.from_node.type == "VERTEX_COLOR" and link.from_node.layer_name == "SDF Color"
    assert scene.objects.get("Block") is not None and scene.objects.get("Far") is not None
    # Adaptivity in the redo panel: the block's flat faces merge (measured 7,100 triangles to 124)
    with bpy.context.temp_override(scene=scene, view_layer=layer, collection=scene.collection,
                                   active_object=block, object=block):
        layer.objects.active = block
        assert bpy.ops.sdf.convert_to_mesh(resolution=40, adaptivity=1.0) == {"FINISHED"}
        coarse = layer.objects.active
    builder.objects.append(coarse)
    assert coarse.name == "Cut Mesh.001" and len(coarse.data.polygons) < len(me.polygons) / 20
    bpy.data.materials.remove(mat)
    ops = ext_mod("addon.blender.operators")
    assert ops._object_convert_menu in bpy.types.VIEW3D_MT_object_convert._dyn_ui_initialize()
    assert ops._node_menu in bpy.types.NODE_MT_node._dyn_ui_initialize()


def test_given_bounds_clip_and_close_an_unbounded_floor(builder, ext_mod):
    """A ball on a plane, meshed in a given box: the floor becomes the box's
    lower half, closed, with the ball on it."""
    builder.empty("Ball", "PRIMITIVE", location=(0, 0, 0.5), primitive="SPHERE", radius=0.5)
    builder.empty("Floor", "PRIMITIVE", primitive="PLANE")
    builder.update()
    mesh = ext_mod("addon.blender.meshing").mesh_scene(builder.scene, resolution=40, bounds=(-1, -1, -1, 1, 1, 1.5))
    _closed(mesh)
    v = mesh.vertices
    assert v.min(axis=0) == pytest.approx([-1, -1, -1], abs=1e-3) and v[:, 2].max() == pytest.approx(1.0, abs=0.01)
    # the floor block (2 x 2 x 1) and the ball resting on it (measured 4.5265 against 4.5236)
    assert mesh.signed_volume() == pytest.approx(4.0 + 4 / 3 * np.pi * 0.125, rel=0.002)


def test_parts_thinner_than_a_voxel_are_named(builder, ext_mod, tmp_path, capsys):
    builder.empty("Ball", "PRIMITIVE", primitive="SPHERE", radius=1.0)
    builder.empty("Wire", "PRIMITIVE", location=(0, 0, 1.2), rotation=(0, 1.5708, 0), scale=(0.5, 0.5, 0.5),
                  primitive="CYLINDER", radius=0.02, height=2.0)  # 0.02 thick in the world
    cli = ext_mod("addon.blender.cli")
    out = tmp_path / "m.obj"
    assert cli.main(["mesh", "--out", str(out), "--scene", builder.scene.name, "--resolution", "24"]) == 0
    err = capsys.readouterr().err
    assert "sdf mesh: warning: 'Wire' is 0.02 thick, thinner than the voxel size" in err and "'Ball'" not in err
    assert out.is_file()


def test_large_scenes_are_sampled_by_the_data_evaluator(builder, ext_mod, monkeypatch):
    """300 balls: the cost model picks the data-driven evaluator for the
    probe (its compile does not grow with the scene), and the mesh lies on
    the balls."""
    rng = np.random.default_rng(3)
    centres = rng.uniform(-3, 3, (300, 3))
    for i, c in enumerate(centres):
        builder.empty(f"B{i:03d}", "PRIMITIVE", location=tuple(c), primitive="SPHERE", radius=0.3)
    builder.update()
    meshing = ext_mod("addon.blender.meshing")
    variants = []
    real = meshing.generate
    monkeypatch.setattr(meshing, "generate", lambda *a, **k: variants.append(k.get("values")) or real(*a, **k))
    mesh = meshing.mesh_scene(builder.scene, resolution=96)
    assert variants == ["data"]  # one colour: no colour program
    # a closed 2-manifold, where balls meet at necks a voxel wide (three of
    # its 108,147 edges joined four triangles before the sheets crossing a
    # face twice were cut: measured 6 cut)
    _closed(mesh)
    assert mesh.stats["cut_sheets"] > 0 and mesh.warnings() == []
    d = np.min(np.linalg.norm(mesh.vertices[:, None, :] - centres[None], axis=2), axis=1) - 0.3
    h = mesh.stats["voxel"]
    # measured: p99 0.125 voxels, max 1.07, where balls of 2.7 voxels' radius
    # meet at shallow angles: the crossings' planes there meet off the crease
    assert np.percentile(np.abs(d), 99) < 0.15 * h and np.abs(d).max() < 1.2 * h


def test_the_live_proxy_follows_edits_in_short_steps_and_ignores_its_own(builder, ext_mod, monkeypatch):
    """scene.sdf.mesh_proxy: a mesh object of the SDF scene that a timer
    re-meshes in ticks of a few milliseconds after each edit; an update that
    leaves the field as it was (the proxy's own, a selection) re-meshes
    nothing; switched off, the proxy is gone."""
    import bpy

    proxy = ext_mod("addon.blender.proxy")
    scene = builder.scene
    ball = builder.empty("Ball", "PRIMITIVE", primitive="SPHERE", radius=1.0)
    builder.update()

    def settle() -> int:
        ticks = 0
        while proxy.tick() is not None:
            ticks += 1
            assert ticks < 500
        return ticks

    monkeypatch.setattr(proxy, "TICK_SECONDS", 0.0)  # a tick does one step: the steps are counted
    scene.sdf.proxy_resolution = 32
    scene.sdf.mesh_proxy = True
    # read, bricks, sampling, three axes of crossings, vertices, colours
    assert settle() >= 7, "the re-mesh is spread over several ticks"
    obj = proxy.proxy_object(scene)
    assert obj is not None and obj.type == "MESH" and obj.hide_select
    builder.objects.append(obj)

    def vertices():
        v = np.empty(3 * len(obj.data.vertices))
        obj.data.vertices.foreach_get("co", v)
        return v.reshape(-1, 3)

    r = np.linalg.norm(vertices(), axis=1)
    assert len(r) > 500 and np.abs(r - 1.0).max() < 0.01
    ball.location.x = 2.0
    builder.update()
    proxy.request(scene)
    settle()
    assert obj.name in scene.objects and np.abs(np.linalg.norm(vertices() - [2, 0, 0], axis=1) - 1.0).max() < 0.01
    data = obj.data
    proxy.request(scene)  # nothing changed: the read finds the same field
    settle()
    assert obj.data == data
    before = len(obj.data.vertices)
    scene.sdf.proxy_resolution = 24  # a new resolution meshes again, whatever the field
    settle()
    assert len(obj.data.vertices) < 0.7 * before
    proxy.on_update(scene, type("Depsgraph", (), {"updates": [type("Update", (), {"id": obj})()]})())
    assert scene.name not in proxy._dirty, "the proxy's own update is no edit"
    meshes = len(bpy.data.meshes)
    scene.sdf.mesh_proxy = False
    builder.objects.remove(obj)
    assert proxy.proxy_object(scene) is None and len(bpy.data.meshes) == meshes - 1
