# SPDX-License-Identifier: GPL-3.0-or-later
"""SDF node trees: the tree type, its socket, its nodes and their Add menu.

An object with ``obj.sdf.kind = 'NODES'`` draws ``obj.sdf.node_tree``
placed at its transform (blender/read_nodes.py reads a tree into the same
IR the objects give). Values live on the nodes as properties, so they
animate with keyframes and drivers like any other property.
"""
from __future__ import annotations

import bpy
from bpy.props import EnumProperty, FloatProperty, FloatVectorProperty, PointerProperty
import nodeitems_utils
from nodeitems_utils import NodeCategory, NodeItem

from ..core.ir import DEFAULT_ALBEDO, DEFAULT_ROUGHNESS, DEFAULT_SPECULAR
from .props import NEW_META_RADIUS, OPERATION_ITEMS, PRIMITIVE_ITEMS

TREE = "SDFNodeTree"
# a node's surface (Node.color is Blender's own: the node's background)
SURFACE_NAMES = ("surface_color", "specular", "roughness")
SOCKET = "SDFSocketShape"

# problems of the last read, by (tree name, node name): drawn on the node
_problems: dict[tuple[str, str], list[str]] = {}


def set_problems(tree_name: str, problems: dict[str, list[str]]) -> None:
    """Replace what a tree's nodes show as problems (read_nodes calls it)."""
    for key in [k for k in _problems if k[0] == tree_name]:
        del _problems[key]
    for node_name, messages in problems.items():
        _problems[(tree_name, node_name)] = messages


def node_problems(tree_name: str, node_name: str) -> list[str]:
    return _problems.get((tree_name, node_name), [])


def _redraw(self, context) -> None:
    from .overlay import tag_redraw

    tag_redraw()


class SDFNodeTree(bpy.types.NodeTree):
    """A signed distance field built from nodes"""

    bl_idname = TREE
    bl_label = "SDF Node Editor"
    bl_icon = "MESH_UVSPHERE"

    def update(self) -> None:
        _redraw(self, bpy.context)


class SDFSocketShape(bpy.types.NodeSocket):
    """A distance field"""

    bl_idname = SOCKET
    bl_label = "Shape"

    def draw(self, context, layout, node, text) -> None:
        layout.label(text=text)

    @classmethod
    def draw_color_simple(cls):
        return (0.39, 0.78, 0.86, 1.0)


class _SDFNode:
    """Shared by every SDF node: only SDF trees offer them, and each draws
    the problems of the last read under its values."""

    @classmethod
    def poll(cls, tree) -> bool:
        return tree.bl_idname == TREE

    def draw_problems(self, layout) -> None:
        tree = self.id_data
        for message in node_problems(tree.name, self.name):
            layout.label(text=message, icon="ERROR")

    def draw_buttons(self, context, layout) -> None:
        for name in self.value_names:
            layout.prop(self, name)
        self.draw_problems(layout)

    def draw_buttons_ext(self, context, layout) -> None:
        """The sidebar: the values, then the surface where the node has one."""
        for name in self.value_names:
            layout.prop(self, name)
        for name in SURFACE_NAMES:
            if hasattr(self, name):
                layout.prop(self, name)
        self.draw_problems(layout)

    value_names: tuple[str, ...] = ()


def _surface_props(cls_dict: dict) -> None:
    cls_dict["__annotations__"].update(
        surface_color=FloatVectorProperty(
            name="Color", update=_redraw, size=3, subtype="COLOR", default=DEFAULT_ALBEDO, min=0.0, max=1.0,
            description="Surface color (albedo); until you set it, the node takes the color of the node it "
                        "feeds, or the clay default"),
        specular=FloatProperty(
            name="Specular", update=_redraw, default=DEFAULT_SPECULAR, min=0.0, max=1.0, subtype="FACTOR",
            description="Strength of the glossy reflection, as the Principled BSDF's IOR Level; until you set "
                        "it, the node takes the value of the node it feeds"),
        roughness=FloatProperty(
            name="Roughness", update=_redraw, default=DEFAULT_ROUGHNESS, min=0.0, max=1.0, subtype="FACTOR",
            description="How blurred the glossy reflection is; until you set it, the node takes the value of "
                        "the node it feeds"),
    )


_SHAPE_VALUES = {
    "SPHERE": ("radius",),
    "BOX": ("size", "rounding"),
    "TORUS": ("radius", "minor_radius"),
    "CYLINDER": ("radius", "height"),
    "CAPSULE": ("radius", "height"),
    "PLANE": (),
}


def _primitive_class(shape: str, label: str, tip: str) -> type:
    annotations = dict(
        radius=FloatProperty(name="Major Radius" if shape == "TORUS" else "Radius", update=_redraw, default=1.0,
                             min=0.0, soft_max=10.0, subtype="DISTANCE",
                             description="Radius of the ring" if shape == "TORUS" else f"Radius of the {label.lower()}"),
        size=FloatVectorProperty(name="Half Size", update=_redraw, size=3, default=(1.0, 1.0, 1.0), min=0.0,
                                 soft_max=10.0, subtype="XYZ_LENGTH",
                                 description="Half extents of the box along X, Y and Z"),
        rounding=FloatProperty(name="Rounding", update=_redraw, default=0.0, min=0.0, soft_max=1.0,
                               subtype="DISTANCE", description="Radius of the box's rounded edges"),
        minor_radius=FloatProperty(name="Minor Radius", update=_redraw, default=0.25, min=0.0, soft_max=5.0,
                                   subtype="DISTANCE", description="Radius of the torus tube"),
        height=FloatProperty(name="Height", update=_redraw, default=2.0, min=0.0, soft_max=20.0, subtype="DISTANCE",
                             description="Full height along Z (for a capsule, tip to tip including the caps)"),
    )
    d = {"__annotations__": annotations, "bl_idname": f"SDFNode{label}", "bl_label": label, "__doc__": tip,
         "shape": shape, "value_names": _SHAPE_VALUES[shape]}

    def init(self, context) -> None:
        self.outputs.new(SOCKET, "Shape")

    d["init"] = init
    _surface_props(d)
    return type(f"SDFNode{label}", (_SDFNode, bpy.types.Node), d)


PRIMITIVE_NODES = tuple(_primitive_class(shape, label, tip) for shape, label, tip in PRIMITIVE_ITEMS)


def _operation_class(op: str, label: str, tip: str) -> type:
    d = {"__annotations__": {
        "blend": FloatProperty(
            name="Radius" if op == "META" else "Blend", update=_redraw,
            default=NEW_META_RADIUS if op == "META" else 0.0, min=0.0, soft_max=2.0, subtype="DISTANCE",
            description="How far each operand's field reaches" if op == "META" else
            "Width of the smooth fillet where the operands meet; 0 gives a sharp crease"),
    }, "bl_idname": f"SDFNode{label}", "bl_label": label, "__doc__": tip + " (operands top to bottom, as linked)",
        "op": op, "value_names": ("blend",)}

    def init(self, context) -> None:
        self.inputs.new(SOCKET, "Shapes", use_multi_input=True)
        self.outputs.new(SOCKET, "Shape")

    d["init"] = init
    _surface_props(d)
    return type(f"SDFNode{label}", (_SDFNode, bpy.types.Node), d)


OPERATION_NODES = tuple(_operation_class(op, label, tip) for op, label, tip in OPERATION_ITEMS)


class SDFNodeTransform(_SDFNode, bpy.types.Node):
    """Move, rotate and scale the shape fed into it"""

    bl_idname = "SDFNodeTransform"
    bl_label = "Transform"
    value_names = ("translation", "rotation", "scale")

    translation: FloatVectorProperty(name="Translation", update=_redraw, size=3, subtype="TRANSLATION",
                                     description="How far the shape moves")
    rotation: FloatVectorProperty(name="Rotation", update=_redraw, size=3, subtype="EULER",
                                  description="The shape's rotation (XYZ Euler), about the origin")
    scale: FloatVectorProperty(name="Scale", update=_redraw, size=3, default=(1.0, 1.0, 1.0), subtype="XYZ",
                               description="The shape's scale, about the origin; unequal scales keep a safe "
                                           "distance bound (divided by the smallest scale)")

    def init(self, context) -> None:
        self.inputs.new(SOCKET, "Shape")
        self.outputs.new(SOCKET, "Shape")


class SDFNodeObjectInfo(_SDFNode, bpy.types.Node):
    """Place the shape fed into it where a Blender object is, so that moving or animating the object drives it"""

    bl_idname = "SDFNodeObjectInfo"
    bl_label = "Object Info"
    value_names = ("object",)

    object: PointerProperty(name="Object", type=bpy.types.Object, update=_redraw,
                            description="The object whose transform places the shape (relative to the object "
                                        "that draws the tree)")

    def init(self, context) -> None:
        self.inputs.new(SOCKET, "Shape")
        self.outputs.new(SOCKET, "Shape")


def _other_sdf_tree(self, tree) -> bool:
    return tree.bl_idname == TREE and tree != self.id_data


class SDFNodeGroup(_SDFNode, bpy.types.Node):
    """Another SDF node tree, used as one part: however often it is used, its code is made once"""

    bl_idname = "SDFNodeGroup"
    bl_label = "Group"
    value_names = ("node_tree",)

    node_tree: PointerProperty(name="Node Tree", type=bpy.types.NodeTree, poll=_other_sdf_tree, update=_redraw,
                               description="The SDF node tree this node draws, in this tree's coordinates")

    def draw_label(self) -> str:
        return self.node_tree.name if self.node_tree is not None else "Group"

    def init(self, context) -> None:
        self.outputs.new(SOCKET, "Shape")


class SDFNodeOutput(_SDFNode, bpy.types.Node):
    """What the tree draws"""

    bl_idname = "SDFNodeOutput"
    bl_label = "SDF Output"

    def init(self, context) -> None:
        self.inputs.new(SOCKET, "Shape")


class _Category(NodeCategory):
    @classmethod
    def poll(cls, context) -> bool:
        return getattr(context.space_data, "tree_type", "") == TREE


_CATEGORIES = [
    _Category("SDF_PRIMITIVES", "Primitives", items=[NodeItem(c.bl_idname) for c in PRIMITIVE_NODES]),
    _Category("SDF_OPERATIONS", "Operations", items=[NodeItem(c.bl_idname) for c in OPERATION_NODES]),
    _Category("SDF_PLACEMENT", "Placement", items=[NodeItem("SDFNodeTransform"), NodeItem("SDFNodeObjectInfo")]),
    _Category("SDF_GROUP", "Group", items=[NodeItem("SDFNodeGroup")]),
    _Category("SDF_OUTPUT", "Output", items=[NodeItem("SDFNodeOutput")]),
]

_classes = (SDFNodeTree, SDFSocketShape, *PRIMITIVE_NODES, *OPERATION_NODES, SDFNodeTransform, SDFNodeObjectInfo,
            SDFNodeGroup, SDFNodeOutput)


def register() -> None:
    for c in _classes:
        bpy.utils.register_class(c)
    nodeitems_utils.register_node_categories("SDF_NODES", _CATEGORIES)


def unregister() -> None:
    nodeitems_utils.unregister_node_categories("SDF_NODES")
    for c in reversed(_classes):
        bpy.utils.unregister_class(c)
