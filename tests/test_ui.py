# SPDX-License-Identifier: GPL-3.0-or-later
"""Modelling UI: add operators (undoable, wrapping the selection), the
object panel's per-kind fields, and the N-panel tree with its problems."""
from __future__ import annotations

import math
import types

import bpy
import numpy as np
import pytest


class StubLayout:
    """Records what a panel draws (props, labels, operators)."""

    def __init__(self, log=None):
        self.log = log if log is not None else []
        self.use_property_split = False
        self.operator_context = ""

    def _child(self, *a, **k):
        return StubLayout(self.log)

    column = row = box = split = _child

    def prop(self, data, name, text=None, **kw):
        self.log.append(("prop", name, text))

    def label(self, text="", icon="NONE"):
        self.log.append(("label", text, icon))

    def operator(self, idname, text="", **kw):
        self.log.append(("operator", idname, text))
        return types.SimpleNamespace()

    def template_ID(self, data, name, new="", **kw):
        self.log.append(("prop", name, None))
        self.log.append(("new", name, new))

    def separator(self, **kw):
        pass

    def menu(self, *a, **kw):
        pass


def _context(scene, obj=None):
    with bpy.context.temp_override(scene=scene, view_layer=scene.view_layers[0]):
        dg = bpy.context.evaluated_depsgraph_get()
    return types.SimpleNamespace(scene=scene, object=obj, area=None, evaluated_depsgraph_get=lambda: dg)


def test_operators_are_undoable_and_documented(ext):
    for name in ("add_primitive", "add_operation", "add_fractal", "add_custom", "bake", "select", "new_node_tree",
                 "new_glsl_text"):
        op = getattr(bpy.ops.sdf, name)
        rna = op.get_rna_type()
        assert rna.description, name
        if name != "bake":  # baking writes files, it changes nothing to undo
            assert "UNDO" in getattr(bpy.types, rna.identifier).bl_options, name
        for prop in rna.properties:
            # Align, Location and Rotation are Blender's own (AddObjectHelper), as on its Add operators
            if prop.identifier not in ("rna_type", "filter_glob", "align", "location", "rotation"):
                assert prop.description, f"sdf.{name}.{prop.identifier} needs a tooltip"
    for group in (bpy.types.Object.bl_rna.properties["sdf"].fixed_type, bpy.types.Scene.bl_rna.properties["sdf"].fixed_type):
        for prop in group.properties:
            if prop.identifier not in ("rna_type", "name"):
                assert prop.description, f"{group.identifier}.{prop.identifier} needs a tooltip"


def test_add_primitive_and_wrap_in_operation(builder):
    scene = builder.scene
    with bpy.context.temp_override(scene=scene, view_layer=scene.view_layers[0], collection=scene.collection):
        scene.cursor.location = (1.0, 2.0, 3.0)
        assert bpy.ops.sdf.add_primitive(primitive="BOX") == {"FINISHED"}
        box = bpy.context.view_layer.objects.active
        builder.objects.append(box)
        assert box.sdf.kind == "PRIMITIVE" and box.sdf.primitive == "BOX" and box.empty_display_type == "CUBE"
        assert tuple(box.location) == (1.0, 2.0, 3.0)
        scene.cursor.location = (-1.0, 0.0, 0.0)
        bpy.ops.sdf.add_primitive(primitive="SPHERE")
        ball = bpy.context.view_layer.objects.active
        builder.objects.append(ball)
        before = {o.name: np.array(o.matrix_world) for o in (box, ball)}
        box.select_set(True)
        ball.select_set(True)
        assert bpy.ops.sdf.add_operation(operation="DIFFERENCE", blend=0.1) == {"FINISHED"}
        op = bpy.context.view_layer.objects.active
        builder.objects.append(op)
        bpy.context.view_layer.update()
    assert op.sdf.kind == "OPERATION" and op.sdf.operation == "DIFFERENCE" and abs(op.sdf.blend - 0.1) < 1e-6
    assert box.parent == op and ball.parent == op
    for o in (box, ball):  # wrapping keeps world placement
        np.testing.assert_allclose(np.array(o.matrix_world), before[o.name], atol=1e-6)


def test_object_panel_shows_only_fields_that_apply(builder, ext_mod):
    ui = ext_mod("addon.blender.ui")
    expect = {
        ("PRIMITIVE", "SPHERE"): {"kind", "color", "primitive", "radius"},
        ("PRIMITIVE", "BOX"): {"kind", "color", "primitive", "size", "rounding"},
        ("PRIMITIVE", "TORUS"): {"kind", "color", "primitive", "radius", "minor_radius"},
        ("PRIMITIVE", "CAPSULE"): {"kind", "color", "primitive", "radius", "height"},
        ("PRIMITIVE", "PLANE"): {"kind", "color", "primitive"},
        ("OPERATION", "SPHERE"): {"kind", "color", "operation", "blend"},
        ("FRACTAL", "SPHERE"): {"kind", "color", "fractal", "power", "iterations", "bailout"},
        ("CUSTOM", "SPHERE"): {"kind", "color", "text", "lipschitz"},
        ("NONE", "SPHERE"): {"kind"},
        ("NODES", "SPHERE"): {"kind", "node_tree"},
        ("MODIFIER", "SPHERE"): {"kind", "modifier", "modifier_amount"},
    }
    obj = builder.empty("Panel test", "NONE")
    for (kind, prim), props in expect.items():
        obj.sdf.kind, obj.sdf.primitive = kind, prim
        stub = StubLayout()
        ui.draw_object_settings(stub, obj)
        # beside the colour, on every SDF kind but a node tree's (its nodes have them)
        surface = {"specular", "roughness"} if kind not in ("NONE", "NODES", "MODIFIER") else set()
        assert {e[1] for e in stub.log if e[0] == "prop"} == props | surface, (kind, prim)


def test_add_custom_glsl_starts_from_a_template_that_draws(builder, ext_mod):
    scene = builder.scene
    read_scene = ext_mod("addon.blender.read_scene")
    with bpy.context.temp_override(scene=scene, view_layer=scene.view_layers[0], collection=scene.collection):
        assert bpy.ops.sdf.add_custom() == {"FINISHED"}
        obj = bpy.context.view_layer.objects.active
    builder.objects.append(obj)
    text = obj.sdf.text
    try:
        assert obj.sdf.kind == "CUSTOM" and text.name == f"{obj.name}.glsl" and "float sdf(vec3 p)" in text.as_string()
        tree = read_scene.read_tree(scene, read_scene.depsgraph_for(scene))
        assert tree.problems == [] and [n.name for n in tree.primitives()] == [obj.name]
        # the panel's New makes a Text from the same template, not a blank one that fails
        with bpy.context.temp_override(scene=scene, view_layer=scene.view_layers[0], object=obj):
            assert bpy.ops.sdf.new_glsl_text() == {"FINISHED"}
        fresh = obj.sdf.text
        assert fresh != text and fresh.as_string() == text.as_string()
        tree = read_scene.read_tree(scene, read_scene.depsgraph_for(scene))
        assert tree.problems == [] and [n.name for n in tree.primitives()] == [obj.name]
        bpy.data.texts.remove(fresh)
        log = StubLayout()
        obj.sdf.text = text
        ext_mod("addon.blender.ui").draw_object_settings(log, obj)
        assert ("new", "text", "sdf.new_glsl_text") in log.log
    finally:
        bpy.data.texts.remove(text)


def test_tree_panel_lists_objects_and_problems(builder, ext_mod):
    ui = ext_mod("addon.blender.ui")
    op = builder.empty("Cut", "OPERATION", operation="DIFFERENCE")
    builder.empty("Cut.a", "PRIMITIVE", parent=op, primitive="BOX")
    builder.empty("Cut.b", "PRIMITIVE", parent=op, primitive="SPHERE", radius=0.0)
    builder.empty("Lonely", "OPERATION")
    stub = StubLayout()
    panel = types.SimpleNamespace(layout=stub)
    ui.VIEW3D_PT_sdf_tree.draw(panel, _context(builder.scene))
    rows = [e[2] for e in stub.log if e[0] == "operator" and e[1] == "sdf.select"]
    assert rows == ["Cut  (difference)", "Cut.a", "Cut.b", "Lonely  (union)"]
    labels = [e[1] for e in stub.log if e[0] == "label" and e[2] == "ERROR"]
    assert any("zero size" in l for l in labels) and any("no SDF operands" in l for l in labels)
    assert ("label", "Viewport: not drawn yet", "TIME") in stub.log


UNDO_SCRIPT = """
import importlib, sys
sys.path[:0] = [sys.argv[-1], sys.argv[-1] + "/tests"]
from addon.blender import standalone
ext = standalone.enable_from_source()
import bpy
from viewport_util import overlay_frame, to_np, view3d
overlay = importlib.import_module(ext.__name__ + ".addon.blender.overlay")
read_scene = importlib.import_module(ext.__name__ + ".addon.blender.read_scene")


def step(op, **kw):
    # Blender pushes an undo step after each operator with the UNDO flag when a
    # user runs it; operators called from a background script get none, so
    # the push is done here, as Blender's window manager would.
    assert "UNDO" in getattr(bpy.types, op.get_rna_type().identifier).bl_options
    assert op(**kw) == {"FINISHED"}
    bpy.ops.ed.undo_push(message=op.get_rna_type().name)


def tree():
    scene = bpy.context.scene
    return read_scene.read_tree(scene, read_scene.depsgraph_for(scene), for_render=False)


def drawn():
    space, region, rv3d = view3d()
    state = overlay.ViewState()
    _, depth = overlay_frame(overlay, bpy.context.scene, to_np(rv3d.view_matrix), to_np(rv3d.window_matrix), 96, 64,
                             state, passes=2)
    assert not state.error, state.error
    return (depth < 1.0).any()


bpy.ops.ed.undo_push(message="start")
bpy.context.scene.cursor.location = (0.0, 0.0, 0.0)
step(bpy.ops.sdf.add_primitive, primitive="SPHERE")
assert [n.shape for n in tree().roots] == ["SPHERE"] and drawn()
bpy.ops.ed.undo()
assert tree().roots == [] and not drawn(), "undo left the primitive"
bpy.ops.ed.redo()
assert [n.shape for n in tree().roots] == ["SPHERE"] and drawn()
ball = next(o for o in bpy.context.scene.objects if o.sdf.kind == "PRIMITIVE")
name = ball.name  # undo replaces the data: Python references to it go stale
ball.select_set(True)
bpy.context.view_layer.objects.active = ball
step(bpy.ops.sdf.add_operation, operation="DIFFERENCE", blend=0.2)
assert [r.op for r in tree().roots] == ["DIFFERENCE"]
bpy.ops.ed.undo()
assert [n.shape for n in tree().roots] == ["SPHERE"], "undo left the wrap"
assert bpy.context.scene.objects[name].parent is None
assert not [o for o in bpy.context.scene.objects if o.sdf.kind == "OPERATION"]
bpy.ops.ed.redo()
assert [r.op for r in tree().roots] == ["DIFFERENCE"] and drawn()
print("UNDO-OK")
"""


def test_undo_and_redo_the_add_operators(tmp_path):
    """Adding a primitive and wrapping it in an operation each undo as one
    step and redo, and the viewport draws the scene as it is after each."""
    import os
    import subprocess
    import sys

    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    script = tmp_path / "undo.py"
    script.write_text(UNDO_SCRIPT)
    res = subprocess.run([sys.executable, str(script), root], capture_output=True, text=True, timeout=300, cwd=root)
    assert "UNDO-OK" in res.stdout, res.stdout[-3000:] + res.stderr[-3000:]


def test_wrapping_keeps_world_placement_under_a_moved_parent(builder):
    """Operands that already have a transformed parent keep where they are
    in the world when an operation wraps them (and so does a lone one)."""
    scene = builder.scene
    carrier = bpy.data.objects.new("Carrier", None)
    scene.collection.objects.link(carrier)
    builder.objects.append(carrier)
    carrier.location, carrier.rotation_euler, carrier.scale = (1.0, -2.0, 0.5), (0.3, 0.5, 1.1), (1.5, 1.5, 1.5)
    a = builder.empty("A", "PRIMITIVE", location=(0.4, 0.1, 0.0), parent=carrier, primitive="BOX")
    b = builder.empty("B", "PRIMITIVE", location=(-0.3, 0.6, 0.2), parent=carrier, primitive="SPHERE")
    lone = builder.empty("Lone", "PRIMITIVE", location=(2.0, 2.0, 0.0), rotation=(0.0, 0.4, 0.0), primitive="TORUS")
    builder.update()
    before = {o.name: np.array(o.matrix_world) for o in (a, b, lone)}
    with bpy.context.temp_override(scene=scene, view_layer=scene.view_layers[0], collection=scene.collection):
        for group in ((a, b), (a, lone)):
            for o in list(bpy.context.view_layer.objects.selected):
                o.select_set(False)
            for o in group:
                o.select_set(True)
            assert bpy.ops.sdf.add_operation(operation="UNION") == {"FINISHED"}
            builder.objects.append(bpy.context.view_layer.objects.active)
            bpy.context.view_layer.update()
            for o in group:
                assert o.parent == bpy.context.view_layer.objects.active
                np.testing.assert_allclose(np.array(o.matrix_world), before[o.name], atol=1e-5)


def test_the_add_menu_gives_a_new_meta_surface_a_field_radius(ext_mod):
    """Shift+A > SDF > Meta: at radius 0 a meta-surface is a plain union, so
    the menu starts it at NEW_META_RADIUS; the other operations start sharp."""
    ui = ext_mod("addon.blender.ui")
    made = []

    class Recorder(StubLayout):
        def operator(self, idname, text="", **kw):
            ns = types.SimpleNamespace()
            made.append((idname, text, ns))
            return ns

    ui.VIEW3D_MT_sdf_add.draw(types.SimpleNamespace(layout=Recorder()), None)
    ops = {text: ns for idname, text, ns in made if idname == "sdf.add_operation"}
    assert set(ops) == {"Union", "Intersection", "Difference", "Meta"}
    assert ops["Meta"].operation == "META" and ops["Meta"].blend == ui.NEW_META_RADIUS > 0.0
    assert all(not hasattr(ns, "blend") for text, ns in ops.items() if text != "Meta")


def test_the_sdf_engine_has_its_passes_panel_and_blenders_shared_panels(builder, ext_mod):
    """Under the SDF engine: the View Layer tab's Passes panel (only there)
    offers the passes the engine renders, and Blender's own output, format
    and colour-management panels show; unregistering takes the engine out
    of those panels again."""
    engine = ext_mod("addon.blender.engine")
    panel = engine.VIEWLAYER_PT_sdf_passes
    layer = builder.scene.view_layers[0]
    for name, shown in (("SDF_RENDER", True), ("CYCLES", False), ("BLENDER_WORKBENCH", False)):
        assert panel.poll(types.SimpleNamespace(engine=name)) is shown, name
    stub = StubLayout()
    panel.draw(types.SimpleNamespace(layout=stub), types.SimpleNamespace(view_layer=layer))
    props = {e[1] for e in stub.log if e[0] == "prop"}
    assert props == {"use_pass_z", "use_pass_normal", "use_pass_diffuse_color", "use_pass_steps"}
    assert layer.sdf.bl_rna.properties["use_pass_steps"].description
    shared = {"RENDER_PT_format", "RENDER_PT_frame_range", "RENDER_PT_output", "RENDER_PT_color_management",
              "DATA_PT_camera", "DATA_PT_lens", "DATA_PT_light"}
    assert all("SDF_RENDER" in getattr(bpy.types, p).COMPAT_ENGINES for p in shared)
    render = builder.scene.render
    render.engine = "SDF_RENDER"
    render.engine = "BLENDER_WORKBENCH"
    engine.unregister()
    try:
        assert not any("SDF_RENDER" in getattr(bpy.types, p).COMPAT_ENGINES for p in shared)
        with pytest.raises(TypeError):
            render.engine = "SDF_RENDER"
    finally:
        engine.register()
    render.engine = "SDF_RENDER"


def _tips(targets):
    """Where each arrow's head is: its matrix applied to (0, 0, value)."""
    from mathutils import Vector

    out = []
    for t in targets:
        value = t.get() if t.get is not None else getattr(t.data, t.prop)
        value = value[t.index] if t.index >= 0 else value
        out.append((t.prop, t.index, np.array(t.matrix @ Vector((0.0, 0.0, value)))))
    return out


def test_gizmos_end_where_their_values_reach(builder, ext_mod):
    """The gizmo group is registered; each arrow's head lands where its
    value reaches: an operation's Blend from the seam of its first two
    operands along its X axis (world units), a sphere's Radius on its
    surface, a box's half sizes on its faces and its Rounding down from the
    top, a torus' Minor Radius out from the ring, an Array modifier's Offset
    at the first copy and its Count at the last's reach (dragging sets whole
    copies), and a node's Radius placed by the Transform nodes above it."""
    from mathutils import Euler, Matrix, Vector

    gizmos = ext_mod("addon.blender.gizmos")
    assert "bl_rna" in gizmos.SDF_GGT_values.__dict__  # registered
    op = builder.empty("Giz op", "OPERATION", location=(1, 2, 3), rotation=(0, 0, 0.5), scale=(2, 2, 2),
                       operation="UNION", blend=0.3)
    builder.empty("Giz op.1", "PRIMITIVE", location=(-0.5, 0, 0), parent=op, primitive="SPHERE")
    builder.empty("Giz op.2", "PRIMITIVE", location=(1.5, 0, 0), parent=op, primitive="SPHERE")
    ball = builder.empty("Giz ball", "PRIMITIVE", location=(-1, 0, 0), rotation=(0.3, 0, 0), scale=(1.5, 1.5, 1.5),
                         primitive="SPHERE", radius=0.8)
    box = builder.empty("Giz box", "PRIMITIVE", location=(0, 3, 0), primitive="BOX", size=(0.5, 0.7, 0.9),
                        rounding=0.1)
    ring = builder.empty("Giz ring", "PRIMITIVE", location=(0, -3, 0), primitive="TORUS", radius=1.0,
                         minor_radius=0.25)
    arr = builder.empty("Giz array", "MODIFIER", location=(0, 0, 5), modifier="ARRAY", modifier_count=4,
                        modifier_offset=(0.0, 1.5, 0.0))
    plane = builder.empty("Giz plane", "PRIMITIVE", primitive="PLANE")
    builder.update()
    ((prop, _, tip),) = _tips(gizmos.gizmo_targets(op))
    seam = np.array(op.matrix_world @ Vector((0.5, 0.0, 0.0)))  # midway between its operands' origins
    assert prop == "blend"
    np.testing.assert_allclose(tip, seam + 0.3 * np.array([np.cos(0.5), np.sin(0.5), 0.0]), atol=1e-6)
    ((prop, _, tip),) = _tips(gizmos.gizmo_targets(ball))
    assert prop == "radius"
    np.testing.assert_allclose(tip, [-1 + 1.5 * 0.8, 0, 0], atol=1e-6)  # on the surface
    got = {(p, i): t for p, i, t in _tips(gizmos.gizmo_targets(box))}
    for i, face in enumerate(([0.5, 3, 0], [0, 3.7, 0], [0, 3, 0.9])):
        np.testing.assert_allclose(got[("size", i)], face, atol=1e-6)
    np.testing.assert_allclose(got[("rounding", -1)], [0, 3, 0.8], atol=1e-6)
    got = {p: t for p, _, t in _tips(gizmos.gizmo_targets(ring))}
    np.testing.assert_allclose(got["minor_radius"], [1.25, -3, 0], atol=1e-6)
    targets = gizmos.gizmo_targets(arr)
    got = {p: t for p, _, t in _tips(targets)}
    np.testing.assert_allclose(got["modifier_offset"], [0, 1.5, 5], atol=1e-6)
    np.testing.assert_allclose(got["modifier_count"], [0, 6.0, 5], atol=1e-6)
    count = next(t for t in targets if t.prop == "modifier_count")
    count.set(2.6 * 1.5)
    assert arr.sdf.modifier_count == 3  # the nearest whole copy
    offset = next(t for t in targets if t.prop == "modifier_offset")
    offset.set(1.0)
    np.testing.assert_allclose(arr.sdf.modifier_offset, (0.0, 1.0, 0.0), atol=1e-6)
    assert gizmos.gizmo_targets(plane) == [] and gizmos.gizmo_targets(None) == []

    tree = bpy.data.node_groups.new("Giz tree", "SDFNodeTree")
    try:
        out = tree.nodes.new("SDFNodeOutput")
        node = tree.nodes.new("SDFNodeSphere")
        node.radius = 0.4
        inner, outer = tree.nodes.new("SDFNodeTransform"), tree.nodes.new("SDFNodeTransform")
        inner.translation = (1.0, 0.0, 0.0)
        outer.rotation, outer.scale = (0.0, 0.0, math.pi / 2), (2.0, 2.0, 2.0)
        tree.links.new(node.outputs[0], inner.inputs[0])
        tree.links.new(inner.outputs[0], outer.inputs[0])
        tree.links.new(outer.outputs[0], out.inputs[0])
        owner = builder.empty("Giz owner", "NODES", location=(0, 0, -2))
        owner.sdf.node_tree = tree
        tree.nodes.active = node
        builder.update()
        ((prop, _, tip),) = _tips(gizmos.gizmo_targets(owner))
        # the ball's centre: turned a quarter about Z and doubled, (0, 2, 0); its radius 0.8 in the world,
        # along the turned X axis (world Y)
        assert prop == "radius"
        np.testing.assert_allclose(tip, [0, 2 + 0.8, -2], atol=1e-6)
        tree.nodes.active = out
        assert gizmos.gizmo_targets(owner) == []
    finally:
        bpy.data.node_groups.remove(tree)


class _Arrow:
    """Stands in for a GIZMO_GT_arrow_3d, with the rule a real window showed
    (tools/window_checks.py): target_set_prop refuses a component index of
    1 or more, "index 1 must be below 1", as the arrow's offset is one number."""

    def __init__(self):
        self.get = self.set = self.prop = None
        self.hide, self.matrix_basis = False, None

    def target_set_prop(self, name, data, prop, index=-1):
        if index >= 1:
            raise RuntimeError(f"Gizmo target property 'GIZMO_GT_arrow_3d.{name}', index {index} must be below 1")
        self.prop = (data, prop, index)

    def target_set_handler(self, name, get, set):
        self.get, self.set = get, set

    def target_is_valid(self, name):
        return self.prop is not None or self.get is not None


def test_the_gizmo_group_binds_each_arrow_to_its_value(builder, ext_mod):
    """Setup and refresh, run on a stand-in of Blender's arrows: a box's
    three half sizes are bound so that each arrow reads and sets its own
    component alone, its Rounding to the number itself; another active
    object gets fresh arrows, and a refresh with the same targets keeps them."""
    gizmos = ext_mod("addon.blender.gizmos")
    box = builder.empty("Bind box", "PRIMITIVE", primitive="BOX", size=(0.5, 0.7, 0.9), rounding=0.1)
    ball = builder.empty("Bind ball", "PRIMITIVE", primitive="SPHERE", radius=0.8)
    builder.update()
    made, removed = [], []
    group = types.SimpleNamespace(gizmos=types.SimpleNamespace(new=lambda kind: made.append(_Arrow()) or made[-1],
                                                               remove=removed.append))
    for name in ("setup", "refresh"):
        setattr(group, name, getattr(gizmos.SDF_GGT_values, name).__get__(group))
    group.setup(types.SimpleNamespace(object=box))
    arrows = list(group.arrows)
    assert len(arrows) == 4 and not any(a.hide for a in arrows)
    for i, arrow in enumerate(arrows[:3]):
        assert arrow.get() == pytest.approx(box.sdf.size[i])
        arrow.set(2.0 + i)
    np.testing.assert_allclose(box.sdf.size, (2.0, 3.0, 4.0))
    assert arrows[3].prop == (box.sdf, "rounding", -1)
    group.refresh(types.SimpleNamespace(object=box))
    assert group.arrows == arrows and removed == []
    group.refresh(types.SimpleNamespace(object=ball))
    assert removed == arrows and len(group.arrows) == 1 and group.arrows[0].prop == (ball.sdf, "radius", -1)


BRITISH = r"\b(colour|centre|behaviour|grey|metre|favour|normalis|optimis|initialis|visualis|analyse|licence)"


def _own_tooltips(ext_mod) -> list[tuple[str, str]]:
    """The tooltips the extension itself writes: its operators', panels' and
    nodes' descriptions and those of the properties and enum items it adds
    (not the ones its classes inherit from Blender's)."""
    out = []
    for module in ("engine", "gizmos", "nodes", "operators", "prefs", "props", "ui"):
        for cls in ext_mod(f"addon.blender.{module}")._classes:
            out.append((cls.__name__, getattr(cls, "bl_description", "")))
            if issubclass(cls, (bpy.types.Operator, bpy.types.Node)):  # their docstring is the tooltip
                out.append((cls.__name__, " ".join((cls.__doc__ or "").split())))
            rna = getattr(cls, "bl_rna", None)
            if rna is None:
                continue
            inherited = {p.identifier for p in rna.base.properties} if rna.base is not None else set()
            for prop in rna.properties:
                if prop.identifier in inherited or prop.identifier in ("rna_type", "name"):
                    continue
                out.append((f"{cls.__name__}.{prop.identifier}", prop.description))
                for item in getattr(prop, "enum_items", ()):
                    out.append((f"{cls.__name__}.{prop.identifier}.{item.identifier}", item.description))
    return [(where, (text or "").strip()) for where, text in out if (text or "").strip()]


def test_tooltips_are_one_sentence_for_users(ext_mod):
    """A tooltip is one sentence an artist can act on: no second sentence,
    no timings, renderer names, bench commands or citations (those are in
    docs/)."""
    import re
    tips = _own_tooltips(ext_mod)
    assert len(tips) > 150  # 253 when written
    forbidden = r"llvmpipe|measured|\bbench\b|\bms\b|\bpaper\b|section \d|et al|\(\d{4}\)|\b(19|20)\d\d\b|\./sdf|Valasek"
    bad = [(w, t) for w, t in tips
           if re.search(forbidden, t, re.IGNORECASE) or re.search(r"\. +[A-Z]", t.replace("e.g. ", ""))]
    assert bad == [], "\n".join(f"{w}: {t}" for w, t in bad)


def test_labels_and_tooltips_are_american_english(ext_mod):
    """Every label and tooltip the extension registers (operators, panels,
    menus, nodes, properties and their enum items) in Blender's American
    English."""
    import re
    texts = []
    for module in ("engine", "gizmos", "nodes", "operators", "prefs", "props", "ui"):
        for cls in ext_mod(f"addon.blender.{module}")._classes:
            texts += [(cls.__name__, getattr(cls, "bl_label", "")), (cls.__name__, getattr(cls, "bl_description", ""))]
            if hasattr(cls, "bl_idname") and cls.__doc__ and issubclass(cls, bpy.types.Operator):
                texts.append((cls.__name__, cls.__doc__))
            rna = getattr(cls, "bl_rna", None)
            for prop in (rna.properties if rna is not None else ()):
                texts += [(f"{cls.__name__}.{prop.identifier}", prop.name),
                          (f"{cls.__name__}.{prop.identifier}", prop.description)]
                for item in getattr(prop, "enum_items", ()):
                    texts += [(f"{cls.__name__}.{prop.identifier}", item.name),
                              (f"{cls.__name__}.{prop.identifier}", item.description)]
    assert len(texts) > 500
    british = [(where, text) for where, text in texts if re.search(BRITISH, text or "", re.IGNORECASE)]
    assert british == [], "\n".join(f"{w}: {t}" for w, t in british)


def test_lengths_carry_their_unit_and_the_torus_its_major_radius(builder, ext_mod):
    props = bpy.types.Object.bl_rna.properties["sdf"].fixed_type.properties
    assert props["size"].subtype == "XYZ_LENGTH"
    for name in ("radius", "minor_radius", "height", "rounding", "blend", "bailout", "taylor_r0", "bound_radius",
                 "modifier_amount"):
        assert props[name].unit == "LENGTH" and props[name].subtype == "DISTANCE", name
    scene = bpy.types.Scene.bl_rna.properties["sdf"].fixed_type.properties
    for name in ("max_distance", "ao_distance"):
        assert scene[name].subtype == "DISTANCE" and scene[name].soft_max < 1e30, name
    obj = builder.empty("Ring", "PRIMITIVE", primitive="TORUS")
    stub = StubLayout()
    ext_mod("addon.blender.ui").draw_object_settings(stub, obj)
    assert ("prop", "radius", "Major Radius") in stub.log


def test_the_object_panel_shows_on_objects_that_can_take_part(builder, ext_mod):
    panel = ext_mod("addon.blender.ui").OBJECT_PT_sdf
    empty = builder.empty("Plain", "NONE")
    cam = builder.camera((0, -5, 0), (1.5, 0, 0))
    lamp = bpy.data.objects.new("Lamp", bpy.data.lights.new("Lamp", "POINT"))
    builder.scene.collection.objects.link(lamp)
    builder.objects.append(lamp)
    shown = {o.name: panel.poll(types.SimpleNamespace(object=o)) for o in (empty, cam, lamp)}
    assert shown == {"Plain": True, cam.name: False, "Lamp": False}
    assert panel.poll(types.SimpleNamespace(object=None)) is False


def test_operands_under_a_plain_empty_are_counted(builder, ext_mod):
    """A plain empty between an operation and its operands is transparent:
    the panel lists the operands it renders, not 'No SDF operands'."""
    op = builder.empty("Cut", "OPERATION", operation="DIFFERENCE")
    holder = builder.empty("Holder", "NONE", parent=op)
    builder.empty("Base", "PRIMITIVE", parent=holder, primitive="BOX")
    builder.empty("cutter", "PRIMITIVE", parent=holder, primitive="SPHERE")
    stub = StubLayout()
    ext_mod("addon.blender.ui").draw_operands(stub, op)
    labels = [e[1] for e in stub.log if e[0] == "label"]
    assert labels == ["2 operands, in order"]
    assert [e[2] for e in stub.log if e[0] == "operator" and e[1] == "sdf.select"] == ["Base", "cutter  (cuts)"]


def test_add_operators_place_the_new_object_as_blenders_do(builder):
    """Align, Location and Rotation in the redo panel (AddObjectHelper), and
    the empty's display size follows its primitive's size."""
    scene = builder.scene
    with bpy.context.temp_override(scene=scene, view_layer=scene.view_layers[0], collection=scene.collection):
        assert bpy.ops.sdf.add_primitive(primitive="BOX", location=(1.0, 2.0, 3.0), rotation=(0.0, 0.0, 0.5)) \
            == {"FINISHED"}
        obj = bpy.context.view_layer.objects.active
    builder.objects.append(obj)
    assert tuple(obj.location) == pytest.approx((1.0, 2.0, 3.0)) and obj.rotation_euler.z == pytest.approx(0.5)
    assert obj.users_collection[0] == scene.collection and obj.select_get(view_layer=scene.view_layers[0])
    assert obj.empty_display_type == "CUBE" and obj.empty_display_size == pytest.approx(1.0)
    obj.sdf.size = (0.3, 0.8, 0.5)
    assert obj.empty_display_size == pytest.approx(0.8)
    obj.sdf.primitive, obj.sdf.radius, obj.sdf.minor_radius = "TORUS", 1.5, 0.25
    assert obj.empty_display_size == pytest.approx(1.75)
    obj.sdf.primitive, obj.sdf.radius = "SPHERE", 0.4
    assert obj.empty_display_size == pytest.approx(0.4)
    obj.sdf.primitive, obj.sdf.radius, obj.sdf.height = "CAPSULE", 0.2, 3.0
    assert obj.empty_display_size == pytest.approx(1.5)


def test_engine_settings_live_in_render_properties_with_advanced_closed(ext_mod):
    """Under the SDF engine every scene.sdf setting is in a Render
    Properties panel, expert ones in closed Advanced sub-panels; under
    another engine the same panels sit in Scene Properties under SDF
    Rendering (the overlay still draws); the viewport's own switches are in
    the 3D view's Overlays popover."""
    ui = ext_mod("addon.blender.ui")
    scene = bpy.context.scene
    every = {p.identifier for p in scene.sdf.bl_rna.properties} - {"rna_type", "name"}
    assert len(every) == 18
    for engine, panels, other in (("SDF_RENDER", ui.RENDER_PANELS, ui.SCENE_PANELS),
                                  ("BLENDER_WORKBENCH", ui.SCENE_PANELS, ui.RENDER_PANELS)):
        ctx = types.SimpleNamespace(engine=engine, scene=scene)
        assert all(p.poll(ctx) for p in panels) and not any(p.poll(ctx) for p in other), engine
        drawn = {}
        for p in panels:
            stub = StubLayout()
            me = types.SimpleNamespace(layout=stub, section=p.section, header_section=p.header_section)
            p.draw(me, ctx)
            p.draw_header(me, ctx)
            for entry in stub.log:
                if entry[0] == "prop":
                    drawn.setdefault(entry[1], []).append(p)
        missing = every - {"show_in_viewport"} - set(drawn)
        assert missing == set(), (engine, missing)
        assert all(p.bl_context == ("render" if engine == "SDF_RENDER" else "scene") for p in panels)
    assert ui.SCENE_PT_sdf.poll(types.SimpleNamespace(engine="CYCLES"))
    assert not ui.SCENE_PT_sdf.poll(types.SimpleNamespace(engine="SDF_RENDER"))
    assert all(p.bl_parent_id == "SCENE_PT_sdf" for p in ui.SCENE_PANELS if "advanced" not in p.__name__)
    # the expert settings are in the closed sub-panels, the everyday ones are not
    advanced = {p.__name__: p for p in ui.RENDER_PANELS}["RENDER_PT_sdf_tracing_advanced"]
    assert "DEFAULT_CLOSED" in advanced.bl_options and advanced.bl_parent_id == "RENDER_PT_sdf_tracing"
    stub = StubLayout()
    advanced.draw(types.SimpleNamespace(layout=stub, section=advanced.section),
                  types.SimpleNamespace(engine="SDF_RENDER", scene=scene))
    assert {e[1] for e in stub.log if e[0] == "prop"} == {"preview_step_method", "culling", "normal_method",
                                                            "normal_epsilon", "tile_size"}
    tracing = {p.__name__: p for p in ui.RENDER_PANELS}["RENDER_PT_sdf_tracing"]
    assert "DEFAULT_CLOSED" not in getattr(tracing, "bl_options", set())
    # registered, so Blender draws them where their bl_context and parent say
    for p in (*ui.RENDER_PANELS, *ui.SCENE_PANELS, ui.VIEW3D_PT_sdf_overlay):
        assert hasattr(bpy.types, p.__name__), p.__name__
    assert ui.VIEW3D_PT_sdf_overlay.bl_parent_id == "VIEW3D_PT_overlay" and hasattr(bpy.types, "VIEW3D_PT_overlay")
    stub = StubLayout()
    ui.VIEW3D_PT_sdf_overlay.draw(types.SimpleNamespace(layout=stub), types.SimpleNamespace(scene=scene))
    assert [e[1] for e in stub.log if e[0] == "prop"] == ["show_in_viewport", "viewport_samples"]
