# SPDX-License-Identifier: GPL-3.0-or-later
"""Gizmos in the 3D view: drag the active SDF object's or node's values, as
Blender's own light gizmos drag a lamp's size.

Each gizmo is an arrow (along its matrix's Z axis) whose length is the
value it edits:
- an operation's Blend, in world units, at the seam of its first two
  operands (midway between their origins), along the object's X axis;
- a sphere's, torus', cylinder's or capsule's Radius from the center along
  local X (it ends on a sphere's surface), a torus' Minor Radius from the
  ring outwards, a box's half size along each local axis and its Rounding
  down from the top face (all in local units: the arrows scale with the
  object);
- an Array modifier's Offset along its direction, and its Count as an
  arrow of length Count x |Offset| (dragging it sets the whole copies
  reached).
On a node-tree object, the active node of its tree gets the arrows of its
kind, placed by the Transform nodes between it and the output. Dragging
edits the property itself: undoable, keyframable and snapping with Ctrl as
any arrow gizmo does.
"""
from __future__ import annotations

import math
from typing import Callable, NamedTuple, Optional

import bpy
from mathutils import Euler, Matrix, Vector

RADIUS_SHAPES = ("SPHERE", "TORUS", "CYLINDER", "CAPSULE")
_ALONG = {"X": Matrix.Rotation(math.pi / 2, 4, "Y"), "Y": Matrix.Rotation(-math.pi / 2, 4, "X"),
          "Z": Matrix.Identity(4), "-Z": Matrix.Rotation(math.pi, 4, "X")}


class Target(NamedTuple):
    """One arrow: ``data.prop`` (``index`` of a vector, -1 for a number)
    or, with ``get``/``set``, a value derived from it."""

    data: object
    prop: str
    index: int
    matrix: Matrix
    get: Optional[Callable[[], float]] = None
    set: Optional[Callable[[float], None]] = None


def _shape_targets(data, shape: str, m: Matrix) -> list[Target]:
    out = []
    if shape in RADIUS_SHAPES:
        out.append(Target(data, "radius", -1, m @ _ALONG["X"]))
    if shape == "TORUS":
        out.append(Target(data, "minor_radius", -1, m @ Matrix.Translation((data.radius, 0.0, 0.0)) @ _ALONG["X"]))
    if shape == "BOX":
        for i, axis in enumerate("XYZ"):
            out.append(Target(data, "size", i, m @ _ALONG[axis]))
        out.append(Target(data, "rounding", -1, m @ Matrix.Translation((0.0, 0.0, data.size[2])) @ _ALONG["-Z"]))
    return out


def _component(data, prop: str, index: int) -> tuple[Callable[[], float], Callable[[float], None]]:
    """Get and set one component of the vector ``data.prop``."""
    def get() -> float:
        return getattr(data, prop)[index]

    def put(value: float) -> None:
        vec = list(getattr(data, prop))
        vec[index] = value
        setattr(data, prop, vec)

    return get, put


def _array_targets(data, offset_prop: str, count_prop: str, m: Matrix) -> list[Target]:
    offset = Vector(getattr(data, offset_prop))
    length = offset.length
    if length == 0.0:
        return []
    frame = m @ offset.to_track_quat("Z", "Y").to_matrix().to_4x4()

    def get_offset() -> float:
        return Vector(getattr(data, offset_prop)).length

    def set_offset(value: float) -> None:
        v = Vector(getattr(data, offset_prop))
        if v.length > 0.0:
            setattr(data, offset_prop, v * (max(value, 1e-4) / v.length))

    def get_count() -> float:
        return getattr(data, count_prop) * Vector(getattr(data, offset_prop)).length

    def set_count(value: float) -> None:
        step = Vector(getattr(data, offset_prop)).length
        if step > 0.0:
            setattr(data, count_prop, max(1, int(round(value / step))))

    return [Target(data, offset_prop, -1, frame, get_offset, set_offset),
            Target(data, count_prop, -1, frame, get_count, set_count)]


def _seam(obj) -> Optional[Vector]:
    from .read_scene import operands

    kids = operands(obj, obj.children)
    if len(kids) < 2:
        return None
    return (kids[0].matrix_world.translation + kids[1].matrix_world.translation) / 2.0


def gizmo_targets(obj) -> list[Target]:
    """The arrows of the active object ``obj`` (of its active node, for a
    node-tree object)."""
    if obj is None:
        return []
    s = obj.sdf
    world = obj.matrix_world
    if s.kind == "OPERATION":
        loc, rot, _ = world.decompose()
        seam = _seam(obj)
        return [Target(s, "blend", -1, Matrix.LocRotScale(seam if seam is not None else loc, rot, None) @ _ALONG["X"])]
    if s.kind == "PRIMITIVE":
        return _shape_targets(s, s.primitive, world.copy())
    if s.kind == "MODIFIER" and s.modifier == "ARRAY":
        return _array_targets(s, "modifier_offset", "modifier_count", world.copy())
    if s.kind == "NODES" and s.node_tree is not None:
        node = s.node_tree.nodes.active
        placed = node_matrix(node) if node is not None else None
        if placed is None:
            return []
        m = world @ placed
        shape = getattr(node, "shape", None)
        if shape is not None:
            return [t for t in _shape_targets(node, shape, m) if not _linked(node, t.prop)]
        if getattr(node, "op", None) is not None and not _linked(node, "blend"):
            loc, rot, _ = m.decompose()
            return [Target(node, "blend", -1, Matrix.LocRotScale(loc, rot, None) @ _ALONG["X"])]
        if node.bl_idname == "SDFNodeArray":
            return _array_targets(node, "offset", "count", m)
    return []


def _linked(node, prop: str) -> bool:
    from .nodes import value_socket

    socket = value_socket(node, prop)
    return socket is not None and socket.is_linked


def node_matrix(node) -> Optional[Matrix]:
    """Where a node's shape is placed in its tree: the Transform nodes on
    its first path of links to the output, outermost first (None where it
    reaches no output)."""
    chain = []
    seen = set()
    while node is not None and node.bl_idname != "SDFNodeOutput":
        if node.name in seen or not node.outputs or not node.outputs[0].links:
            return None
        seen.add(node.name)
        node = node.outputs[0].links[0].to_node
        if node.bl_idname == "SDFNodeTransform":
            chain.append(Matrix.LocRotScale(Vector(node.translation), Euler(node.rotation, "XYZ"),
                                            Vector(node.scale)))
    if node is None:
        return None
    m = Matrix.Identity(4)
    for t in reversed(chain):
        m = m @ t
    return m


class SDF_GGT_values(bpy.types.GizmoGroup):
    bl_idname = "SDF_GGT_values"
    bl_label = "SDF Values"
    bl_space_type = "VIEW_3D"
    bl_region_type = "WINDOW"
    bl_options = {"3D", "PERSISTENT"}

    @classmethod
    def poll(cls, context) -> bool:
        obj = context.object
        return context.mode == "OBJECT" and obj is not None and not obj.hide_viewport and bool(gizmo_targets(obj))

    def setup(self, context) -> None:
        self.arrows, self.bound = [], None
        self.refresh(context)

    def refresh(self, context) -> None:
        targets = gizmo_targets(context.object)
        bound = [(t.data.as_pointer(), t.prop, t.index, t.get is None) for t in targets]
        if bound != self.bound:  # new targets, new arrows: an arrow is bound to one value for its life
            for gz in self.arrows:
                self.gizmos.remove(gz)
            self.arrows, self.bound = [], bound
        while len(self.arrows) < len(targets):
            gz = self.gizmos.new("GIZMO_GT_arrow_3d")
            gz.draw_style = "BOX"
            gz.color, gz.alpha = (0.39, 0.78, 0.86), 0.6
            gz.color_highlight, gz.alpha_highlight = (0.6, 0.9, 1.0), 1.0
            self.arrows.append(gz)
        for i, gz in enumerate(self.arrows):
            gz.hide = i >= len(targets)
            if gz.hide:
                continue
            t = targets[i]
            if not gz.target_is_valid("offset"):  # each arrow is bound once
                if t.get is not None:
                    gz.target_set_handler("offset", get=t.get, set=t.set)
                elif t.index >= 0:
                    # a vector's component through handlers: Blender checks target_set_prop's index
                    # against the arrow's own one-number offset ("index 1 must be below 1")
                    get, put = _component(t.data, t.prop, t.index)
                    gz.target_set_handler("offset", get=get, set=put)
                else:
                    gz.target_set_prop("offset", t.data, t.prop)
            gz.matrix_basis = t.matrix


_classes = (SDF_GGT_values,)


def register() -> None:
    for c in _classes:
        bpy.utils.register_class(c)


def unregister() -> None:
    for c in reversed(_classes):
        bpy.utils.unregister_class(c)
