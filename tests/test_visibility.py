# SPDX-License-Identifier: GPL-3.0-or-later
"""What Blender shows is what renders: collection visibility and exclusion,
view layers, collection instances (nested ones too) and linked duplicates,
read through the depsgraph the way Blender defines them, and the operand
order the Outliner shows."""
from __future__ import annotations

import math
import os

import bpy
import numpy as np
import OpenImageIO as oiio

import reference as ref
import scenes_ref
import test_accuracy


def _collection(builder, name, parent=None):
    coll = bpy.data.collections.new(name)
    (parent or builder.scene.collection).children.link(coll)
    builder.collections = getattr(builder, "collections", []) + [coll]
    return coll


def _move(obj, coll, builder):
    for c in list(obj.users_collection):
        c.objects.unlink(obj)
    coll.objects.link(obj)


def _layers_of(layer):
    """A view layer's collection tree, synced: Blender 5.3 builds (and
    re-syncs) it on the layer's update, where 4.5 and 5.0 keep it current."""
    with bpy.context.temp_override(scene=layer.id_data, view_layer=layer):
        layer.update()
    return layer.layer_collection


def _render_roots(builder, ext_mod, layer=None):
    """Root names of the tree a render reads (Blender's render depsgraph)."""
    rs, engine = ext_mod("addon.blender.read_scene"), ext_mod("addon.blender.engine")
    if builder.scene.camera is None:
        builder.camera((0, -9, 0), (math.radians(90), 0, 0), width=8, height=8)
    layer = layer or builder.scene.view_layers[0].name
    tree = engine.with_render_depsgraph(builder.scene, layer, lambda dg: rs.read_tree(builder.scene, dg))
    return sorted(r.name for r in tree.roots)


def _viewport_roots(builder, ext_mod):
    rs = ext_mod("addon.blender.read_scene")
    return sorted(r.name for r in rs.read_tree(builder.scene, rs.depsgraph_for(builder.scene)).roots)


def _cleanup(builder):
    for coll in getattr(builder, "collections", []):
        bpy.data.collections.remove(coll)


def test_collection_visibility_as_blender_defines_it(builder, ext_mod):
    """Disable in Renders drops a collection's objects from renders only,
    Disable in Viewports from viewports only (a render still draws them),
    the view layer's eye from that layer's viewport, and Exclude from both."""
    e = builder.empty
    names = {}
    for tag in ("render_off", "viewport_off", "eye_off", "excluded", "plain"):
        coll = _collection(builder, f"Coll {tag}")
        names[tag] = e(f"Ball {tag}", "PRIMITIVE", primitive="SPHERE")
        _move(names[tag], coll, builder)
    bpy.data.collections["Coll render_off"].hide_render = True
    bpy.data.collections["Coll viewport_off"].hide_viewport = True
    layer = builder.scene.view_layers[0]
    _layers_of(layer).children["Coll eye_off"].hide_viewport = True
    _layers_of(layer).children["Coll excluded"].exclude = True
    try:
        assert _render_roots(builder, ext_mod) == ["Ball eye_off", "Ball plain", "Ball viewport_off"]
        assert _viewport_roots(builder, ext_mod) == ["Ball plain", "Ball render_off"]
    finally:
        _cleanup(builder)


def _layers_by_view_layer(path) -> dict[str, dict[str, np.ndarray]]:
    """Each view layer's passes of a multilayer EXR: {layer: {pass: pixels}}."""
    out: dict[str, dict[str, list]] = {}
    inp = oiio.ImageInput.open(str(path))
    try:
        index = 0
        while inp.seek_subimage(index, 0):
            spec = inp.spec()
            pixels = np.asarray(inp.read_image(index, 0, 0, spec.nchannels, oiio.FLOAT)).reshape(
                spec.height, spec.width, spec.nchannels)
            for i, channel in enumerate(spec.channelnames):
                layer, name, c = channel.rsplit(".", 2)
                out.setdefault(layer, {}).setdefault(name, []).append((c, pixels[..., i]))
            index += 1
    finally:
        inp.close()
    return {layer: {name: np.stack([p for _, p in sorted(ch, key=lambda cp: "RGBA".index(cp[0]))], -1)
                    for name, ch in passes.items()} for layer, passes in out.items()}


def test_each_view_layer_renders_its_own_content(builder, ext_mod, tmp_path):
    """F12 with two view layers: each layer's Combined pass shows the ball
    its layer includes and not the one it excludes."""
    left, right = _collection(builder, "Left"), _collection(builder, "Right")
    _move(builder.empty("Left ball", "PRIMITIVE", location=(-1.5, 0, 0), primitive="SPHERE"), left, builder)
    _move(builder.empty("Right ball", "PRIMITIVE", location=(1.5, 0, 0), primitive="SPHERE"), right, builder)
    builder.camera((0, -8, 0), (math.radians(90), 0, 0), width=64, height=32)
    scene = builder.scene
    scene.render.engine = "SDF_RENDER"
    scene.render.film_transparent = True
    scene.sdf.samples = 1
    first = scene.view_layers[0]
    first.name = "Only left"
    _layers_of(first).children["Right"].exclude = True
    second = scene.view_layers.new("Only right")
    _layers_of(second).children["Left"].exclude = True
    ims = scene.render.image_settings
    if hasattr(ims, "media_type"):
        ims.media_type = "MULTI_LAYER_IMAGE"
    else:
        ims.file_format = "OPEN_EXR_MULTILAYER"
    ims.color_depth = "32"
    scene.render.filepath = str(tmp_path / "layers.exr")
    scene.render.use_single_layer = False
    try:
        with bpy.context.temp_override(scene=scene):
            bpy.ops.render.render(write_still=True, scene=scene.name)
        layers = _layers_by_view_layer(tmp_path / "layers.exr")
        assert sorted(layers) == ["Only left", "Only right"]
        for name, lit in (("Only left", slice(0, 32)), ("Only right", slice(32, 64))):
            alpha = layers[name]["Combined"][..., 3]
            dark = slice(32, 64) if lit.start == 0 else slice(0, 32)
            assert alpha[:, lit].sum() > 100, name  # its own ball covers part of its half
            assert alpha[:, dark].max() == 0.0, name  # the excluded one is nowhere
    finally:
        scene.view_layers.remove(second)
        _cleanup(builder)


def _assembly(builder, name="Asset"):
    """A collection holding a small SDF assembly (a box minus a ball),
    excluded from the view layer as asset collections usually are."""
    coll = _collection(builder, name)
    cut = builder.empty(f"{name} cut", "OPERATION", operation="DIFFERENCE")
    box = builder.empty(f"{name} 1 box", "PRIMITIVE", parent=cut, primitive="BOX", size=(0.6, 0.6, 0.6))
    ball = builder.empty(f"{name} 2 ball", "PRIMITIVE", parent=cut, location=(0.35, -0.35, 0.35), primitive="SPHERE",
                         radius=0.5)
    for o in (cut, box, ball):
        _move(o, coll, builder)
    _layers_of(builder.scene.view_layers[0]).children[name].exclude = True
    coll.instance_offset = (0.1, 0.0, 0.2)
    return coll, box, ball


def _instancer(builder, name, coll, location, rotation=(0, 0, 0), scale=(1, 1, 1), parent=None):
    obj = builder.empty(name, "NONE", location=location, rotation=rotation, scale=scale, parent=parent)
    obj.instance_type = "COLLECTION"
    obj.instance_collection = coll
    return obj


def _local(obj) -> np.ndarray:
    """An object's world matrix from its own location, rotation and scale
    and its parent's (parented without an inverse, as the builder does):
    independent of Blender's evaluation of objects in excluded collections."""
    from mathutils import Euler, Matrix, Vector

    m = np.array(Matrix.LocRotScale(Vector(obj.location), Euler(obj.rotation_euler), Vector(obj.scale)))
    return _local(obj.parent) @ m if obj.parent is not None else m


def _placed(builder, obj, instancer_matrix, coll):
    """The reference primitive of an assembly member seen through an instance."""
    p = scenes_ref.prim(obj)
    return ref.Prim(p.kind, p.params, instancer_matrix @ _offset(coll) @ _local(obj))


def test_collection_instances_draw_at_their_transforms(builder, ext_mod):
    """Two instances of an excluded collection (one rotated and scaled) and
    a nested instance (a collection that instances the first) draw the
    assembly at each placement: the bake against the oracle tracing the
    same primitives with the composed matrices."""
    coll, box, ball = _assembly(builder)
    a = _instancer(builder, "Instance A", coll, (-1.6, 0.0, 0.0))
    b = _instancer(builder, "Instance B", coll, (0.0, 0.3, 0.0), rotation=(0.3, 0.2, 0.9), scale=(1.3, 1.3, 1.3))
    outer = _collection(builder, "Outer")
    inner = _instancer(builder, "Inner instance", coll, (0.0, 0.0, 0.5), rotation=(0, 0, 0.5))
    _move(inner, outer, builder)
    _layers_of(builder.scene.view_layers[0]).children["Outer"].exclude = True
    nest = _instancer(builder, "Nested", outer, (1.7, 0.0, -0.3))
    builder.camera((0.5, -7.0, 3.0), scenes_ref.look_at((0.5, -7.0, 3.0), (0.0, 0.0, 0.0)), lens=40, width=200,
                   height=120)
    builder.scene.sdf.samples = 1
    builder.update()
    try:
        def member(instancer, m):
            return ref.Op("DIFFERENCE", [_placed(builder, box, m, coll), _placed(builder, ball, m, coll)])

        inner_m = _local(nest) @ _offset(outer) @ _local(inner)
        tree = ref.Op("UNION", [member(a, _local(a)), member(b, _local(b)), member(nest, inner_m)])
        result, problems = ext_mod("addon.blender.bake").render_scene(builder.scene)
        assert problems == []
        m = test_accuracy.compare(builder.scene, tree, 3.0, result)
        print({k: v for k, v in m.items() if not k.startswith("ref_")})
        # measured (llvmpipe): mismatch 0, depth p99 1.9e-5 of the scene size, normal p99 0.15 degrees
        assert m["compared"] > 3000 and m["mismatch"] <= 5e-4
        assert m["depth_p99"] <= 1e-4 and m["normal_p99"] <= 0.3
    finally:
        _cleanup(builder)


def _offset(coll):
    m = np.eye(4)
    m[:3, 3] = -np.array(coll.instance_offset)
    return m


def test_instances_share_one_copy_of_the_code(builder, ext_mod):
    """A thousand instances of an assembly generate the source of a few: one
    function for the assembly, the placements in the scene_data table; the
    uniform program's key does not change when an instance moves."""
    codegen = ext_mod("addon.core.codegen")
    rs = ext_mod("addon.blender.read_scene")
    coll, _, _ = _assembly(builder)
    insts = [_instancer(builder, f"I{i:04d}", coll, (i % 40 * 2.0, i // 40 * 2.0, 0.0)) for i in range(1000)]
    builder.update()
    tree = rs.read_tree(builder.scene, rs.depsgraph_for(builder.scene))
    try:
        assert len(tree.roots) == 1000 and len(tree.primitives()) == 2
        many = codegen.generate(tree, values="constant")
        few = codegen.generate(type(tree)(tree.roots[:4]), values="constant")
        assert many.fragment_source.count("float asm0(vec3 p)") == 1 and "asm1" not in many.fragment_source
        assert abs(len(many.fragment_source) - len(few.fragment_source)) < 200
        assert many.texture is not None and len(many.texture.rows) == 3 * 1000
        before = codegen.generate(tree, values="uniform")
        insts[7].location.z += 0.5
        builder.update()
        after = codegen.generate(rs.read_tree(builder.scene, rs.depsgraph_for(builder.scene)), values="uniform")
        assert after.key == before.key
        assert not np.array_equal(after.texture.values, before.texture.values)
    finally:
        _cleanup(builder)


def test_linked_duplicates_each_draw_their_subtree(builder, ext_mod):
    """Alt+D of an SDF operation and its operands: the duplicate draws the
    same subtree where it was moved."""
    rs = ext_mod("addon.blender.read_scene")
    op = builder.empty("Pair", "OPERATION", operation="UNION", blend=0.2)
    builder.empty("Pair a", "PRIMITIVE", parent=op, primitive="SPHERE", radius=0.5)
    builder.empty("Pair b", "PRIMITIVE", parent=op, location=(0.6, 0, 0), primitive="BOX", size=(0.3, 0.3, 0.3))
    layer = builder.scene.view_layers[0]
    window = bpy.context.window
    shown = window.scene
    window.scene = builder.scene  # the operator duplicates the window's selected objects
    try:
        for o in builder.scene.objects:
            o.select_set(o.name.startswith("Pair"), view_layer=layer)
        layer.objects.active = op
        assert bpy.ops.object.duplicate(linked=True) == {"FINISHED"}
    finally:
        window.scene = shown
    made = [o for o in builder.scene.objects if o.name.startswith("Pair") and o not in builder.objects]
    builder.objects += made
    assert len(made) == 3
    next(o for o in made if o.sdf.kind == "OPERATION").location.y += 3.0
    builder.update()
    tree = rs.read_tree(builder.scene, rs.depsgraph_for(builder.scene))
    roots = {r.name: r for r in tree.roots}
    assert sorted(roots) == ["Pair", "Pair.001"]
    for a, b in zip(roots["Pair"].children, roots["Pair.001"].children):
        np.testing.assert_allclose(b.matrix[:3, 3] - a.matrix[:3, 3], (0.0, 3.0, 0.0), atol=1e-6)
        assert b.shape == a.shape


def test_difference_operands_in_the_outliners_order(builder, ext_mod):
    """'base' before 'Cutter' (case ignored) and 'part2' before 'part10'
    (numbers by value): the bake cuts the cutter out of the base, as the
    Outliner lists them, against the oracle."""
    cut = builder.empty("Cut", "OPERATION", operation="DIFFERENCE")
    base = builder.empty("base", "PRIMITIVE", parent=cut, primitive="BOX", size=(0.8, 0.8, 0.8))
    cutter = builder.empty("Cutter", "PRIMITIVE", parent=cut, location=(0.5, -0.5, 0.5), primitive="SPHERE",
                           radius=0.7)
    seq = builder.empty("Seq", "OPERATION", location=(2.5, 0, 0), operation="DIFFERENCE")
    parts = [builder.empty(n, "PRIMITIVE", parent=seq, location=loc, primitive="SPHERE", radius=r)
             for n, loc, r in (("part10", (0.4, -0.6, 0.0), 0.4), ("part2", (0, 0, 0), 0.8))]
    builder.camera((1.2, -7.0, 3.0), scenes_ref.look_at((1.2, -7.0, 3.0), (1.2, 0.0, 0.0)), lens=40, width=160,
                   height=100)
    builder.scene.sdf.samples = 1
    builder.update()
    rs = ext_mod("addon.blender.read_scene")
    tree = rs.read_tree(builder.scene, rs.depsgraph_for(builder.scene))
    assert [c.name for c in tree.roots[0].children] == ["base", "Cutter"]
    assert [c.name for c in tree.roots[1].children] == ["part2", "part10"]
    reference = ref.Op("UNION", [ref.Op("DIFFERENCE", [scenes_ref.prim(base), scenes_ref.prim(cutter)]),
                                 ref.Op("DIFFERENCE", [scenes_ref.prim(parts[1]), scenes_ref.prim(parts[0])])])
    result, _ = ext_mod("addon.blender.bake").render_scene(builder.scene)
    m = test_accuracy.compare(builder.scene, reference, 3.0, result)
    # measured (llvmpipe): mismatch 0, depth p99 2e-5, normal p99 0.16 degrees
    assert m["compared"] > 2000 and m["mismatch"] <= 5e-4 and m["normal_p99"] <= 0.3


def test_moving_operands_keeps_an_explicit_order(builder, ext_mod):
    """Move Up / Down in the operation's panel reorders without renaming;
    operands added later come after the ordered ones; Reset Order returns
    to the Outliner's order."""
    rs = ext_mod("addon.blender.read_scene")
    cut = builder.empty("Cut", "OPERATION", operation="DIFFERENCE")
    for n in ("a", "B", "c"):
        builder.empty(n, "PRIMITIVE", parent=cut, primitive="SPHERE")

    def order():
        return [o.name for o in rs.operands(cut, cut.children_recursive)]

    assert order() == ["a", "B", "c"]
    with bpy.context.temp_override(scene=builder.scene):
        assert bpy.ops.sdf.move_operand(name="c", direction="UP") == {"FINISHED"}
        assert order() == ["a", "c", "B"]
        bpy.ops.sdf.move_operand(name="c", direction="UP")
        bpy.ops.sdf.move_operand(name="c", direction="UP")  # already first: stays
    assert order() == ["c", "a", "B"]
    builder.empty("0 new", "PRIMITIVE", parent=cut, primitive="SPHERE")
    assert order() == ["c", "a", "B", "0 new"]
    tree = rs.read_tree(builder.scene, rs.depsgraph_for(builder.scene))
    assert [c.name for c in tree.roots[0].children] == ["c", "a", "B", "0 new"]
    with bpy.context.temp_override(scene=builder.scene, object=cut):
        assert bpy.ops.sdf.reset_order() == {"FINISHED"}
    assert order() == ["0 new", "a", "B", "c"]
    assert "UNDO" in bpy.types.SDF_OT_move_operand.bl_options


def test_switching_an_operation_to_meta_gives_a_usable_blend(builder, ext_mod):
    op = builder.empty("Op", "OPERATION", operation="UNION")
    assert op.sdf.blend == 0.0
    op.sdf.operation = "META"
    assert op.sdf.blend == ext_mod("addon.blender.props").NEW_META_RADIUS > 0.0
    op.sdf.blend = 0.2
    op.sdf.operation = "UNION"
    op.sdf.operation = "META"
    assert math.isclose(op.sdf.blend, 0.2, rel_tol=1e-6)  # a blend already set is kept


def test_the_bake_command_renders_the_camera_and_view_layer_it_is_given(builder, ext_mod, tmp_path, capsys):
    """``sdf bake --camera NAME --view-layer NAME``: the view layer's own
    content through the named camera; names that are not there exit 2 with
    one line naming what there is, and write nothing. ``--exr-depth`` and
    ``--exr-codec`` reach the file."""
    left, right = _collection(builder, "Left"), _collection(builder, "Right")
    _move(builder.empty("Left ball", "PRIMITIVE", location=(-1.5, 0, 0), primitive="SPHERE"), left, builder)
    _move(builder.empty("Right ball", "PRIMITIVE", location=(1.5, 0, 0), primitive="SPHERE"), right, builder)
    front = builder.camera((0, -8, 0), (math.radians(90), 0, 0), width=64, height=32)
    side = builder.camera((-8, 0, 0), (math.radians(90), 0, math.radians(-90)), width=64, height=32)
    side.name = "Side"
    scene = builder.scene
    scene.camera = front
    scene.sdf.samples = 1
    scene.render.film_transparent = True
    first = scene.view_layers[0]
    first.name = "Only left"
    _layers_of(first).children["Right"].exclude = True
    second = scene.view_layers.new("Only right")
    _layers_of(second).children["Left"].exclude = True
    cli = ext_mod("addon.blender.cli")

    def bake(name, *extra):
        path = str(tmp_path / f"{name}.exr")
        assert cli.main(["bake", "--out", path, "--scene", scene.name, *extra]) == 0
        inp = oiio.ImageInput.open(path)
        px = np.asarray(inp.read_image(0, 0, 0, inp.spec().nchannels, oiio.FLOAT))
        names = list(inp.spec().channelnames)
        inp.close()
        return px[..., names.index("A")]
    try:
        alpha = bake("right", "--view-layer", "Only right")
        # through the front camera the right ball is in the right half, alone
        assert alpha[:, 32:].sum() > 100 and alpha[:, :32].max() == 0.0
        alpha = bake("right side", "--view-layer", "Only right", "--camera", "Side")
        # seen from -X the right ball stands in the middle, the left one (excluded) would hide it
        assert alpha[:, 24:40].sum() > 100 and alpha[:, 48:].max() == 0.0 and alpha[:, :16].max() == 0.0
        # the EXR options reach the file
        bake("half", "--exr-depth", "half", "--exr-codec", "piz")
        inp = oiio.ImageInput.open(str(tmp_path / "half.exr"))
        spec = inp.spec()
        inp.close()
        assert spec.get_string_attribute("compression") == "piz" and str(spec.channelformats[0]) == "half"
        for args, message in ((["--view-layer", "Nope"], "has no view layer 'Nope' (it has 'Only left', 'Only right')"),
                              (["--camera", "Left ball"], "has no camera object 'Left ball' (its cameras: ")):
            before = sorted(os.listdir(tmp_path))
            assert cli.main(["bake", "--out", str(tmp_path / "bad.exr"), "--scene", scene.name, *args]) == 2
            err = [l for l in capsys.readouterr().err.splitlines() if l.startswith("sdf bake")]
            assert len(err) == 1 and message in err[0], err
            assert sorted(os.listdir(tmp_path)) == before
    finally:
        scene.view_layers.remove(second)
        _cleanup(builder)
