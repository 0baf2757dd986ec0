# SPDX-License-Identifier: GPL-3.0-or-later
"""Converting an object tree (an SDF root and its SDF descendants) into a
node tree that draws the same field, so files made with objects move over.

Each primitive becomes its node behind a Transform holding its placement
relative to the root; each operation its node, with the operands linked in
the object tree's operand order; set surfaces are copied. The objects are
kept, moved into a collection excluded from the view layer, so nothing is
lost and the conversion can be compared or undone by hand.
"""
from __future__ import annotations

from typing import Optional

import bpy
from mathutils import Matrix

from .read_scene import is_instancer, node_parent, operands

_LABEL = {"SPHERE": "Sphere", "BOX": "Box", "TORUS": "Torus", "CYLINDER": "Cylinder", "CAPSULE": "Capsule",
          "PLANE": "Plane"}
_OP_LABEL = {"UNION": "Union", "INTERSECTION": "Intersection", "DIFFERENCE": "Difference", "META": "Meta"}


class ConvertError(Exception):
    """Why an object tree cannot become nodes (names the object)."""


def _subtree(root, candidates) -> list:
    out, todo = [], [root]
    while todo:
        o = todo.pop()
        out.append(o)
        todo += operands(o, candidates)
    return out


def _check(objects) -> None:
    for o in objects:
        if is_instancer(o):
            raise ConvertError(f"{o.name}: collection instances cannot be converted to nodes yet")
        if o.sdf.kind not in ("PRIMITIVE", "OPERATION"):
            raise ConvertError(f"{o.name}: a {o.sdf.kind.lower()} object has no node yet; only primitives and "
                               "operations convert")


def _placement(node, rel: Matrix, name: str) -> None:
    loc, rot, scale = rel.decompose()
    rebuilt = Matrix.LocRotScale(loc, rot, scale)
    err = max(abs(rebuilt[i][j] - rel[i][j]) for i in range(4) for j in range(4))
    if err > 1e-5 * max(1.0, max(abs(rel[i][j]) for i in range(3) for j in range(4))):
        raise ConvertError(f"{name}: its placement is sheared (a rotated child of a non-uniformly scaled "
                           "parent), which a Transform node cannot hold")
    node.translation, node.rotation, node.scale = tuple(loc), tuple(rot.to_euler("XYZ")), tuple(scale)


def _surface(node, obj) -> None:
    for src, dst in (("color", "surface_color"), ("specular", "specular"), ("roughness", "roughness")):
        if obj.sdf.is_property_set(src):
            setattr(node, dst, getattr(obj.sdf, src))


def convert(root, scene) -> tuple[bpy.types.NodeTree, bpy.types.Object]:
    """A node tree of ``root``'s subtree and a new object drawing it at the
    root's placement; the subtree's objects move to an excluded collection.
    Raises ConvertError, changing nothing, where the subtree cannot convert."""
    if root.sdf.kind == "NODES":
        raise ConvertError(f"{root.name}: already draws a node tree")
    candidates = list(scene.objects)
    objects = _subtree(root, candidates)
    _check(objects)
    root_inv = root.matrix_world.inverted_safe()
    tree = bpy.data.node_groups.new(f"{root.name} nodes", "SDFNodeTree")
    out = tree.nodes.new("SDFNodeOutput")
    out.location = (300.0, 0.0)
    rows = [0]

    def build(o, depth: int):
        """The node whose output draws ``o`` and its SDF children."""
        kids = [build(c, depth + 1) for c in operands(o, candidates)]
        x = -250.0 * (depth + 1)
        if o.sdf.kind == "PRIMITIVE":
            prim = tree.nodes.new(f"SDFNode{_LABEL[o.sdf.primitive]}")
            prim.name = prim.label = o.name
            for k in ("radius", "size", "rounding", "minor_radius", "height"):
                setattr(prim, k, getattr(o.sdf, k))
            _surface(prim, o)
            xf = tree.nodes.new("SDFNodeTransform")
            _placement(xf, root_inv @ o.matrix_world, o.name)
            tree.links.new(prim.outputs[0], xf.inputs[0])
            prim.location, xf.location = (x - 400.0, -180.0 * rows[0]), (x - 200.0, -180.0 * rows[0])
            rows[0] += 1
            if not kids:
                return xf
            # SDF children of a primitive are unioned with it, inheriting its surface
            union = tree.nodes.new("SDFNodeUnion")
            _surface(union, o)
            union.location = (x, -180.0 * rows[0])
            _link(tree, [xf, *kids], union.inputs[0])
            return union
        op = tree.nodes.new(f"SDFNode{_OP_LABEL[o.sdf.operation]}")
        op.name = op.label = o.name
        op.blend = o.sdf.blend
        _surface(op, o)
        op.location = (x, -180.0 * rows[0])
        _link(tree, kids, op.inputs[0])
        return op

    try:
        top = build(root, 0)
    except ConvertError:
        bpy.data.node_groups.remove(tree)
        raise
    tree.links.new(top.outputs[0], out.inputs[0])
    drawer = bpy.data.objects.new(f"{root.name} nodes", None)
    drawer.empty_display_type = "SPHERE"
    for coll in root.users_collection:
        coll.objects.link(drawer)
    # where the root was, under the same parent (an SDF parent takes the
    # drawer as its operand, at the root's place in its order)
    drawer.parent = root.parent
    drawer.matrix_parent_inverse = root.matrix_parent_inverse.copy()
    drawer.matrix_basis = root.matrix_basis.copy()
    drawer.sdf.kind, drawer.sdf.node_tree, drawer.sdf.order = "NODES", tree, root.sdf.order
    kept = bpy.data.collections.new(f"{root.name} (objects before nodes)")
    scene.collection.children.link(kept)
    for o in objects:
        for coll in list(o.users_collection):
            coll.objects.unlink(o)
        kept.objects.link(o)
    _exclude(bpy.context.view_layer if bpy.context.scene == scene else scene.view_layers[0], kept)
    for layer in scene.view_layers:
        _exclude(layer, kept)
    return tree, drawer


def _exclude(layer, coll) -> None:
    if layer.layer_collection is None:  # Blender 5.3 builds a new scene's layer tree on its first update
        with bpy.context.temp_override(scene=layer.id_data, view_layer=layer):
            layer.update()
    found = _layer_collection(layer.layer_collection, coll)
    if found is not None:
        found.exclude = True


def _layer_collection(lc, coll) -> Optional[bpy.types.LayerCollection]:
    if lc.collection == coll:
        return lc
    for child in lc.children:
        found = _layer_collection(child, coll)
        if found is not None:
            return found
    return None


def _link(tree, sources, socket) -> None:
    """Link ``sources`` into a multi-input socket so that its links, top
    to bottom, are in this order."""
    for node in sources:
        tree.links.new(node.outputs[0], socket)
    if [link.from_node for link in socket.links] != list(sources):
        for link in list(socket.links):
            tree.links.remove(link)
        for node in reversed(sources):
            tree.links.new(node.outputs[0], socket)
