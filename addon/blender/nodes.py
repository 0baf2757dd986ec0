# SPDX-License-Identifier: GPL-3.0-or-later
"""SDF node trees: the tree type, its socket, its nodes and their Add menu.

An object with ``obj.sdf.kind = 'NODES'`` draws ``obj.sdf.node_tree``
placed at its transform (blender/read_nodes.py reads a tree into the same
IR the objects give). Values live on the nodes as properties, so they
animate with keyframes and drivers like any other property.
"""
from __future__ import annotations

import bpy
from bpy.props import EnumProperty, FloatProperty, FloatVectorProperty, IntProperty, PointerProperty, StringProperty
import nodeitems_utils
from nodeitems_utils import NodeCategory, NodeItem

from ..core.ir import DEFAULT_ALBEDO, DEFAULT_ROUGHNESS, DEFAULT_SPECULAR
from .props import ESTIMATOR_ITEMS, MODE_ITEMS, NEW_META_RADIUS, OPERATION_ITEMS, PRIMITIVE_ITEMS, _redraw

TREE = "SDFNodeTree"
# a node's surface (Node.color is Blender's own: the node's background)
SURFACE_NAMES = ("surface_color", "specular", "roughness")
SOCKET = "SDFSocketShape"
# A value a link can set: a Float input socket beside the node's property
# (its identifier the property's name), which a Group Input feeds
VALUE_SOCKET = "NodeSocketFloat"
# the values of this kind on any node: every scalar length or factor
LINKABLE = ("radius", "minor_radius", "height", "rounding", "blend", "amount", "scale", "power", "bailout",
            "lipschitz", "bound_radius")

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


def value_socket(node, name: str):
    """The input socket through which a link sets the value ``name``, or None."""
    for socket in node.inputs:
        if socket.identifier == name and socket.bl_idname.startswith(VALUE_SOCKET):
            return socket
    return None


def group_inputs(tree) -> list:
    """A tree's interface inputs (the Group Input node's sockets), in order."""
    return [item for item in tree.interface.items_tree
            if item.item_type == "SOCKET" and item.in_out == "INPUT"]


def sync_group_sockets(node) -> None:
    """Give a Group node one input per input of its tree's interface (by
    identifier, in the interface's order); a new one starts at the
    interface's default. Changes nothing where they already agree."""
    tree = node.node_tree
    wanted = [item for item in group_inputs(tree) if item.socket_type.startswith(VALUE_SOCKET)] \
        if tree is not None else []
    ids = [item.identifier for item in wanted]
    for socket in [s for s in node.inputs if s.identifier not in ids]:
        node.inputs.remove(socket)
    for i, item in enumerate(wanted):
        socket = next((s for s in node.inputs if s.identifier == item.identifier), None)
        if socket is None:
            socket = node.inputs.new(VALUE_SOCKET, item.name, identifier=item.identifier)
            socket.default_value = item.default_value
        elif socket.name != item.name:
            socket.name = item.name
        at = list(node.inputs).index(socket)
        if at != i:
            node.inputs.move(at, i)


def _sync_users(tree) -> None:
    for other in bpy.data.node_groups:
        if other.bl_idname != TREE:
            continue
        for node in other.nodes:
            if node.bl_idname == "SDFNodeGroup" and node.node_tree == tree:
                sync_group_sockets(node)


class SDFNodeTree(bpy.types.NodeTree):
    """A signed distance field built from nodes"""

    bl_idname = TREE
    bl_label = "SDF Node Editor"
    bl_icon = "MESH_UVSPHERE"

    @classmethod
    def valid_socket_type(cls, idname: str) -> bool:
        """Group inputs are numbers (a shape enters a group through its nodes)."""
        return idname.startswith(VALUE_SOCKET)

    def update(self) -> None:
        _sync_users(self)  # the interface may have changed: the Group nodes using this tree follow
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

    def draw_value(self, layout, name: str) -> None:
        """A value's field, or where a link sets it, what feeds it."""
        socket = value_socket(self, name)
        if socket is not None and socket.is_linked:
            source = socket.links[0].from_socket if socket.links else None
            layout.label(text=f"{socket.name}: {source.name if source is not None else 'linked'}", icon="LINKED")
        elif getattr(self.bl_rna.properties[name], "is_array", False):
            layout.column(align=True).prop(self, name)  # a vector reads down, label above, as Blender's own nodes
        else:
            layout.prop(self, name)

    def init_values(self) -> None:
        """The input sockets through which links set this node's values."""
        for name in self.value_names:
            if name in LINKABLE:
                socket = self.inputs.new(VALUE_SOCKET, self.bl_rna.properties[name].name, identifier=name)
                socket.hide_value = True  # the node's own field shows the value

    def draw_buttons(self, context, layout) -> None:
        for name in self.value_names:
            self.draw_value(layout, name)
        self.draw_problems(layout)

    def draw_buttons_ext(self, context, layout) -> None:
        """The sidebar: the values, then the surface where the node has one."""
        for name in self.value_names:
            self.draw_value(layout, name)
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
        self.init_values()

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
        self.init_values()

    d["init"] = init
    _surface_props(d)
    return type(f"SDFNode{label}", (_SDFNode, bpy.types.Node), d)


OPERATION_NODES = tuple(_operation_class(op, label, tip) for op, label, tip in OPERATION_ITEMS)


def _leaf_class(idname: str, label: str, tip: str, annotations: dict, values: tuple) -> type:
    d = {"__annotations__": dict(annotations), "bl_idname": idname, "bl_label": label, "__doc__": tip,
         "value_names": values}

    def init(self, context) -> None:
        self.outputs.new(SOCKET, "Shape")
        self.init_values()

    d["init"] = init
    _surface_props(d)
    return type(idname, (_SDFNode, bpy.types.Node), d)


SDFNodeAlgebraic = _leaf_class(
    "SDFNodeAlgebraic", "Algebraic Surface", "The zero set of a polynomial in x, y, z, inside a bound sphere", dict(
        polynomial=StringProperty(name="Polynomial", update=_redraw, default="x^2 + y^2 + z^2 - 1",
                                  description="Polynomial in x, y, z: numbers, + - * ^ (whole powers), parentheses, "
                                              "and names of the node tree's custom properties"),
        bound_radius=FloatProperty(name="Bound Radius", update=_redraw, default=2.0, min=1e-4, soft_max=100.0,
                                   subtype="DISTANCE", description="The surface is drawn inside this sphere"),
        mode=EnumProperty(name="Mode", update=_redraw, items=MODE_ITEMS, default="SURFACE",
                          description="Two-sided surface, or a solid usable in CSG operations"),
        estimator=EnumProperty(name="Estimator", update=_redraw, items=ESTIMATOR_ITEMS, default="EXACT",
                               description="How the tracer finds the surface along each ray"),
        taylor_lambda=FloatProperty(name="Relaxation", update=_redraw, default=0.5, min=0.01, max=1.0,
                                    description="Relaxation of the Taylor fixed-point iteration"),
        taylor_r0=FloatProperty(name="Start Radius", update=_redraw, default=0.0, min=0.0, soft_max=10.0,
                                subtype="DISTANCE", description="Start radius of the Taylor iteration; 0 starts "
                                                                "from the linear estimate"),
        taylor_iterations=IntProperty(name="Iterations", update=_redraw, default=4, min=1, soft_max=32,
                                      description="Fixed-point iterations per step (Taylor and Lipschitz)"),
    ), ("polynomial", "bound_radius", "mode", "estimator", "taylor_lambda", "taylor_r0", "taylor_iterations"))

SDFNodeMandelbulb = _leaf_class(
    "SDFNodeMandelbulb", "Mandelbulb", "The power-n Mandelbulb fractal", dict(
        power=FloatProperty(name="Power", update=_redraw, default=8.0, min=2.0, soft_max=16.0,
                            description="The exponent n of z -> z^n + c; 8 gives the classic bulb"),
        iterations=IntProperty(name="Iterations", update=_redraw, default=12, min=1, max=256, soft_max=32,
                               description="Iterations per distance evaluation: more show finer detail"),
        bailout=FloatProperty(name="Bailout", update=_redraw, default=2.0, min=1.0, soft_max=8.0,
                              description="An orbit past this radius has escaped"),
    ), ("power", "iterations", "bailout"))

SDFNodeCustom = _leaf_class(
    "SDFNodeCustom", "Custom GLSL", "Your own distance function: a Text that defines float sdf(vec3 p)", dict(
        text=PointerProperty(name="Text", type=bpy.types.Text, update=_redraw,
                             description="The Text holding your GLSL; it must define float sdf(vec3 p)"),
        lipschitz=FloatProperty(name="Lipschitz", update=_redraw, default=1.0, min=1e-3, soft_max=100.0,
                                description="A bound you assert on the gradient of sdf(); its value is divided "
                                            "by it"),
    ), ("text", "lipschitz"))

LEAF_NODES = (SDFNodeAlgebraic, SDFNodeMandelbulb, SDFNodeCustom)


def _modifier_class(idname: str, label: str, kind: str, tip: str, annotations: dict, values: tuple) -> type:
    d = {"__annotations__": dict(annotations), "bl_idname": idname, "bl_label": label, "__doc__": tip,
         "value_names": values, "modifier": kind}

    def init(self, context) -> None:
        self.inputs.new(SOCKET, "Shapes", use_multi_input=True)
        self.outputs.new(SOCKET, "Shape")
        self.init_values()

    d["init"] = init
    return type(idname, (_SDFNode, bpy.types.Node), d)


AXIS_ITEMS = (("X", "X", "The local X axis"), ("Y", "Y", "The local Y axis"), ("Z", "Z", "The local Z axis"))


MODIFIER_NODES = (
    _modifier_class("SDFNodeRound", "Round", "ROUND", "Grow the shapes by a radius, rounding their edges", dict(
        amount=FloatProperty(name="Radius", update=_redraw, default=0.1, min=0.0, soft_max=1.0, subtype="DISTANCE",
                             description="How far the surface grows; convex edges become this round")),
        ("amount",)),
    _modifier_class("SDFNodeShell", "Shell", "SHELL", "A hollow wall around the shapes' surface", dict(
        amount=FloatProperty(name="Thickness", update=_redraw, default=0.05, min=0.0, soft_max=1.0,
                             subtype="DISTANCE", description="Thickness of the wall, centered on the surface")),
        ("amount",)),
    _modifier_class("SDFNodeMirror", "Mirror", "MIRROR", "Mirror the shapes' positive side onto the negative "
                    "side of each chosen axis", dict(
                        axes=bpy.props.BoolVectorProperty(name="Axes", update=_redraw, size=3,
                                                          default=(True, False, False), subtype="XYZ",
                                                          description="The axes mirrored across")),
                    ("axes",)),
    _modifier_class("SDFNodeElongate", "Elongate", "ELONGATE", "Stretch the shapes from their origin", dict(
        size=FloatVectorProperty(name="Length", update=_redraw, size=3, default=(0.5, 0.0, 0.0), min=0.0,
                                 soft_max=5.0, subtype="XYZ_LENGTH",
                                 description="How far each half is pushed out along each axis")),
        ("size",)),
    _modifier_class("SDFNodeArray", "Array", "ARRAY", "Copies of the shapes along an offset", dict(
        count=IntProperty(name="Count", update=_redraw, default=3, min=1, max=10000, soft_max=100,
                          description="How many copies, the first where the shapes are"),
        offset=FloatVectorProperty(name="Offset", update=_redraw, size=3, default=(2.0, 0.0, 0.0),
                                   subtype="TRANSLATION", description="From one copy to the next")),
        ("count", "offset")),
    _modifier_class("SDFNodeDisplace", "Displace", "DISPLACE", "Roughen the shapes' surface with noise", dict(
        amount=FloatProperty(name="Amplitude", update=_redraw, default=0.05, min=0.0, soft_max=0.5,
                             subtype="DISTANCE", description="How far the noise moves the surface, at most twice this"),
        scale=FloatProperty(name="Scale", update=_redraw, default=4.0, min=0.0, soft_max=50.0,
                            description="Frequency of the noise's first octave, in waves per unit"),
        count=IntProperty(name="Octaves", update=_redraw, default=3, min=1, max=16,
                          description="Octaves of the noise, each twice the frequency and half the amplitude of "
                                      "the last; each adds detail and makes tracing slower")),
        ("amount", "scale", "count")),
    _modifier_class("SDFNodeTwist", "Twist", "TWIST", "Twist the shapes about an axis", dict(
        amount=FloatProperty(name="Rate", update=_redraw, default=1.0, soft_min=-10.0, soft_max=10.0,
                             description="How far space turns about the axis per unit along it, in radians; the "
                                         "field is divided by a factor that grows with it and the shapes' extent"),
        axis=EnumProperty(name="Axis", update=_redraw, items=AXIS_ITEMS, default="Z",
                          description="The axis twisted about")),
        ("amount", "axis")),
    _modifier_class("SDFNodeBend", "Bend", "BEND", "Bend the shapes: space turns about an axis at a rate along "
                    "the next one", dict(
                        amount=FloatProperty(name="Rate", update=_redraw, default=0.5, soft_min=-10.0, soft_max=10.0,
                                             description="How far space turns per unit, in radians; the field is "
                                                         "divided by a factor that grows with it and the shapes' "
                                                         "extent"),
                        axis=EnumProperty(name="Axis", update=_redraw, items=AXIS_ITEMS, default="Z",
                                          description="The axis bent about (the bend grows along the axis after "
                                                      "it: Z bends along X)")),
                    ("amount", "axis")),
    _modifier_class("SDFNodeRadialArray", "Radial Array", "RADIAL", "Copies of the shapes around the Z axis", dict(
        count=IntProperty(name="Count", update=_redraw, default=6, min=1, max=10000, soft_max=64,
                          description="How many copies, evenly around the Z axis")),
        ("count",)),
)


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


def _group_tree_changed(self, context) -> None:
    sync_group_sockets(self)
    _redraw(self, context)


class SDFNodeGroup(_SDFNode, bpy.types.Node):
    """Another SDF node tree, used as one part, with values for its Group Input: however often it is used with
    the same values, its code is made once"""

    bl_idname = "SDFNodeGroup"
    bl_label = "Group"
    value_names = ("node_tree",)

    node_tree: PointerProperty(name="Node Tree", type=bpy.types.NodeTree, poll=_other_sdf_tree,
                               update=_group_tree_changed,
                               description="The SDF node tree this node draws, in this tree's coordinates; its "
                                           "Group Input's values are this node's inputs")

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
    _Category("SDF_SURFACES", "Surfaces", items=[NodeItem(c.bl_idname) for c in LEAF_NODES]),
    _Category("SDF_OPERATIONS", "Operations", items=[NodeItem(c.bl_idname) for c in OPERATION_NODES]),
    _Category("SDF_MODIFIERS", "Modifiers", items=[NodeItem(c.bl_idname) for c in MODIFIER_NODES]),
    _Category("SDF_PLACEMENT", "Placement", items=[NodeItem("SDFNodeTransform"), NodeItem("SDFNodeObjectInfo")]),
    _Category("SDF_GROUP", "Group", items=[NodeItem("SDFNodeGroup"), NodeItem("NodeGroupInput")]),
    _Category("SDF_OUTPUT", "Output", items=[NodeItem("SDFNodeOutput")]),
]

_classes = (SDFNodeTree, SDFSocketShape, *PRIMITIVE_NODES, *OPERATION_NODES, *LEAF_NODES, *MODIFIER_NODES, SDFNodeTransform, SDFNodeObjectInfo,
            SDFNodeGroup, SDFNodeOutput)


def register() -> None:
    for c in _classes:
        bpy.utils.register_class(c)
    nodeitems_utils.register_node_categories("SDF_NODES", _CATEGORIES)


def unregister() -> None:
    nodeitems_utils.unregister_node_categories("SDF_NODES")
    for c in reversed(_classes):
        bpy.utils.unregister_class(c)
