# SPDX-License-Identifier: GPL-3.0-or-later
"""SDF node trees: random trees built both ways (objects and nodes) give
the same field, and both agree with the float64 reference; operand order is
the order of the links, never of names; many objects share one tree's code;
Object Info and keyframes drive parts; bad trees are reported on the node."""
from __future__ import annotations

import math
import re

import bpy
import numpy as np
from hypothesis import HealthCheck, given, settings, strategies as st

import reference as ref
from core import glsl_cpu

_SHAPES = {
    "SPHERE": lambda d: dict(radius=d(st.floats(0.2, 1.5))),
    "BOX": lambda d: dict(size=tuple(d(st.floats(0.2, 1.2)) for _ in range(3)), rounding=d(st.floats(0.0, 0.2))),
    "TORUS": lambda d: dict(radius=d(st.floats(0.5, 1.2)), minor_radius=d(st.floats(0.05, 0.45))),
    "CYLINDER": lambda d: dict(radius=d(st.floats(0.2, 1.0)), height=d(st.floats(0.2, 2.0))),
    "CAPSULE": lambda d: dict(radius=d(st.floats(0.1, 0.6)), height=d(st.floats(0.2, 2.5))),
}
_LABEL = {"SPHERE": "Sphere", "BOX": "Box", "TORUS": "Torus", "CYLINDER": "Cylinder", "CAPSULE": "Capsule"}
_OP_LABEL = {"UNION": "Union", "INTERSECTION": "Intersection", "DIFFERENCE": "Difference", "META": "Meta"}


def _euler_matrix(rot) -> np.ndarray:
    """XYZ Euler as Blender defines it: X first, then Y, then Z (R = Rz Ry Rx)."""
    cx, sx, cy, sy, cz, sz = math.cos(rot[0]), math.sin(rot[0]), math.cos(rot[1]), math.sin(rot[1]), \
        math.cos(rot[2]), math.sin(rot[2])
    rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    return rz @ ry @ rx


def _trs(loc, rot, scale) -> np.ndarray:
    m = np.eye(4)
    m[:3, :3] = _euler_matrix(rot) * np.asarray(scale)[None, :]
    m[:3, 3] = loc
    return m


@st.composite
def _placement(draw):
    loc = tuple(draw(st.floats(-1.5, 1.5)) for _ in range(3))
    rot = tuple(draw(st.floats(-3.0, 3.0)) for _ in range(3))
    scale = tuple(draw(st.floats(0.5, 1.8)) for _ in range(3))
    return loc, rot, scale


@st.composite
def _tree(draw, depth=0):
    """('prim', shape, params, placement) or ('op', op, blend, children)."""
    if depth >= 2 or draw(st.booleans()):
        shape = draw(st.sampled_from(sorted(_SHAPES)))
        return ("prim", shape, _SHAPES[shape](draw), draw(_placement()))
    op = draw(st.sampled_from(sorted(_OP_LABEL)))
    blend = draw(st.sampled_from((0.0, 0.15, 0.6))) if op != "META" else draw(st.sampled_from((0.3, 0.6)))
    return ("op", op, blend, draw(st.lists(_tree(depth + 1), min_size=1, max_size=3)))


def _link_in_order(tree, sources, socket):
    """Link ``sources`` into a multi-input socket so that socket.links (the
    editor's order, top to bottom) lists them in this order."""
    for node in sources:
        tree.links.new(node.outputs[0], socket)
    got = [link.from_node for link in socket.links]
    if got != list(sources):
        for link in list(socket.links):
            tree.links.remove(link)
        for node in reversed(sources):
            tree.links.new(node.outputs[0], socket)
    assert [link.from_node for link in socket.links] == list(sources)


def _as_nodes(tree, spec, counter):
    """The nodes for ``spec`` in ``tree``; returns the node whose output gives it."""
    counter[0] += 1
    if spec[0] == "prim":
        _, shape, params, (loc, rot, scale) = spec
        prim = tree.nodes.new(f"SDFNode{_LABEL[shape]}")
        for k, v in params.items():
            setattr(prim, k, v)
        xf = tree.nodes.new("SDFNodeTransform")
        xf.translation, xf.rotation, xf.scale = loc, rot, scale
        tree.links.new(prim.outputs[0], xf.inputs[0])
        return xf
    _, op, blend, children = spec
    node = tree.nodes.new(f"SDFNode{_OP_LABEL[op]}")
    node.blend = blend
    # names that sort against the link order: only the links may order operands
    kids = [_as_nodes(tree, c, counter) for c in children]
    for i, k in enumerate(kids):
        k.name = f"z{len(kids) - i:03d}_{counter[0]}"
    _link_in_order(tree, kids, node.inputs[0])
    return node


def _as_objects(builder, spec, parent, counter):
    counter[0] += 1
    name = f"n{counter[0]:04d}"
    if spec[0] == "prim":
        _, shape, params, (loc, rot, scale) = spec
        return builder.empty(name, "PRIMITIVE", location=loc, rotation=rot, scale=scale, parent=parent,
                             primitive=shape, **params)
    _, op, blend, children = spec
    obj = builder.empty(name, "OPERATION", parent=parent, operation=op, blend=blend)
    for i, c in enumerate(children):
        child = _as_objects(builder, c, obj, counter)
        child.sdf.order = i + 1  # explicit order: the spec's
    return obj


def _as_ref(spec, owner: np.ndarray):
    if spec[0] == "prim":
        _, shape, params, placement = spec
        return ref.Prim(shape, dict(params), owner @ _trs(*placement))
    _, op, blend, children = spec
    return ref.Op(op, [_as_ref(c, owner) for c in children], blend)


def _map_cpu(ext_mod, scene_tree):
    codegen = ext_mod("addon.core.codegen")
    program = codegen.generate(scene_tree, entry="probe", values="constant")
    texels = program.texels_at(np.zeros(3))
    uniforms = {"scene_data": texels.astype(np.float64)} if program.has_texture else {}
    return glsl_cpu.Program(program.typedef_source + program.fragment_source, uniforms=uniforms), program


def _new_tree(name="SDF Nodes"):
    tree = bpy.data.node_groups.new(name, "SDFNodeTree")
    out = tree.nodes.new("SDFNodeOutput")
    return tree, out


def _read(builder, ext_mod):
    rs = ext_mod("addon.blender.read_scene")
    builder.update()
    return rs.read_tree(builder.scene, rs.depsgraph_for(builder.scene))


def _read_each(builder, ext_mod, first, second):
    """The scene read with only ``first`` of the two shown, then only ``second``."""
    reads = []
    for shown, hidden in ((first, second), (second, first)):
        shown.hide_viewport, hidden.hide_viewport = False, True
        reads.append(_read(builder, ext_mod))
    return reads


# a rigid placement: a tree's blend radii are in its own units, scaled with
# the object drawing it, where an object's are in world units
_OWNER = ((0.3, -0.2, 0.5), (0.4, -0.7, 1.1), (1.0, 1.0, 1.0))


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(spec=_tree(), seed=st.integers(0, 2**31))
def test_random_trees_as_objects_and_as_nodes_give_one_field(builder, ext_mod, spec, seed):
    """A random tree built as objects and as nodes: the generated map() of
    each, run in float64, agrees to float32 rounding, and both match the
    float64 reference of the spec (operands in the links' order, which the
    node names sort against)."""
    root = builder.empty("root", "OPERATION", location=_OWNER[0], rotation=_OWNER[1], scale=_OWNER[2],
                         operation="UNION")
    _as_objects(builder, spec, root, [0])
    tree, out = _new_tree()
    try:
        owner = builder.empty("owner", "NODES", location=_OWNER[0], rotation=_OWNER[1], scale=_OWNER[2])
        owner.sdf.node_tree = tree
        tree.links.new(_as_nodes(tree, spec, [0]).outputs[0], out.inputs[0])
        owner.hide_viewport = True
        objects_tree = _read(builder, ext_mod)
        owner.hide_viewport, root.hide_viewport = False, True
        nodes_tree = _read(builder, ext_mod)
        assert not [p for p in nodes_tree.problems if p.fatal]
        cpu_objects, _ = _map_cpu(ext_mod, objects_tree)
        cpu_nodes, program = _map_cpu(ext_mod, nodes_tree)
        assert "asm0" in program.fragment_source  # the tree is an assembly, placed by the object
        pts = np.random.default_rng(seed).uniform(-3.0, 3.0, size=(10, 3)) + np.asarray(_OWNER[0])
        a = np.array([cpu_objects.call("map", p) for p in pts])
        b = np.array([cpu_nodes.call("map", p) for p in pts])
        np.testing.assert_allclose(b, a, rtol=2e-6, atol=2e-6)  # measured: within 1e-6 (float32 literals)
        expected = ref.scene_eval(_as_ref(spec, _trs(*_OWNER)), pts)[0]
        np.testing.assert_allclose(b, expected, rtol=1e-5, atol=1e-5)
    finally:
        bpy.data.node_groups.remove(tree)
        for o in [o for o in builder.objects if o.name in bpy.data.objects]:
            bpy.data.objects.remove(o)
        builder.objects.clear()


def _simple_tree():
    """Difference of a box minus a sphere, linked box first."""
    tree, out = _new_tree("Cut")
    diff = tree.nodes.new("SDFNodeDifference")
    box = tree.nodes.new("SDFNodeBox")
    box.size = (1.0, 1.0, 1.0)
    ball = tree.nodes.new("SDFNodeSphere")
    ball.radius = 1.2
    box.name, ball.name = "zz box", "aa ball"  # names sort against the links
    _link_in_order(tree, [box, ball], diff.inputs[0])
    tree.links.new(diff.outputs[0], out.inputs[0])
    return tree, diff, box, ball


def test_many_objects_share_one_tree_and_names_change_nothing(builder, ext_mod):
    """Three objects drawing one tree compile its code once; each is placed
    at its own transform (the field is the reference's at all three);
    renaming the objects and the nodes changes neither code nor values."""
    tree, diff, box, ball = _simple_tree()
    try:
        places = [(-3.0, 0.0, 0.0), (0.0, 0.0, 0.0), (3.0, 0.5, 0.0)]
        for i, loc in enumerate(places):
            o = builder.empty(f"user{i}", "NODES", location=loc)
            o.sdf.node_tree = tree
        cpu, program = _map_cpu(ext_mod, _read(builder, ext_mod))
        assert len(re.findall(r"^float asm\d+\(vec3 p\)", program.fragment_source, re.M)) == 1
        assert program.fragment_source.count("sdBox(") == 2  # the definition and the tree's one call
        pts = np.random.default_rng(3).uniform(-5.0, 5.0, size=(24, 3))
        parts = [ref.Op("DIFFERENCE", [ref.Prim("BOX", dict(size=(1.0, 1.0, 1.0), rounding=0.0), _trs(loc, (0, 0, 0), (1, 1, 1))),
                                       ref.Prim("SPHERE", dict(radius=1.2), _trs(loc, (0, 0, 0), (1, 1, 1)))])
                 for loc in places]
        expected = ref.scene_eval(ref.Op("UNION", parts), pts)[0]
        got = np.array([cpu.call("map", p) for p in pts])
        np.testing.assert_allclose(got, expected, rtol=1e-5, atol=1e-5)
        for o in builder.objects:
            o.name = "renamed " + o.name[::-1]
        box.name, ball.name = "a", "b"
        _, renamed = _map_cpu(ext_mod, _read(builder, ext_mod))
        assert renamed.key == program.key and renamed.fragment_source == program.fragment_source
        np.testing.assert_array_equal(renamed.values, program.values)
    finally:
        bpy.data.node_groups.remove(tree)


def test_object_info_and_keyframes_drive_parts(builder, ext_mod):
    """An Object Info node places its shape where an empty is (relative to
    the object drawing the tree), following the empty; a keyframed node
    value changes with the frame."""
    tree, out = _new_tree("Driven")
    try:
        ball = tree.nodes.new("SDFNodeSphere")
        info = tree.nodes.new("SDFNodeObjectInfo")
        handle = builder.empty("handle", "NONE", location=(2.0, 1.0, 0.0))
        info.object = handle
        tree.links.new(ball.outputs[0], info.inputs[0])
        tree.links.new(info.outputs[0], out.inputs[0])
        owner = builder.empty("owner", "NODES", location=(0.0, 0.0, 1.0))
        owner.sdf.node_tree = tree
        ball.radius = 0.5
        ball.keyframe_insert("radius", frame=1)
        ball.radius = 1.5
        ball.keyframe_insert("radius", frame=11)
        for frame, loc, radius in ((1, (2.0, 1.0, 0.0), 0.5), (11, (-1.0, 0.0, 2.0), 1.5)):
            builder.scene.frame_set(frame)
            handle.location = loc
            cpu, _ = _map_cpu(ext_mod, _read(builder, ext_mod))
            assert abs(cpu.call("map", np.array(loc)) + radius) < 1e-5
            assert abs(cpu.call("map", np.array(loc) + (0.0, 0.0, 3.0)) - (3.0 - radius)) < 1e-5
    finally:
        bpy.data.node_groups.remove(tree)


def test_bad_trees_are_reported_on_the_node(builder, ext_mod):
    """No output, an operation with nothing linked, an Object Info without
    an object and a zero-size primitive: each reported with the object, the
    tree and the node named, shown on the node, and the rest still draws."""
    nodes = ext_mod("addon.blender.nodes")
    empty_tree = bpy.data.node_groups.new("No output", "SDFNodeTree")
    tree, out = _new_tree("Broken")
    try:
        a = builder.empty("a", "NODES")
        a.sdf.node_tree = empty_tree
        b = builder.empty("b", "NODES", location=(5.0, 0.0, 0.0))
        b.sdf.node_tree = tree
        builder.empty("c", "NODES")  # no tree at all
        union = tree.nodes.new("SDFNodeUnion")
        lonely = tree.nodes.new("SDFNodeIntersection")
        lonely.name = "Lonely"
        info = tree.nodes.new("SDFNodeObjectInfo")
        flat = tree.nodes.new("SDFNodeSphere")
        flat.name, flat.radius = "Flat", 0.0
        ball = tree.nodes.new("SDFNodeSphere")
        tree.links.new(ball.outputs[0], info.inputs[0])
        _link_in_order(tree, [lonely, info, flat], union.inputs[0])
        tree.links.new(union.outputs[0], out.inputs[0])
        read = _read(builder, ext_mod)
        messages = {str(p) for p in read.problems}
        assert "a > No output: the node tree has no SDF Output node: add one (Shift+A > Output)" in messages
        assert "c: no node tree: choose the SDF node tree it draws" in messages
        assert "b > Broken > Lonely: intersection has no shapes linked into it" in messages
        assert f"b > Broken > {info.name}: no object: choose the object whose transform places the shape" in messages
        assert "b > Broken > Flat: sphere has zero size and draws nothing" in messages
        assert nodes.node_problems("Broken", "Lonely") == ["intersection has no shapes linked into it"]
        cpu, _ = _map_cpu(ext_mod, read)
        assert abs(cpu.call("map", np.array([5.0, 0.0, 0.0])) + 1.0) < 1e-5  # the ball still draws
    finally:
        bpy.data.node_groups.remove(tree)
        bpy.data.node_groups.remove(empty_tree)


def test_node_scene_bakes_as_its_object_twin(builder, ext_mod):
    """The image of a node scene and of its object twin, rendered by the
    one renderer: identical pixels, not a blank frame."""
    rs, renderer_mod = ext_mod("addon.blender.read_scene"), ext_mod("addon.gpu.renderer")
    codegen = ext_mod("addon.core.codegen")
    tree, diff, box, ball = _simple_tree()
    try:
        box.surface_color = (0.8, 0.2, 0.1)
        builder.camera((0.0, -6.0, 3.0), (math.radians(63.0), 0.0, 0.0), width=48, height=36)
        owner = builder.empty("owner", "NODES", location=(0.2, 0.0, 0.0), rotation=(0.0, 0.0, 0.4))
        owner.sdf.node_tree = tree
        twin = builder.empty("twin", "OPERATION", location=(0.2, 0.0, 0.0), rotation=(0.0, 0.0, 0.4),
                             operation="DIFFERENCE")
        builder.empty("twin box", "PRIMITIVE", parent=twin, primitive="BOX", size=(1.0, 1.0, 1.0),
                      color=(0.8, 0.2, 0.1), order=1)
        builder.empty("twin ball", "PRIMITIVE", parent=twin, primitive="SPHERE", radius=1.2, order=2)
        images = []
        for shown, hidden in ((owner, twin), (twin, owner)):
            shown.hide_viewport, hidden.hide_viewport = False, True
            builder.update()
            dg = rs.depsgraph_for(builder.scene)
            program = codegen.generate(rs.read_tree(builder.scene, dg))
            res = renderer_mod.get_renderer().render(program, rs.camera_view(builder.scene, dg, 48, 36),
                                                     rs.trace_settings(builder.scene), rs.lighting(builder.scene, dg),
                                                     samples=1)
            images.append((res.color, res.depth))
        (c0, d0), (c1, d1) = images
        hit = d0 < 1e9
        assert 0.2 < hit.mean() < 0.9  # the cut box fills part of the frame
        np.testing.assert_array_equal(hit, d1 < 1e9)
        np.testing.assert_allclose(c0, c1, atol=2e-6)  # measured: identical up to float32 rounding of the placement
        np.testing.assert_allclose(d0[hit], d1[hit], rtol=1e-5)
    finally:
        bpy.data.node_groups.remove(tree)


def test_every_node_draws_its_values_with_tooltips(ext_mod):
    """Each node type: its values drawn on the node, its values and surface
    in the sidebar, every property with a tooltip; and the New button's
    tree draws a sphere."""
    from test_ui import StubLayout

    nodes, operators = ext_mod("addon.blender.nodes"), ext_mod("addon.blender.operators")
    tree = operators.new_node_tree("Drawn")
    try:
        assert [n.bl_idname for n in tree.nodes] == ["SDFNodeOutput", "SDFNodeSphere"]
        assert tree.nodes["SDF Output"].inputs[0].links[0].from_node.bl_idname == "SDFNodeSphere"
        for cls in nodes._classes:
            if not issubclass(cls, bpy.types.Node):
                continue
            node = tree.nodes.new(cls.bl_idname)
            for stub_fn, extra in ((node.draw_buttons, set()), (node.draw_buttons_ext, set(nodes.SURFACE_NAMES))):
                stub = StubLayout()
                stub_fn(bpy.context, stub)
                surface = extra if hasattr(node, "surface_color") else set()
                assert {e[1] for e in stub.log if e[0] == "prop"} == set(cls.value_names) | surface, cls.bl_idname
            assert cls.__doc__, cls.bl_idname
            for prop in cls.bl_rna.properties:
                if prop.is_runtime:
                    assert prop.description, f"{cls.bl_idname}.{prop.identifier} needs a tooltip"
    finally:
        bpy.data.node_groups.remove(tree)


def test_convert_an_object_tree_to_nodes(builder, ext_mod):
    """Convert to SDF Nodes: the new object's node tree draws the field the
    objects drew (float64 map() against the reference of the objects, in
    their operand order), surfaces carried over; the objects are kept in an
    excluded collection; and a tree that cannot convert is refused with its
    object named, changing nothing."""
    convert = ext_mod("addon.blender.convert_nodes")
    root = builder.empty("Carved", "OPERATION", location=(0.5, 0.2, -0.3), rotation=(0.2, 0.0, 0.7),
                         operation="DIFFERENCE", blend=0.1)
    body = builder.empty("Body", "OPERATION", parent=root, operation="UNION", blend=0.3, order=1)
    builder.empty("b box", "PRIMITIVE", parent=body, location=(0.3, 0, 0), rotation=(0, 0.4, 0),
                  scale=(1.2, 0.8, 1.0), primitive="BOX", size=(0.8, 0.6, 0.5), color=(0.9, 0.1, 0.1))
    builder.empty("a ball", "PRIMITIVE", parent=body, location=(-0.6, 0, 0.2), primitive="SPHERE", radius=0.7)
    builder.empty("cutter", "PRIMITIVE", parent=root, location=(0, 0, 0.6), primitive="CYLINDER", radius=0.3,
                  height=3.0, order=2)
    before = _read(builder, ext_mod)
    cpu_before, _ = _map_cpu(ext_mod, before)
    tree, drawer = convert.convert(root, builder.scene)
    builder.objects.append(drawer)
    kept = bpy.data.collections[f"{root.name} (objects before nodes)"]
    try:
        assert drawer.sdf.kind == "NODES" and drawer.sdf.node_tree == tree
        assert set(kept.objects) == {o for o in builder.objects if o.name in ("Carved", "Body", "b box", "a ball", "cutter")}
        after = _read(builder, ext_mod)
        assert [r.name for r in after.roots] == [drawer.name] and not after.problems
        cpu_after, _ = _map_cpu(ext_mod, after)
        pts = np.random.default_rng(5).uniform(-2.0, 2.5, size=(30, 3))
        want = np.array([cpu_before.call("map", p) for p in pts])
        got = np.array([cpu_after.call("map", p) for p in pts])
        np.testing.assert_allclose(got, want, rtol=2e-6, atol=2e-6)
        place = _trs((0.5, 0.2, -0.3), (0.2, 0.0, 0.7), (1, 1, 1))
        expected_ref = ref.Op("DIFFERENCE", [
            ref.Op("UNION", [ref.Prim("SPHERE", dict(radius=0.7), place @ _trs((-0.6, 0, 0.2), (0, 0, 0), (1, 1, 1))),
                             ref.Prim("BOX", dict(size=(0.8, 0.6, 0.5), rounding=0.0),
                                      place @ _trs((0.3, 0, 0), (0, 0.4, 0), (1.2, 0.8, 1.0)))], 0.3),
            ref.Prim("CYLINDER", dict(radius=0.3, height=3.0), place @ _trs((0, 0, 0.6), (0, 0, 0), (1, 1, 1)))], 0.1)
        np.testing.assert_allclose(got, ref.scene_eval(expected_ref, pts)[0], rtol=1e-5, atol=1e-5)
        box_node = tree.nodes["b box"]
        assert tuple(round(c, 6) for c in box_node.surface_color) == (0.9, 0.1, 0.1)
        assert not tree.nodes["a ball"].is_property_set("surface_color")
        # a tree holding a Mandelbulb is refused, with nothing made
        bulb_root = builder.empty("Bulbs", "OPERATION", location=(9, 0, 0))
        builder.empty("Bulb", "FRACTAL", parent=bulb_root)
        trees = len(bpy.data.node_groups)
        try:
            convert.convert(bulb_root, builder.scene)
            raise AssertionError("a Mandelbulb converted")
        except convert.ConvertError as exc:
            assert str(exc) == "Bulb: a fractal object has no node yet; only primitives and operations convert"
        assert len(bpy.data.node_groups) == trees and bulb_root.sdf.kind == "OPERATION"
    finally:
        bpy.data.node_groups.remove(tree)
        bpy.data.collections.remove(kept)


def test_groups_are_reused_nested_and_made_once(builder, ext_mod):
    """A group tree used twice in a tree, and again inside another group,
    compiles its code once; each use is placed by the transforms above it
    (the field is the reference's); a group inside itself is reported as a
    cycle through groups on its node, and the rest still draws."""
    part, part_out = _new_tree("Part")
    pair, pair_out = _new_tree("Pair")
    top, top_out = _new_tree("Top")
    try:
        box = part.nodes.new("SDFNodeBox")
        box.size = (0.5, 0.3, 0.2)
        part.links.new(box.outputs[0], part_out.inputs[0])
        union = pair.nodes.new("SDFNodeUnion")
        uses = []
        for x in (-1.0, 1.0):
            g = pair.nodes.new("SDFNodeGroup")
            g.node_tree = part
            xf = pair.nodes.new("SDFNodeTransform")
            xf.translation = (x, 0.0, 0.0)
            pair.links.new(g.outputs[0], xf.inputs[0])
            uses.append(xf)
        _link_in_order(pair, uses, union.inputs[0])
        pair.links.new(union.outputs[0], pair_out.inputs[0])
        top_union = top.nodes.new("SDFNodeUnion")
        g_pair = top.nodes.new("SDFNodeGroup")
        g_pair.node_tree = pair
        g_part = top.nodes.new("SDFNodeGroup")
        g_part.node_tree = part
        lift = top.nodes.new("SDFNodeTransform")
        lift.translation, lift.rotation = (0.0, 0.0, 2.0), (0.0, 0.0, 0.5)
        top.links.new(g_part.outputs[0], lift.inputs[0])
        _link_in_order(top, [g_pair, lift], top_union.inputs[0])
        top.links.new(top_union.outputs[0], top_out.inputs[0])
        owner = builder.empty("owner", "NODES", location=(0.0, 1.0, 0.0))
        owner.sdf.node_tree = top
        read = _read(builder, ext_mod)
        assert not read.problems
        cpu, program = _map_cpu(ext_mod, read)
        assert program.fragment_source.count("sdBox(") == 2  # the definition and the part's one call
        owner_m = _trs((0.0, 1.0, 0.0), (0, 0, 0), (1, 1, 1))
        prim = dict(size=(0.5, 0.3, 0.2), rounding=0.0)
        expected_ref = ref.Op("UNION", [
            ref.Prim("BOX", prim, owner_m @ _trs((-1.0, 0, 0), (0, 0, 0), (1, 1, 1))),
            ref.Prim("BOX", prim, owner_m @ _trs((1.0, 0, 0), (0, 0, 0), (1, 1, 1))),
            ref.Prim("BOX", prim, owner_m @ _trs((0.0, 0.0, 2.0), (0.0, 0.0, 0.5), (1, 1, 1)))])
        pts = np.random.default_rng(9).uniform(-2.5, 3.0, size=(30, 3))
        np.testing.assert_allclose([cpu.call("map", p) for p in pts], ref.scene_eval(expected_ref, pts)[0],
                                   rtol=1e-5, atol=1e-5)
        # Part now uses Pair, which uses Part: a cycle, reported where it closes
        loop = part.nodes.new("SDFNodeGroup")
        loop.name = "Loop"
        loop.node_tree = pair
        part_union = part.nodes.new("SDFNodeUnion")
        for link in list(part_out.inputs[0].links):
            part.links.remove(link)
        _link_in_order(part, [box, loop], part_union.inputs[0])
        part.links.new(part_union.outputs[0], part_out.inputs[0])
        read = _read(builder, ext_mod)
        messages = [str(p) for p in read.problems]
        assert "owner > Part > Loop: a cycle through groups (Pair > Part > Pair): it draws nothing" in messages
        cpu, _ = _map_cpu(ext_mod, read)
        assert abs(cpu.call("map", np.array([0.0, 1.0, 2.0])) + 0.2) < 1e-5  # the lifted part still draws
    finally:
        for t in (top, pair, part):
            bpy.data.node_groups.remove(t)


def test_algebraic_mandelbulb_and_custom_nodes_generate_their_object_twins_program(builder, ext_mod):
    """Algebraic surface, Mandelbulb and Custom GLSL nodes: a tree of them
    drawn by an object generates the very program its object twin does
    (the same source and values: the same renderer from the same IR);
    a bad polynomial and a missing Text are reported on their nodes."""
    codegen = ext_mod("addon.core.codegen")
    text = bpy.data.texts.new("twin.glsl")
    text.from_string("float sdf(vec3 p) { return length(p) - 0.7; }\n")
    tree, out = _new_tree("Surfaces")
    tree["K"] = 0.8
    try:
        place = dict(location=(0.4, -0.3, 0.2), rotation=(0.3, 0.1, -0.5))
        programs = []
        for kind, make_obj, make_node in (
                ("ALGEBRAIC", dict(polynomial="x^2 + y^2 + z^2 - K", bound_radius=1.5, estimator="LIPSCHITZ"),
                 ("SDFNodeAlgebraic", dict(polynomial="x^2 + y^2 + z^2 - K", bound_radius=1.5, estimator="LIPSCHITZ"))),
                ("FRACTAL", dict(power=6.0, iterations=9), ("SDFNodeMandelbulb", dict(power=6.0, iterations=9))),
                ("CUSTOM", dict(text=text, lipschitz=1.5), ("SDFNodeCustom", dict(text=text, lipschitz=1.5)))):
            for n in list(tree.nodes):
                if n != out:
                    tree.nodes.remove(n)
            node = tree.nodes.new(make_node[0])
            for k, v in make_node[1].items():
                setattr(node, k, v)
            tree.links.new(node.outputs[0], out.inputs[0])
            twin = builder.empty(f"twin {kind}", kind, **place, **make_obj)
            if kind == "ALGEBRAIC":
                twin["K"] = 0.8
            owner = builder.empty(f"owner {kind}", "NODES", **place)
            owner.sdf.node_tree = tree
            pair = _read_each(builder, ext_mod, twin, owner)
            for read in pair:
                assert not read.problems, read.problems
            if kind == "ALGEBRAIC":  # assemblies of algebraic surfaces are placed as copies: the same program
                a, b = (codegen.generate(r, values="uniform") for r in pair)
                assert a.fragment_source == b.fragment_source
                np.testing.assert_allclose(b.values, a.values, rtol=1e-6, atol=1e-6)
            else:  # the same field, from the instance's code
                cpus = [_map_cpu(ext_mod, r)[0] for r in pair]
                pts = np.random.default_rng(2).uniform(-1.0, 1.0, size=(8, 3)) + np.array(place["location"])
                a, b = ([c.call("map", p) for p in pts] for c in cpus)
                np.testing.assert_allclose(b, a, rtol=2e-6, atol=2e-6)
            programs.append(codegen.generate(pair[1]).key)
            twin.hide_viewport = owner.hide_viewport = True
        assert len(set(programs)) == 3
        node.text = None
        bad = tree.nodes.new("SDFNodeAlgebraic")
        bad.name, bad.polynomial = "Bad", "x^2 +"
        union = tree.nodes.new("SDFNodeUnion")
        for link in list(out.inputs[0].links):
            tree.links.remove(link)
        _link_in_order(tree, [node, bad], union.inputs[0])
        tree.links.new(union.outputs[0], out.inputs[0])
        owner.hide_viewport = False
        read = _read(builder, ext_mod)
        nodes = ext_mod("addon.blender.nodes")
        assert nodes.node_problems("Surfaces", node.name)[0].startswith("no Text: choose the Text")
        assert nodes.node_problems("Surfaces", "Bad")[0].startswith("polynomial: ")
        # bad input: a bake stops on it (exit 2), the viewport drops the node
        assert {p.fatal for p in read.problems if p.name.endswith(("> Bad", f"> {node.name}"))} == {True}
    finally:
        bpy.data.node_groups.remove(tree)
        bpy.data.texts.remove(text)


def _trace_ref(field, origins, dirs, t_max=30.0):
    """First roots of a float64 1-Lipschitz field along rays (sphere tracing
    to 1e-7), and the least field value each ray passed (how near a ray that
    misses came to the surface)."""
    t = np.zeros(len(origins))
    closest = np.full(len(origins), np.inf)
    alive = np.ones(len(origins), dtype=bool)
    for _ in range(4000):
        if not alive.any():
            break
        idx = np.flatnonzero(alive)
        d = field(origins[idx] + dirs[idx] * t[idx, None])
        closest[idx] = np.minimum(closest[idx], d)
        t[idx] += np.maximum(d, 0.0)
        alive[idx[(d < 1e-7) | (t[idx] > t_max)]] = False
    return np.where(t <= t_max, t, np.inf), closest


def test_each_modifier_node_renders_without_tunnelling(builder, ext_mod):
    """A tree of each modifier over a cut box, rendered by the one renderer:
    no pixel lies beyond the float64 reference's first surface (a tunnelled
    ray), coverage agrees with the reference's, and the hit depths match it;
    the reference is each modifier from its definition (every copy of an
    array; tests/core/test_modifiers.py)."""
    import os
    import sys

    sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "core"))
    from test_modifiers import _modified_ref

    rs, renderer_mod, codegen = ext_mod("addon.blender.read_scene"), ext_mod("addon.gpu.renderer"), \
        ext_mod("addon.core.codegen")
    ir = ext_mod("addon.core.ir")
    w, h = 48, 36
    cam = builder.camera((0.0, -5.0, 3.0), (math.radians(60.0), 0.0, 0.0), width=w, height=h)
    builder.update()
    origins, dirs = ref.camera_rays(np.array(cam.matrix_world), w, h)
    origins, dirs = origins.reshape(-1, 3), dirs.reshape(-1, 3)
    cases = [("SDFNodeRound", dict(amount=0.15), ir.Modifier("ROUND", amount=0.15)),
             ("SDFNodeShell", dict(amount=0.1), ir.Modifier("SHELL", amount=0.1)),
             ("SDFNodeMirror", dict(axes=(True, False, True)), ir.Modifier("MIRROR", axes=(True, False, True))),
             ("SDFNodeElongate", dict(size=(0.6, 0.0, 0.3)), ir.Modifier("ELONGATE", size=(0.6, 0.0, 0.3))),
             ("SDFNodeArray", dict(count=4, offset=(0.8, 0.5, 0.0)),
              ir.Modifier("ARRAY", count=4, offset=(0.8, 0.5, 0.0))),
             ("SDFNodeRadialArray", dict(count=7), ir.Modifier("RADIAL", count=7)),
             ("SDFNodeDisplace", dict(amount=0.04, scale=6.0, count=3), ir.Modifier("DISPLACE", amount=0.04,
                                                                                   scale=6.0, count=3)),
             ("SDFNodeTwist", dict(amount=1.5, axis="X"), ir.Modifier("TWIST", amount=1.5, axis=0)),
             ("SDFNodeBend", dict(amount=0.8, axis="Z"), ir.Modifier("BEND", amount=0.8, axis=2))]
    box_m = _trs((0.9, 0.2, 0.3), (0.2, 0.3, 0.4), (1, 1, 1))
    child = [("BOX", dict(size=(0.5, 0.35, 0.3), rounding=0.0), box_m)]
    tree, out = _new_tree("Modified")
    try:
        owner = builder.empty("owner", "NODES", location=(-0.5, 0.0, 0.0))
        owner.sdf.node_tree = tree
        place = _trs((-0.5, 0.0, 0.0), (0, 0, 0), (1, 1, 1))
        for idname, values, mod in cases:
            for n in [n for n in tree.nodes if n != out]:
                tree.nodes.remove(n)
            box = tree.nodes.new("SDFNodeBox")
            box.size = (0.5, 0.35, 0.3)
            xf = tree.nodes.new("SDFNodeTransform")
            xf.translation, xf.rotation = (0.9, 0.2, 0.3), (0.2, 0.3, 0.4)
            node = tree.nodes.new(idname)
            for k, v in values.items():
                setattr(node, k, v)
            tree.links.new(box.outputs[0], xf.inputs[0])
            tree.links.new(xf.outputs[0], node.inputs[0])
            tree.links.new(node.outputs[0], out.inputs[0])
            builder.update()
            dg = rs.depsgraph_for(builder.scene)
            read = rs.read_tree(builder.scene, dg)
            assert not read.problems, read.problems
            program = codegen.generate(read)
            res = renderer_mod.get_renderer().render(program, rs.camera_view(builder.scene, dg, w, h),
                                                     rs.trace_settings(builder.scene),
                                                     rs.lighting(builder.scene, dg), samples=1)
            inv = np.linalg.inv(place)
            field = lambda x: _modified_ref(mod, child, x @ inv[:3, :3].T + inv[:3, 3])  # noqa: E731
            t_ref, closest = _trace_ref(field, origins, dirs)
            cam_z = -np.array(cam.matrix_world)[:3, 2]
            depth_ref = (t_ref * (dirs @ cam_z)).reshape(h, w)
            hit_ref, hit = np.isfinite(depth_ref), res.depth < 1e9
            assert 0.03 < hit_ref.mean() < 0.95, (idname, hit_ref.mean())
            tunnelled = hit_ref & (~hit | (res.depth > depth_ref * (1.0 + 1e-3)))
            assert not tunnelled.any(), (idname, int(tunnelled.sum()))
            # a hit the reference misses is a ray that passed within the candidate rule's reach of
            # the surface (8 hit tolerances of 0.25 pixel footprints; measured: 7 such pixels at most)
            footprint = np.where(hit, res.depth, 1.0).ravel() * (36.0 / 50.0 / w)
            extra = (hit & ~hit_ref).ravel()
            assert np.all(closest[extra] < 2.0 * footprint[extra]), idname
            both = hit & hit_ref
            # depths are the reference's (measured: 9e-5 at most), but where a ray ended on its
            # candidate (nearer, within the candidate rule's reach of the surface: silhouettes)
            err = np.where(both, np.abs(res.depth - depth_ref) / np.where(both, depth_ref, 1.0), 0.0).ravel()
            off = np.flatnonzero(err > 2e-4)
            t_ours = res.depth.ravel()[off] / (dirs[off] @ cam_z)
            assert np.all(res.depth.ravel()[off] < depth_ref.ravel()[off]), idname
            assert np.all(field(origins[off] + dirs[off] * t_ours[:, None]) < 2.0 * footprint[off]), idname
            # measured: 0 to 2 such pixels but the radial array's 12 of 588 (2 %) and the twist's 10
            # of 134 (7 %): a warp's field is divided by its factor, so more grazing rays end there
            warp = idname in ("SDFNodeTwist", "SDFNodeBend")
            assert len(off) <= (0.10 if warp else 0.03) * both.sum() + 2, (idname, len(off))
    finally:
        bpy.data.node_groups.remove(tree)


def test_modifier_objects_give_their_node_twins_field(builder, ext_mod):
    """Each modifier as an object operation over its SDF children (in the
    object's local frame) gives the field of the same modifier as a node
    (float64 generated code, at random points); a modifier with no
    children is reported."""
    ir = ext_mod("addon.core.ir")
    cases = [("ROUND", dict(modifier_amount=0.2), "SDFNodeRound", dict(amount=0.2)),
             ("SHELL", dict(modifier_amount=0.1), "SDFNodeShell", dict(amount=0.1)),
             ("MIRROR", dict(modifier_axes=(False, True, True)), "SDFNodeMirror", dict(axes=(False, True, True))),
             ("ELONGATE", dict(modifier_size=(0.3, 0.0, 0.4)), "SDFNodeElongate", dict(size=(0.3, 0.0, 0.4))),
             ("ARRAY", dict(modifier_count=5, modifier_offset=(0.7, 0.2, 0.0)), "SDFNodeArray",
              dict(count=5, offset=(0.7, 0.2, 0.0))),
             ("RADIAL", dict(modifier_count=5), "SDFNodeRadialArray", dict(count=5)),
             ("DISPLACE", dict(modifier_amount=0.05, modifier_scale=5.0, modifier_count=3), "SDFNodeDisplace",
              dict(amount=0.05, scale=5.0, count=3)),
             ("TWIST", dict(modifier_rate=1.2, modifier_axis="X"), "SDFNodeTwist", dict(amount=1.2, axis="X")),
             ("BEND", dict(modifier_rate=0.7, modifier_axis="Z"), "SDFNodeBend", dict(amount=0.7, axis="Z"))]
    tree, out = _new_tree("Twin modifiers")
    place = dict(location=(0.3, -0.4, 0.2), rotation=(0.1, 0.2, 0.6))
    try:
        lonely = builder.empty("lonely", "MODIFIER", location=(9.0, 0.0, 0.0))
        for kind, obj_values, idname, node_values in cases:
            mod_obj = builder.empty(f"mod {kind}", "MODIFIER", **place, modifier=kind, **obj_values)
            builder.empty(f"ball {kind}", "PRIMITIVE", parent=mod_obj, location=(0.8, 0.1, 0.0), primitive="BOX",
                          size=(0.3, 0.2, 0.4))
            for n in [n for n in tree.nodes if n != out]:
                tree.nodes.remove(n)
            box = tree.nodes.new("SDFNodeBox")
            box.size = (0.3, 0.2, 0.4)
            xf = tree.nodes.new("SDFNodeTransform")
            xf.translation = (0.8, 0.1, 0.0)
            node = tree.nodes.new(idname)
            for k, v in node_values.items():
                setattr(node, k, v)
            tree.links.new(box.outputs[0], xf.inputs[0])
            tree.links.new(xf.outputs[0], node.inputs[0])
            tree.links.new(node.outputs[0], out.inputs[0])
            owner = builder.empty(f"owner {kind}", "NODES", **place)
            owner.sdf.node_tree = tree
            reads = _read_each(builder, ext_mod, mod_obj, owner)
            assert [str(p) for p in reads[0].problems] == [
                "lonely: the modifier has no SDF children to modify (parent SDF objects to it)"]
            assert any(isinstance(r, ir.Instance) and r.modifier is not None for r in reads[0].roots)
            cpus = [_map_cpu(ext_mod, r)[0] for r in reads]
            pts = np.random.default_rng(8).uniform(-2.0, 2.5, size=(10, 3))
            a, b = ([c.call("map", p) for p in pts] for c in cpus)
            np.testing.assert_allclose(a, b, rtol=2e-6, atol=2e-6, err_msg=kind)
            mod_obj.hide_viewport = owner.hide_viewport = True
        assert lonely.sdf.kind == "MODIFIER"
    finally:
        bpy.data.node_groups.remove(tree)


def _float_input(tree, name, default):
    item = tree.interface.new_socket(name, in_out="INPUT", socket_type="NodeSocketFloat")
    item.default_value = default
    return item


def test_group_inputs_set_values_per_use(builder, ext_mod):
    """A group tree with Float inputs (its interface, read by a Group
    Input node) feeding a sphere's radius and a union's blend: each Group
    node using it gives its own values (the node's sockets follow the
    interface), nested groups pass them on, and the field is the
    reference's with those values. Uses with equal values share one
    assembly's code; different values make one each."""
    ball_tree, ball_out = _new_tree("Ball part")
    pair_tree, pair_out = _new_tree("Ball pair")
    top, top_out = _new_tree("Ball top")
    try:
        r_item = _float_input(ball_tree, "R", 0.4)
        gi = ball_tree.nodes.new("NodeGroupInput")
        ball = ball_tree.nodes.new("SDFNodeSphere")
        ball.radius = 9.0  # overridden by the link
        ball_tree.links.new(gi.outputs["R"], ball.inputs["Radius"])
        ball_tree.links.new(ball.outputs[0], ball_out.inputs[0])

        # the pair: two balls of one size, passed on from its own input, and a soft union of them
        size_item = _float_input(pair_tree, "Size", 0.3)
        blend_item = _float_input(pair_tree, "Blend", 0.1)
        pgi = pair_tree.nodes.new("NodeGroupInput")
        union = pair_tree.nodes.new("SDFNodeUnion")
        pair_tree.links.new(pgi.outputs["Blend"], union.inputs["Blend"])
        uses = []
        for x in (-0.6, 0.6):
            g = pair_tree.nodes.new("SDFNodeGroup")
            g.node_tree = ball_tree
            assert [s.name for s in g.inputs] == ["R"]  # the node follows the interface
            pair_tree.links.new(pgi.outputs["Size"], g.inputs["R"])
            xf = pair_tree.nodes.new("SDFNodeTransform")
            xf.translation = (x, 0.0, 0.0)
            pair_tree.links.new(g.outputs[0], xf.inputs[0])
            uses.append(xf)
        _link_in_order(pair_tree, uses, union.inputs[0])
        pair_tree.links.new(union.outputs[0], pair_out.inputs[0])

        top_union = top.nodes.new("SDFNodeUnion")
        placed = []
        for y, size, blend in ((-2.0, 0.5, 0.2), (2.0, 0.7, 0.0)):
            g = top.nodes.new("SDFNodeGroup")
            g.node_tree = pair_tree
            g.inputs["Size"].default_value, g.inputs["Blend"].default_value = size, blend
            xf = top.nodes.new("SDFNodeTransform")
            xf.translation = (0.0, y, 0.0)
            top.links.new(g.outputs[0], xf.inputs[0])
            placed.append(xf)
        single = top.nodes.new("SDFNodeGroup")  # the ball on its own: the interface's default radius
        single.node_tree = ball_tree
        lift = top.nodes.new("SDFNodeTransform")
        lift.translation = (0.0, 0.0, 2.0)
        top.links.new(single.outputs[0], lift.inputs[0])
        _link_in_order(top, placed + [lift], top_union.inputs[0])
        top.links.new(top_union.outputs[0], top_out.inputs[0])
        owner = builder.empty("owner", "NODES")
        owner.sdf.node_tree = top
        read = _read(builder, ext_mod)
        assert not read.problems, [str(p) for p in read.problems]
        cpu, program = _map_cpu(ext_mod, read)

        def pair_ref(y, size, blend):
            balls = [ref.Prim("SPHERE", dict(radius=size), _trs((x, y, 0.0), (0, 0, 0), (1, 1, 1)))
                     for x in (-0.6, 0.6)]
            return ref.Op("UNION", balls, blend)

        expected = ref.Op("UNION", [pair_ref(-2.0, 0.5, 0.2), pair_ref(2.0, 0.7, 0.0),
                                    ref.Prim("SPHERE", dict(radius=0.4), _trs((0, 0, 2.0), (0, 0, 0), (1, 1, 1)))])
        pts = np.random.default_rng(4).uniform(-3.0, 3.0, size=(40, 3))
        np.testing.assert_allclose([cpu.call("map", p) for p in pts], ref.scene_eval(expected, pts)[0],
                                   rtol=1e-5, atol=1e-5)
        # three radii (0.5, 0.7, 0.4): three ball assemblies, each used where its value is, two
        # pairs, and the top tree the object draws
        assert program.fragment_source.count("// Generated: an assembly") == 3 + 2 + 1
        placed_groups = [n for n in top.nodes if n.bl_idname == "SDFNodeGroup" and n.node_tree == pair_tree]
        placed_groups[1].inputs["Size"].default_value = 0.5
        placed_groups[1].inputs["Blend"].default_value = 0.2
        _, program = _map_cpu(ext_mod, _read(builder, ext_mod))
        assert program.fragment_source.count("// Generated: an assembly") == 2 + 1 + 1  # equal values: shared

        # an input removed from the interface leaves the nodes using the tree
        pair_tree.interface.remove(blend_item)
        assert [s.name for s in placed_groups[0].inputs] == ["Size"]
        # a value linked from anything but a Group Input is reported on the node, and its own value used
        other = ball_tree.nodes.new("SDFNodeSphere")
        for link in list(ball.inputs["Radius"].links):
            ball_tree.links.remove(link)
        ball_tree.links.new(other.outputs[0], ball.inputs["Radius"])
        read = _read(builder, ext_mod)
        assert any("Radius: only a Group Input can set a value" in str(p) for p in read.problems)
    finally:
        for t in (top, pair_tree, ball_tree):
            bpy.data.node_groups.remove(t)


def test_group_input_values_animate(builder, ext_mod):
    """A keyframed value on a Group node's input changes the part with the
    frame, as any node value does."""
    part, part_out = _new_tree("Anim part")
    top, top_out = _new_tree("Anim top")
    try:
        _float_input(part, "R", 0.5)
        gi = part.nodes.new("NodeGroupInput")
        ball = part.nodes.new("SDFNodeSphere")
        part.links.new(gi.outputs["R"], ball.inputs["Radius"])
        part.links.new(ball.outputs[0], part_out.inputs[0])
        g = top.nodes.new("SDFNodeGroup")
        g.node_tree = part
        top.links.new(g.outputs[0], top_out.inputs[0])
        socket = g.inputs["R"]
        socket.default_value = 0.5
        socket.keyframe_insert("default_value", frame=1)
        socket.default_value = 1.25
        socket.keyframe_insert("default_value", frame=9)
        owner = builder.empty("owner", "NODES")
        owner.sdf.node_tree = top
        for frame, radius in ((1, 0.5), (9, 1.25)):
            builder.scene.frame_set(frame)
            cpu, _ = _map_cpu(ext_mod, _read(builder, ext_mod))
            assert abs(cpu.call("map", np.array([0.0, 0.0, 3.0])) - (3.0 - radius)) < 1e-5
    finally:
        for t in (top, part):
            bpy.data.node_groups.remove(t)
