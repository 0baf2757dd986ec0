# SPDX-License-Identifier: GPL-3.0-or-later
"""Reading objects into the tree, the operator, the CLI command and large frames."""
from __future__ import annotations

import math
import os
import types

import bpy
import numpy as np


def _read(builder, ext_mod, layer=None):
    """The tree a render reads: through Blender's render depsgraph."""
    rs = ext_mod("addon.blender.read_scene")
    engine = ext_mod("addon.blender.engine")
    layer = layer or builder.scene.view_layers[0].name
    if builder.scene.camera is None:  # Blender renders nothing without one
        builder.camera((0, -9, 0), (math.radians(90), 0, 0), width=8, height=8)
    return engine.with_render_depsgraph(builder.scene, layer, lambda dg: rs.read_tree(builder.scene, dg))


def test_tree_follows_parenting_and_names(builder, ext_mod):
    e = builder.empty
    op = e("Op", "OPERATION", operation="DIFFERENCE", blend=0.2)
    e("b second", "PRIMITIVE", parent=op, primitive="BOX")
    carrier = bpy.data.objects.new("plain carrier", None)  # a non-SDF object in between is transparent
    builder.scene.collection.objects.link(carrier)
    builder.objects.append(carrier)
    carrier.parent = op
    e("a first", "PRIMITIVE", parent=carrier, primitive="SPHERE")
    e("Root sphere", "PRIMITIVE", location=(3, 0, 0), primitive="SPHERE")
    tree = _read(builder, ext_mod)
    assert [r.name for r in tree.roots] == ["Op", "Root sphere"]
    diff = tree.roots[0]
    assert diff.op == "DIFFERENCE" and abs(diff.blend - 0.2) < 1e-6
    assert [c.name for c in diff.children] == ["a first", "b second"]
    assert tree.problems == []


def test_primitive_children_union_with_it(builder, ext_mod):
    base = builder.empty("Base", "PRIMITIVE", primitive="BOX")
    builder.empty("Knob", "PRIMITIVE", parent=base, location=(0, 0, 1), primitive="SPHERE", radius=0.3)
    (root,) = _read(builder, ext_mod).roots
    assert root.op == "UNION" and [c.name for c in root.children] == ["Base", "Knob"]


def test_problems_name_the_object(builder, ext_mod):
    builder.empty("Lonely op", "OPERATION", operation="INTERSECTION")
    builder.empty("Flat ball", "PRIMITIVE", primitive="SPHERE", radius=0.0)
    builder.empty("Squashed", "PRIMITIVE", primitive="BOX", scale=(1, 0, 1))
    problems = {p.name: p.message for p in _read(builder, ext_mod).problems}
    assert "no SDF operands" in problems["Lonely op"]
    assert "zero size" in problems["Flat ball"]
    assert "scale is zero" in problems["Squashed"]


def test_hidden_objects_drop_out_with_their_subtree(builder, ext_mod):
    op = builder.empty("Group", "OPERATION", operation="UNION")
    builder.empty("Inside", "PRIMITIVE", parent=op, primitive="SPHERE")
    builder.empty("Visible", "PRIMITIVE", location=(3, 0, 0), primitive="SPHERE")
    op.hide_render = True
    tree = _read(builder, ext_mod)
    assert [r.name for r in tree.roots] == ["Visible"]


def _simple(builder, width=96, height=64):
    builder.empty("Ball", "PRIMITIVE", primitive="SPHERE")
    builder.camera((0, -6, 0), (math.radians(90), 0, 0), width=width, height=height)


def test_operator_bakes_and_reports(builder, tmp_path):
    _simple(builder)
    out = tmp_path / "op.exr"
    with bpy.context.temp_override(scene=builder.scene):
        assert bpy.ops.sdf.bake(filepath=str(out)) == {"FINISHED"}
    assert out.is_file()
    draw_funcs = bpy.types.TOPBAR_MT_render._dyn_ui_initialize()
    assert any(getattr(f, "__name__", "") == "_render_menu" for f in draw_funcs)


def test_operator_error_is_reported_not_raised(builder, tmp_path):
    builder.empty("Ball", "PRIMITIVE", primitive="SPHERE")  # no camera
    with bpy.context.temp_override(scene=builder.scene):
        try:
            bpy.ops.sdf.bake(filepath=str(tmp_path / "x.exr"))
        except RuntimeError as exc:  # background mode turns ERROR reports into exceptions
            assert "has no camera" in str(exc)
        else:
            raise AssertionError("expected the operator to report the missing camera")
    assert not (tmp_path / "x.exr").exists()


def test_cli_command(builder, ext_mod, tmp_path):
    _simple(builder)
    cli = ext_mod("addon.blender.cli")
    assert cli._cli_handle is not None  # registered as `blender -c sdf`
    out = tmp_path / "cli.png"
    assert cli.main(["bake", "--out", str(out), "--scene", builder.scene.name, "--width", "40"]) == 0
    assert out.is_file()
    assert cli.main(["bake", "--out", str(out), "--scene", "no such scene"]) == 2
    assert cli.main(["bake"]) == 2
    assert cli.main(["frobnicate"]) == 2


def test_large_frame_renders_in_tiles(builder, ext_mod):
    _simple(builder, 4096, 2160)
    builder.scene.sdf.samples = 1
    calls = []
    res, _ = ext_mod("addon.blender.bake").render_scene(builder.scene, progress=lambda d, t: calls.append((d, t)))
    assert res.depth.shape == (2160, 4096)
    assert len(calls) == 40 and calls[-1] == (40, 40)  # 512-pixel tiles: 8 x 5
    hit = res.depth < 1e9
    ys, xs = np.nonzero(hit)
    assert abs(xs.mean() - 2047.5) < 2 and abs(ys.mean() - 1079.5) < 2  # centred sphere


def test_resolution_percentage_and_overrides(builder, ext_mod):
    _simple(builder, 200, 100)
    builder.scene.render.resolution_percentage = 50
    render_size = ext_mod("addon.blender.read_scene").render_size
    assert render_size(builder.scene) == (100, 50)
    assert render_size(builder.scene, 64, 64) == (64, 64)
    assert render_size(builder.scene, width=80) == (80, 40)
    assert render_size(builder.scene, height=30) == (60, 30)
    res, _ = ext_mod("addon.blender.bake").render_scene(builder.scene)
    assert res.depth.shape == (50, 100)


def _read_viewport(builder, ext_mod):
    rs = ext_mod("addon.blender.read_scene")
    return rs.read_tree(builder.scene, rs.depsgraph_for(builder.scene), for_render=False)


def test_viewport_hiding_drops_objects_from_the_viewport_only(builder, ext_mod):
    group = builder.empty("Group", "OPERATION", operation="UNION")
    builder.empty("Inside", "PRIMITIVE", parent=group, primitive="SPHERE")
    eye = builder.empty("Eye hidden", "PRIMITIVE", location=(3, 0, 0), primitive="SPHERE")
    off = builder.empty("Viewport off", "PRIMITIVE", location=(-3, 0, 0), primitive="BOX")
    builder.empty("Render off", "PRIMITIVE", location=(0, 3, 0), primitive="TORUS").hide_render = True
    layer = builder.scene.view_layers[0]
    group.hide_set(True, view_layer=layer)  # the eye in the outliner: hides its subtree too
    eye.hide_set(True, view_layer=layer)
    off.hide_viewport = True  # the monitor: disabled in viewports
    assert [r.name for r in _read_viewport(builder, ext_mod).roots] == ["Render off"]
    assert [r.name for r in _read(builder, ext_mod).roots] == ["Eye hidden", "Group", "Viewport off"]


def test_constraints_and_drivers_place_and_size_objects(builder, ext_mod):
    ctrl = builder.empty("Ctrl", "NONE", location=(0.7, 0.0, 0.0))
    driven = builder.empty("Driven", "PRIMITIVE", primitive="SPHERE", radius=1.0)
    fc = driven.sdf.driver_add("radius")
    var = fc.driver.variables.new()
    var.name, var.type = "x", "TRANSFORMS"
    var.targets[0].id, var.targets[0].transform_type = ctrl, "LOC_X"
    fc.driver.expression = "x * 2"
    follower = builder.empty("Follower", "PRIMITIVE", primitive="BOX")
    follower.constraints.new("COPY_LOCATION").target = ctrl
    builder.update()
    for x in (0.7, 1.1):
        ctrl.location.x = x
        builder.update()
        roots = {n.name: n for n in _read(builder, ext_mod).roots}
        assert abs(roots["Driven"].radius - 2 * x) < 1e-6
        np.testing.assert_allclose(roots["Follower"].matrix[:3, 3], (x, 0.0, 0.0), atol=1e-6)
    # and the render follows: the driven sphere's silhouette grows
    builder.camera((0, -9, 0), (math.radians(90), 0, 0), width=64, height=48)
    render = ext_mod("addon.blender.bake").render_scene
    small = (render(builder.scene, samples=1)[0].depth < 1e9).sum()
    ctrl.location.x = 1.3
    builder.update()
    assert (render(builder.scene, samples=1)[0].depth < 1e9).sum() > small * 1.2


def test_algebraic_solid_as_a_csg_operand(builder, ext_mod):
    """A box minus an algebraic unit ball (a hard operation: the oracle's
    ball is an exact sphere, the same set), and a soft union of an algebraic
    ball with a primitive (blending the documented field f / |grad f|)."""
    import algebraic_reference as aref
    import reference as ref
    import scenes_ref
    import test_accuracy

    cut = builder.empty("Cut", "OPERATION", operation="DIFFERENCE")
    box = builder.empty("Cut.1 Box", "PRIMITIVE", parent=cut, primitive="BOX", size=(0.9, 0.9, 0.9))
    ball = builder.empty("Cut.2 Ball", "ALGEBRAIC", parent=cut, location=(0.5, -0.5, 0.5), polynomial="x^2+y^2+z^2-1",
                         bound_radius=1.3, mode="SOLID")
    pair = builder.empty("Pair", "OPERATION", location=(0, 2.5, 0), operation="UNION", blend=0.3)
    blob = builder.empty("Pair.1 Blob", "ALGEBRAIC", parent=pair, polynomial="x^2+y^2+z^2-0.49", bound_radius=1.0,
                         mode="SOLID")
    knob = builder.empty("Pair.2 Knob", "PRIMITIVE", parent=pair, location=(0.6, 0, 0.3), primitive="SPHERE",
                         radius=0.4)
    builder.camera((4.5, -5.0, 4.0), scenes_ref.look_at((4.5, -5.0, 4.0), (0, 1.0, 0)), lens=40, width=160, height=120)
    builder.update()
    tree = ref.Op("UNION", [
        ref.Op("DIFFERENCE", [scenes_ref.prim(box), ref.Prim("SPHERE", dict(radius=1.0), scenes_ref.matrix(ball))]),
        ref.Op("UNION", [ref.Implicit(aref.parse_poly("x^2+y^2+z^2-0.49"), 1.0, "SOLID", scenes_ref.matrix(blob)),
                         scenes_ref.prim(knob)], blend=0.3)])
    result, problems = ext_mod("addon.blender.bake").render_scene(builder.scene, samples=1)
    assert problems == []
    m = test_accuracy.compare(builder.scene, tree, 3.0, result)
    print({k: v for k, v in m.items() if not k.startswith("ref_")})
    # measured: mismatch 0, depth p99 5.8e-5 of the scene size, normal p99 0.054 degrees
    assert m["compared"] > 1000 and m["mismatch"] <= 5e-4
    assert m["depth_p99"] <= 1.8e-4 and m["normal_p99"] <= 0.2


class _ModalBake:
    """Stands in for an SDF_OT_bake instance (Blender makes those only for a
    running operator): the operator's own methods, its properties as
    attributes, and its reports collected."""

    def __init__(self, op_class, filepath):
        self.filepath, self.samples, self.invoked, self.reports = filepath, 1, True, []
        for name in ("execute", "modal", "_advance", "_end_modal"):
            setattr(self, name, getattr(op_class, name).__get__(self))

    def report(self, kind, text):
        self.reports.append((set(kind), text))


def test_the_bake_operator_is_modal_in_a_window_a_tile_a_timer_event_and_esc_writes_nothing(
        builder, ext_mod, tmp_path, monkeypatch):
    """In an interactive Blender the operator bakes a tile per timer event
    and passes every other event through, so Blender keeps drawing, with the
    progress bar and the status text; Esc closes the bake with nothing
    written; run to its end it writes what a blocking bake writes."""
    operators = ext_mod("addon.blender.operators")
    builder.empty("Ball", "PRIMITIVE", primitive="SPHERE")
    builder.camera((0, -6, 0), (math.radians(90), 0, 0), width=80, height=60)
    builder.scene.sdf.tile_size = 32  # 3 x 2 tiles
    monkeypatch.setattr(operators, "modal_bake", lambda context, invoked: invoked)
    wm = bpy.context.window_manager
    status, handlers = [], []
    # Blender's own progress bar and timers; the modal handler (Blender takes only real operators) recorded
    fake_wm = types.SimpleNamespace(**{n: getattr(wm, n) for n in ("progress_begin", "progress_update", "progress_end",
                                                                   "event_timer_add", "event_timer_remove")},
                                    modal_handler_add=handlers.append)
    ctx = types.SimpleNamespace(scene=builder.scene, window=wm.windows[0], window_manager=fake_wm,
                                workspace=types.SimpleNamespace(status_text_set=status.append))
    timer = lambda op: types.SimpleNamespace(type="TIMER", timer=op._timer)  # noqa: E731

    cut = tmp_path / "cut.exr"
    op = _ModalBake(operators.SDF_OT_bake, str(cut))
    assert op.execute(ctx) == {"RUNNING_MODAL"} and (op._done, op._total) == (1, 6) and handlers == [op]
    assert op.modal(ctx, types.SimpleNamespace(type="MOUSEMOVE")) == {"PASS_THROUGH"} and op._done == 1
    assert op.modal(ctx, timer(op)) == {"PASS_THROUGH"} and op._done == 2
    assert status[-1] == "Baking SDF frame: tile 2 of 6 (Esc to cancel)"
    assert op.modal(ctx, types.SimpleNamespace(type="ESC")) == {"CANCELLED"}
    assert not cut.exists() and os.listdir(tmp_path) == [] and status[-1] is None
    assert "cancelled after 2 of 6 tiles" in op.reports[-1][1]

    whole = tmp_path / "whole.exr"
    op = _ModalBake(operators.SDF_OT_bake, str(whole))
    results = [op.execute(ctx)]
    while results[-1] == {"RUNNING_MODAL"} or results[-1] == {"PASS_THROUGH"}:
        results.append(op.modal(ctx, timer(op)))
    assert results[-1] == {"FINISHED"} and len(results) == 7  # the first tile in execute, five events, the end
    assert op.reports[-1][0] == {"INFO"} and "Baked" in op.reports[-1][1]
    blocking = tmp_path / "blocking.exr"
    ext_mod("addon.blender.bake").bake(builder.scene, str(blocking), samples=1)
    # a script's call in the same window (no invoke, no file browser) bakes at once
    script = tmp_path / "script.exr"
    op = _ModalBake(operators.SDF_OT_bake, str(script))
    op.invoked = False
    assert op.execute(ctx) == {"FINISHED"} and script.exists() and len(handlers) == 2
    import OpenImageIO as oiio
    a, b = (np.array(oiio.ImageBuf(str(p)).get_pixels(oiio.FLOAT)) for p in (whole, blocking))
    assert (a[..., 3] > 0).mean() > 0.05
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(np.array(oiio.ImageBuf(str(script)).get_pixels(oiio.FLOAT)), b)


def test_only_a_bake_started_from_the_interface_is_modal(ext_mod, monkeypatch):
    """Modal (a tile a timer event) needs all three: started through the
    file browser, a window, and an interactive Blender."""
    operators = ext_mod("addon.blender.operators")
    monkeypatch.setattr(operators, "bpy", types.SimpleNamespace(app=types.SimpleNamespace(background=False)))
    window, none = types.SimpleNamespace(window=object()), types.SimpleNamespace(window=None)
    assert operators.modal_bake(window, True)
    assert not operators.modal_bake(window, False)  # a script's bpy.ops.sdf.bake(filepath=...)
    assert not operators.modal_bake(none, True)
    monkeypatch.setattr(operators, "bpy", types.SimpleNamespace(app=types.SimpleNamespace(background=True)))
    assert not operators.modal_bake(window, True)
