# SPDX-License-Identifier: GPL-3.0-or-later
"""Object ids: the Object Index pass and click-to-select.

The reference is independent of the shader: the float64 oracle traces the
scene, and at its hit point the surface hit is the leaf (or instance) whose
own exact distance is smallest there (zero on a hard CSG surface, the nearer
operand across a soft seam). The Object Index pass is also rendered by
Cycles from mesh twins of the same objects with the same Pass Index.
"""
from __future__ import annotations

import os
import tempfile

import bpy
import numpy as np
import OpenImageIO as oiio

import cycles_ref
import reference as ref
import scenes_ref
from test_engine import _layers, _multilayer
from test_viewport import camera_matrices


def _instances(builder):
    """Four collection instances of one ball (the instance loop's table)
    standing on the CSG scene's ground, where nothing else is."""
    coll = bpy.data.collections.new("pick balls")
    builder.scene.collection.children.link(coll)
    ball = builder.empty("pick ball", "PRIMITIVE", primitive="SPHERE", radius=0.25)
    builder.scene.collection.objects.unlink(ball)
    coll.objects.link(ball)
    builder.scene.view_layers[0].layer_collection.children[coll.name].exclude = True
    out = []
    for i in range(4):
        inst = builder.empty(f"Ball instance {i}", "NONE", location=(0.2 + 0.6 * i, -2.7, -0.75))
        inst.instance_type = "COLLECTION"
        inst.instance_collection = coll
        out.append(inst)
    return coll, out


def _scene(builder):
    """build_csg's thirteen primitives (every operation, hard and soft) and
    the instances, each object with its own Pass Index; returns the oracle's
    tree and its pickable parts: (object, reference primitive)."""
    tree, _ = scenes_ref.build_csg(builder)
    coll, instances = _instances(builder)
    builder.update()
    parts = [(o, scenes_ref.prim(o)) for o in builder.objects if o.sdf.kind == "PRIMITIVE" and o.name != "pick ball"]
    for inst in instances:
        m = scenes_ref.matrix(inst)
        parts.append((inst, ref.Prim("SPHERE", dict(radius=0.25), m)))
    tree = ref.Op("UNION", [tree] + [p for o, p in parts if o in instances])
    for i, (o, _) in enumerate(parts):
        o.pass_index = 3 * i + 2  # not the pick ids' order: the lookup is tested too
    return tree, parts, coll


def _expected(builder, tree, parts, w, h, labels=None):
    """Each pixel's expected Pass Index (``labels``' value where given; 0
    on a miss) and where it is
    decidable: off silhouettes and id edges, and not where two parts' own
    distances at the hit are within 0.02 (a soft seam)."""
    o, d = scenes_ref.camera_rays(builder.scene, w, h)
    hit, t, p, _ = ref.trace(tree, o.reshape(-1, 3), d.reshape(-1, 3), 100.0, scale=5.0)
    dist = np.full((len(parts), len(t)), np.inf)
    for i, (_, prim) in enumerate(parts):
        dist[i, hit] = np.abs(ref.prim_eval(prim.kind, prim.params, prim.matrix, p[hit])[0])
    order = np.sort(dist, axis=0)
    index = np.array(labels if labels is not None else [obj.pass_index for obj, _ in parts], dtype=np.float64)
    expected = np.where(hit, index[np.argmin(dist, axis=0)], 0.0).reshape(h, w)
    with np.errstate(invalid="ignore"):  # misses: inf - inf
        clear = (~hit | (order[1] - order[0] > 0.02)).reshape(h, w)
    edges = scenes_ref.silhouette_band(expected > 0)
    for v in np.unique(expected):
        edges |= scenes_ref.silhouette_band(expected == v)
    return expected, clear & ~edges


def test_object_index_pass_names_the_surface_hit(builder, ext_mod):
    """The bake's Object Index pass against the oracle: every decidable
    pixel (70,095 of 76,800, all 18 parts seen) holds the Pass Index of the
    part hit, the cutter on a cut face, the instancer on an instance."""
    tree, parts, coll = _scene(builder)
    try:
        w, h = 320, 240
        render_scene = ext_mod("addon.blender.bake").render_scene
        result, _ = render_scene(builder.scene, samples=1, object_index=True)
        expected, decidable = _expected(builder, tree, parts, w, h)
        assert decidable.sum() > 65000  # measured 70,095 of 76,800
        seen = np.unique(expected[decidable & (expected > 0)])
        assert len(seen) == len(parts) == 18, seen  # every part is seen somewhere
        wrong = decidable & (result.object_index != expected)
        # measured 0 wrong pixels
        assert wrong.sum() == 0, f"{wrong.sum()} pixels name another object, e.g. {np.argwhere(wrong)[:5]}"
        # the instance loop's ids: each instancer seen
        for inst in [o for o, _ in parts if o.instance_type == "COLLECTION"]:
            assert (result.object_index == inst.pass_index).sum() > 300, inst.name  # measured 362 to 432
        channels = ext_mod("addon.blender.bake").exr_channels(result)
        np.testing.assert_array_equal(channels["id"], result.object_index)  # the EXR's channel
        plain, _ = render_scene(builder.scene, samples=1, object_index=False)
        assert plain.object_index is None
        # the id walk changes no other output
        np.testing.assert_array_equal(plain.depth, result.depth)
        np.testing.assert_array_equal(plain.color, result.color)
    finally:
        bpy.data.collections.remove(coll)


def test_object_index_through_culled_groups(builder, ext_mod):
    """24 balls in one union, culled by bounding spheres (each group keeps
    the id of the nearest of its members): the Object Index pass against
    the oracle, with culling on, as with it off."""
    parts = []
    for i in range(24):
        x, y = i % 6, i // 6
        ball = builder.empty(f"Grid ball {i}", "PRIMITIVE", location=(0.8 * x - 2.0, 0.8 * y - 1.2, 0.1 * (i % 3)),
                             primitive="SPHERE", radius=0.3 + 0.03 * (i % 4))
        ball.pass_index = 40 + i
        parts.append((ball, None))
    builder.camera((0.6, -5.0, 4.5), scenes_ref.look_at((0.6, -5.0, 4.5), (0, 0, 0)), lens=45, width=160, height=120)
    builder.update()
    parts = [(o, scenes_ref.prim(o)) for o, _ in parts]
    tree = ref.Op("UNION", [p for _, p in parts])
    expected, decidable = _expected(builder, tree, parts, 160, 120)
    render_scene = ext_mod("addon.blender.bake").render_scene
    for culling in (True, False):
        builder.scene.sdf.culling = culling
        result, _ = render_scene(builder.scene, samples=1, object_index=True)
        assert len(np.unique(expected[decidable & (expected > 0)])) == 24
        wrong = decidable & (result.object_index != expected)
        assert wrong.sum() == 0, (culling, wrong.sum())  # measured 0 both ways


def test_object_index_on_a_meta_surface_is_the_largest_weight(builder, ext_mod):
    """The paper's meta-surface (five operands, the ground among them): a
    pixel's object is the operand of the largest kernel weight, the
    nearest one at the oracle's hit, wherever the two nearest differ by
    more than 0.02."""
    tree, _ = scenes_ref.build_meta(builder)
    parts = [(o, scenes_ref.prim(o)) for o in builder.objects if o.sdf.kind == "PRIMITIVE"]
    for i, (o, _) in enumerate(parts):
        o.pass_index = 10 + i
    w, h = 240, 180
    expected, decidable = _expected(builder, tree, parts, w, h)
    result, _ = ext_mod("addon.blender.bake").render_scene(builder.scene, samples=1, object_index=True)
    assert len(np.unique(expected[decidable & (expected > 0)])) == 5
    assert (decidable & (expected > 0)).sum() > 40000  # measured 41,474 of 43,200
    wrong = decidable & (result.object_index != expected)
    # measured 0 (921 with the pairwise weights the colours use, the running sum against the next)
    assert wrong.sum() == 0, f"{wrong.sum()} pixels name another operand"


def test_pick_selects_the_object_under_the_pixel(builder, ext_mod):
    """pick() at pixels of the scene camera's view names the part the
    oracle says is there, and nothing on the sky; select_object selects it
    as a click does (alone and active; Shift toggles)."""
    tree, parts, coll = _scene(builder)
    try:
        pick = ext_mod("addon.blender.pick")
        w, h = 160, 120
        expected, decidable = _expected(builder, tree, parts, w, h)
        vm, pm = camera_matrices(builder.scene, w, h)
        by_index = {o.pass_index: o.name for o, _ in parts}
        rng = np.random.default_rng(7)
        rows, cols = np.nonzero(decidable & (expected > 0))
        chosen = rng.choice(len(rows), 24, replace=False)
        for r, c in zip(rows[chosen], cols[chosen]):
            # rows top to bottom in the images, pixels from the bottom in a region
            got = pick.pick(builder.scene, vm, pm, w, h, int(c), int(h - 1 - r))
            assert got == by_index[int(expected[r, c])], (r, c)
        rows, cols = np.nonzero(decidable & (expected == 0))
        r, c = rows[0], cols[0]
        assert pick.pick(builder.scene, vm, pm, w, h, int(c), int(h - 1 - r)) is None

        layer = builder.scene.view_layers[0]
        a, b = parts[0][0], parts[3][0]
        assert pick.select_object(layer, a)
        assert a.select_get(view_layer=layer) and layer.objects.active == a
        assert pick.select_object(layer, b)
        assert b.select_get(view_layer=layer) and not a.select_get(view_layer=layer)
        assert pick.select_object(layer, a, extend=True)
        assert a.select_get(view_layer=layer) and b.select_get(view_layer=layer) and layer.objects.active == a
        assert pick.select_object(layer, a, extend=True)
        assert not a.select_get(view_layer=layer)
        b.hide_select = True
        assert not pick.select_object(layer, b)
    finally:
        bpy.data.collections.remove(coll)


def _index_pass(scene, path) -> np.ndarray:
    """F12 of ``scene`` written as a multilayer EXR: its Object Index pass,
    rows top to bottom."""
    _multilayer(scene, path)
    scene.view_layers[0].use_pass_object_index = True
    with bpy.context.temp_override(scene=scene):
        assert bpy.ops.render.render(write_still=True, scene=scene.name) == {"FINISHED"}
    passes = _layers(path)
    name = "Object Index" if bpy.app.version >= (5, 0, 0) else "IndexOB"  # as Cycles names it
    assert name in passes, sorted(passes)
    return passes[name][..., 0].astype(np.float64)


def test_object_index_pass_matches_cycles(builder, ext_mod, tmp_path):
    """Three balls and a floor, each with its own Pass Index: the SDF
    engine's Object Index pass (F12, through the view layer's setting)
    against Cycles' of their mesh twins, off the silhouettes."""
    e = builder.empty
    spheres = [e("Index ball A", "PRIMITIVE", location=(-1.3, 0.0, 0.0), primitive="SPHERE", radius=0.9),
               e("Index ball B", "PRIMITIVE", location=(0.4, 0.6, 0.2), primitive="SPHERE", radius=1.1),
               e("Index ball C", "PRIMITIVE", location=(1.6, -0.8, -0.3), primitive="SPHERE", radius=0.6)]
    floor = e("Index floor", "PRIMITIVE", location=(0, 0, -0.9), primitive="PLANE")
    builder.camera((3.0, -6.0, 3.0), scenes_ref.look_at((3.0, -6.0, 3.0), (0, 0, -0.2)), lens=40, width=96, height=72)
    builder.update()
    shapes = []
    for i, o in enumerate(spheres + [floor]):
        o.pass_index = [5, 9, 2, 7][i]
        m = scenes_ref.matrix(o)
        if o.sdf.primitive == "SPHERE":
            m = m @ np.diag([o.sdf.radius] * 3 + [1.0])
        shapes.append(("SPHERE" if o in spheres else "PLANE", m, (0.5, 0.5, 0.5), 0.0, 0.5))
    builder.scene.render.engine = ext_mod("addon.blender.engine").ENGINE_ID
    builder.scene.sdf.samples = 1
    ours = _index_pass(builder.scene, tmp_path / "sdf.exr")
    twin = cycles_ref.Twin(builder.scene, shapes, samples=1)
    try:
        for made, o in zip(twin.made, spheres + [floor]):
            made.pass_index = o.pass_index
        cycles = _index_pass(twin.twin, tmp_path / "cycles.exr")
    finally:
        twin.remove()
    edges = np.zeros(cycles.shape, bool)
    for v in np.unique(cycles):
        edges |= scenes_ref.silhouette_band(cycles == v)
    compared = ~edges
    assert compared.sum() > 6000  # measured 6,386 of 6,912
    assert set(np.unique(cycles[compared])) == {5.0, 9.0, 2.0, 7.0}  # the four objects (the floor fills the rest)
    differ = compared & (ours != cycles)
    assert differ.sum() == 0, f"{differ.sum()} pixels differ from Cycles"  # measured 0


def test_click_and_shift_click_are_bound_in_the_3d_view(ext):
    """The add-on's key configuration binds the pick to a click and a
    Shift+click (extend) in the 3D view."""
    km = bpy.context.window_manager.keyconfigs.addon.keymaps["3D View"]
    items = [i for i in km.keymap_items if i.idname == "sdf.select_pick"]
    assert sorted((i.type, i.value, bool(i.shift), bool(i.properties.extend)) for i in items) == [
        ("LEFTMOUSE", "CLICK", False, False), ("LEFTMOUSE", "CLICK", True, True)]


def test_pick_node_names_the_node_of_a_node_tree_object(builder, ext_mod):
    """On a node-tree object, the click also names the node of its tree
    whose part is under the pixel: a shape node, or the Group node holding
    a group's part. Against the oracle's nearest part at 20 pixels."""
    from mathutils import Euler, Matrix, Vector

    part = bpy.data.node_groups.new("Pick part", "SDFNodeTree")
    tree = bpy.data.node_groups.new("Pick tree", "SDFNodeTree")
    try:
        p_out = part.nodes.new("SDFNodeOutput")
        torus = part.nodes.new("SDFNodeTorus")
        torus.radius, torus.minor_radius = 0.6, 0.2
        part.links.new(torus.outputs[0], p_out.inputs[0])
        out = tree.nodes.new("SDFNodeOutput")
        union = tree.nodes.new("SDFNodeUnion")
        ball = tree.nodes.new("SDFNodeSphere")
        ball.name, ball.radius = "Ball", 0.7
        box = tree.nodes.new("SDFNodeBox")
        box.name, box.size = "Block", (0.5, 0.5, 0.5)
        group = tree.nodes.new("SDFNodeGroup")
        group.name, group.node_tree = "Ring", part
        placed = []
        for node, at in ((ball, (-1.4, 0.0, 0.0)), (box, (0.0, 0.0, 0.0)), (group, (1.4, 0.0, 0.3))):
            xf = tree.nodes.new("SDFNodeTransform")
            xf.translation = at
            tree.links.new(node.outputs[0], xf.inputs[0])
            placed.append(xf)
        for xf in placed:
            tree.links.new(xf.outputs[0], union.inputs[0])
        tree.links.new(union.outputs[0], out.inputs[0])
        owner = builder.empty("Pick owner", "NODES", location=(0.2, 0.5, 0.0), rotation=(0.0, 0.0, 0.3))
        owner.sdf.node_tree = tree
        builder.camera((0.0, -6.0, 2.5), scenes_ref.look_at((0.0, -6.0, 2.5), (0, 0, 0)), lens=40, width=160,
                       height=120)
        builder.update()
        m = scenes_ref.matrix(owner)

        def at(loc):
            return m @ np.array(Matrix.Translation(Vector(loc)))

        prims = [ref.Prim("SPHERE", dict(radius=0.7), at((-1.4, 0, 0))),
                 ref.Prim("BOX", dict(size=(0.5, 0.5, 0.5), rounding=0.0), at((0, 0, 0))),
                 ref.Prim("TORUS", dict(radius=0.6, minor_radius=0.2), at((1.4, 0, 0.3)))]
        names = ["Ball", "Block", "Ring"]
        parts = [(None, p) for p in prims]
        expected, decidable = _expected(builder, ref.Op("UNION", prims), parts, 160, 120, labels=[1, 2, 3])
        pick = ext_mod("addon.blender.pick")
        vm, pm = camera_matrices(builder.scene, 160, 120)
        rng = np.random.default_rng(3)
        for label in (1, 2, 3):
            rows, cols = np.nonzero(decidable & (expected == label))
            assert len(rows) > 100  # each part is well in view
            for k in rng.choice(len(rows), 7, replace=False):
                x, y = int(cols[k]), int(120 - 1 - rows[k])
                assert pick.pick(builder.scene, vm, pm, 160, 120, x, y) == "Pick owner"
                assert pick.pick_node(builder.scene, owner, vm, pm, 160, 120, x, y) == names[label - 1]
        assert pick.select_node(tree, "Block") and tree.nodes.active == box and box.select and not ball.select
    finally:
        bpy.data.node_groups.remove(tree)
        bpy.data.node_groups.remove(part)
