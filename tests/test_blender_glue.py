# SPDX-License-Identifier: GPL-3.0-or-later
"""Reading objects into the tree, the operator, the CLI command and large frames."""
from __future__ import annotations

import math
import os

import bpy
import numpy as np


def _read(builder, ext_mod):
    rs = ext_mod("addon.blender.read_scene")
    with bpy.context.temp_override(scene=builder.scene, view_layer=builder.scene.view_layers[0]):
        dg = bpy.context.evaluated_depsgraph_get()
    return rs.read_tree(builder.scene, dg)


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
