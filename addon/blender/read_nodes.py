# SPDX-License-Identifier: GPL-3.0-or-later
"""Reading an SDF node tree into the IR: the roots of an Assembly in the
tree's own coordinates, which each object drawing the tree places at its
transform (an Instance), so many objects share one tree's code.

Operands are the links into an operation's Shapes socket, top to bottom as
the editor draws them; names never order anything. A value whose socket a
Group Input feeds takes the value the Group node using the tree gives it
(the interface's default in the tree an object draws). A Transform or Object
Info node places what feeds it, so its matrix is carried down to the
leaves. Reroutes pass through; a muted node passes its first input through
(a muted primitive draws nothing), as Blender's own node trees do.
"""
from __future__ import annotations

import math
from types import SimpleNamespace
from typing import Optional

import bpy
import numpy as np
from mathutils import Euler

from ..core.bounds import blend_problems, value_range_problem
from ..core.ir import (Algebraic, Assembly, Custom, Fractal, Instance, Node, Operation, Primitive,
                       Problem, SceneTree)
from ..core.polynomial import PolynomialError, parse
from . import nodes as sdf_nodes
from . import read_scene


def _surface(node) -> dict:
    out = {}
    if node.is_property_set("surface_color"):
        out["color"] = tuple(min(max(float(c), 0.0), 1.0) for c in node.surface_color)
    for name in ("specular", "roughness"):
        if node.is_property_set(name):
            out[name] = min(max(float(getattr(node, name)), 0.0), 1.0)
    return out


def _trs(node) -> np.ndarray:
    m = np.eye(4)
    rot = np.array(Euler(tuple(node.rotation), "XYZ").to_matrix(), dtype=np.float64)
    m[:3, :3] = rot * np.asarray(node.scale, dtype=np.float64)[None, :]
    m[:3, 3] = np.asarray(node.translation, dtype=np.float64)
    return m


def output_node(tree) -> Optional[bpy.types.Node]:
    """The tree's output: the active SDF Output node, else the first."""
    outs = [n for n in tree.nodes if n.bl_idname == "SDFNodeOutput" and not n.mute]
    active = tree.nodes.active
    return active if active in outs else (outs[0] if outs else None)


class TreeReader:
    """One read of one tree for one owner object (whose world matrix Object
    Info nodes are relative to)."""

    def __init__(self, tree, owner_matrix: np.ndarray, depsgraph, label: str, parent: "TreeReader | None" = None,
                 assemblies: Optional[dict] = None, inputs: Optional[dict[str, float]] = None) -> None:
        self.tree = tree
        # the Group Input's values, by interface identifier: the Group node's, else the defaults
        self.inputs = {item.identifier: float(item.default_value) for item in sdf_nodes.group_inputs(tree)
                       if hasattr(item, "default_value") and isinstance(item.default_value, (int, float))}
        self.inputs.update(inputs or {})
        self.owner_inv = np.linalg.inv(owner_matrix) if abs(np.linalg.det(owner_matrix[:3, :3])) > 1e-30 \
            else np.eye(4)
        self.dg = depsgraph
        self.label = label  # the object drawing it, for messages
        self.problems: list[Problem] = parent.problems if parent is not None else []
        self.node_messages: dict[str, list[str]] = {}
        self.visiting: set[str] = set()
        # the trees being read, outermost first (a group inside itself is a cycle), and
        # each group tree's assembly, shared by all its uses in this read
        self.stack: list[str] = (parent.stack if parent is not None else []) + [tree.name]
        self.assemblies: dict[tuple, Optional[Assembly]] = parent.assemblies if parent is not None else \
            (assemblies if assemblies is not None else {})
        self.owner_matrix = owner_matrix

    def leaf_problems(self, node, found: list[Problem]) -> None:
        for p in found:
            self.report(node, p.message, p.fatal)

    def report(self, node, message: str, fatal: bool = False) -> None:
        self.node_messages.setdefault(node.name, []).append(message)
        self.problems.append(Problem(f"{self.label} > {self.tree.name} > {node.name}", message, fatal))

    def value(self, node, name: str) -> float:
        """A node's value: what feeds its socket, else its property."""
        socket = sdf_nodes.value_socket(node, name)
        if socket is not None and socket.is_linked:
            fed = self.fed(node, socket)
            if fed is not None:
                return fed
        return float(getattr(node, name))

    def fed(self, node, socket) -> Optional[float]:
        """The number a link into ``socket`` gives (through reroutes): a
        Group Input's value; None (reported) from anything else."""
        link = next((k for k in socket.links if k.is_valid and not k.is_muted), None)
        while link is not None and link.from_node.bl_idname == "NodeReroute":
            link = next((k for k in link.from_node.inputs[0].links if k.is_valid and not k.is_muted), None)
        if link is None:
            return None
        if link.from_node.bl_idname == "NodeGroupInput":
            value = self.inputs.get(link.from_socket.identifier)
            if value is not None and math.isfinite(value):
                return value
            self.report(node, f"{socket.name}: the group input it is linked to is not a number; the node's own "
                              "value is used")
            return None
        self.report(node, f"{socket.name}: only a Group Input can set a value (linked from "
                          f"{link.from_node.name}); the node's own value is used")
        return None

    def roots(self) -> list[Node]:
        out = output_node(self.tree)
        if out is None:
            self.problems.append(Problem(f"{self.label} > {self.tree.name}",
                                         "the node tree has no SDF Output node: add one (Shift+A > Output)"))
            return []
        built = self.input(out, out.inputs[0], np.eye(4))
        if not built:
            self.report(out, "nothing is linked into the output: link a shape into it")
        sdf_nodes.set_problems(self.tree.name, self.node_messages)
        return built

    def input(self, node, socket, m: np.ndarray) -> list[Node]:
        """What the links into ``socket`` give, top to bottom."""
        out = []
        for link in socket.links:
            if not link.is_valid or link.is_muted:
                continue
            made = self.build(link.from_node, m)
            out.extend(made)
        return out

    def build(self, node, m: np.ndarray) -> list[Node]:
        if node.bl_idname == "NodeReroute":
            return self.input(node, node.inputs[0], m)
        if node.name in self.visiting:
            self.report(node, "is part of a cycle of links: it draws nothing")
            return []
        self.visiting.add(node.name)
        try:
            return self._build(node, m)
        finally:
            self.visiting.discard(node.name)

    def _build(self, node, m: np.ndarray) -> list[Node]:
        shape = getattr(node, "shape", None)
        op = getattr(node, "op", None)
        if node.mute:
            return [] if shape is not None or not node.inputs else self.input(node, node.inputs[0], m)
        name = f"{self.tree.name} > {node.name}"
        if shape is not None:
            prim = Primitive(name, shape, m, radius=self.value(node, "radius"),
                             size=tuple(float(v) for v in node.size), rounding=self.value(node, "rounding"),
                             minor_radius=self.value(node, "minor_radius"), height=self.value(node, "height"),
                             **_surface(node))
            problem = value_range_problem(prim)
            if problem is not None:
                self.report(node, problem.message, fatal=True)
                return []
            sizes = {"SPHERE": (prim.radius,), "BOX": prim.size, "TORUS": (prim.radius, prim.minor_radius),
                     "CYLINDER": (prim.radius, prim.height), "CAPSULE": (prim.radius,), "PLANE": (1.0,)}[shape]
            if min(sizes) <= 0.0:
                self.report(node, f"{shape.lower()} has zero size and draws nothing")
            if abs(np.linalg.det(m[:3, :3])) < 1e-18:
                self.report(node, "a scale of zero on some axis flattens it; it draws nothing")
            return [prim]
        if op is not None:
            kids = self.input(node, node.inputs[0], m)
            if not kids:
                self.report(node, f"{op.lower()} has no shapes linked into it")
                return []
            made = Operation(name, op, max(self.value(node, "blend"), 0.0), kids, **_surface(node))
            for p in blend_problems(made):
                self.report(node, p.message)
            return [made]
        kind = getattr(node, "modifier", None)
        if kind is not None:
            return self.modified(node, name, kind, m)
        if node.bl_idname in _LEAVES:
            made = _LEAVES[node.bl_idname](self, node, name, m)
            return [made] if made is not None else []
        if node.bl_idname == "SDFNodeTransform":
            local = _trs(node)
            if not all(math.isfinite(v) for v in local.ravel()):
                self.report(node, "its values are not finite numbers", fatal=True)
                return []
            return self.input(node, node.inputs[0], m @ local)
        if node.bl_idname == "SDFNodeObjectInfo":
            if node.object is None:
                self.report(node, "no object: choose the object whose transform places the shape")
                return self.input(node, node.inputs[0], m)
            world = np.array(node.object.evaluated_get(self.dg).matrix_world, dtype=np.float64)
            return self.input(node, node.inputs[0], m @ self.owner_inv @ world)
        if node.bl_idname == "SDFNodeGroup":
            return self.group(node, name, m)
        if node.bl_idname == "SDFNodeOutput":
            self.report(node, "an output feeds nothing: it is what the tree draws")
            return []
        self.report(node, f"a {node.bl_label} node is not an SDF node; it draws nothing")
        return []


    def modified(self, node, name: str, kind: str, m: np.ndarray) -> list[Node]:
        """A modifier node: what feeds it, read in the node's own frame (the
        transforms above it), as an assembly the modifier applies to."""
        kids = self.input(node, node.inputs[0], np.eye(4))
        if not kids:
            self.report(node, f"{node.bl_label.lower()} has no shapes linked into it")
            return []
        if any(isinstance(leaf, Algebraic) for leaf in SceneTree(kids).primitives()):
            self.report(node, "algebraic surfaces cannot be modified (their estimators take world points); "
                              "it draws nothing", fatal=True)
            return []
        amount = self.value(node, "amount") if hasattr(node, "amount") else 0.0
        values = SimpleNamespace(modifier=kind, modifier_amount=amount,
                                 modifier_axes=getattr(node, "axes", (True, False, False)),
                                 modifier_size=getattr(node, "size", (0.0, 0.0, 0.0)),
                                 modifier_count=getattr(node, "count", 1),
                                 modifier_scale=self.value(node, "scale") if hasattr(node, "scale") else 1.0,
                                 modifier_rate=amount,
                                 modifier_axis=getattr(node, "axis", "Z"),
                                 modifier_offset=getattr(node, "offset", (0.0, 0.0, 0.0)))
        try:
            modifier = read_scene.object_modifier(values)
        except ValueError as exc:
            self.report(node, str(exc), fatal=True)
            return []
        return [Instance(name, m, Assembly(name, kids), modifier=modifier)]

    def group_values(self, node, sub) -> dict[str, float]:
        """The values a Group node gives its tree's Group Input, by
        interface identifier: each input's link (from this tree's own Group
        Input), else the node's field, else the interface's default."""
        out = {}
        for item in sdf_nodes.group_inputs(sub):
            if not item.socket_type.startswith(sdf_nodes.VALUE_SOCKET):
                self.report(node, f"group input '{item.name}' is not a number: SDF groups take Float inputs; it "
                                  "is left at its default")
                continue
            socket = next((s for s in node.inputs if s.identifier == item.identifier), None)
            if socket is None:
                continue  # not synced yet: the interface's default
            fed = self.fed(node, socket) if socket.is_linked else None
            value = fed if fed is not None else float(socket.default_value)
            if not math.isfinite(value):
                self.report(node, f"{socket.name}: not a finite number; the default is used")
                continue
            out[item.identifier] = value
        return out

    def group(self, node, name: str, m: np.ndarray) -> list[Node]:
        """A group node: its tree as an Assembly (read once per read and
        set of input values, however often it is used), placed by the
        transforms above it."""
        sub = node.node_tree
        if sub is None:
            self.report(node, "no node tree: choose the tree the group draws")
            return []
        if sub.name in self.stack:
            chain = " > ".join(self.stack[self.stack.index(sub.name):] + [sub.name])
            self.report(node, f"a cycle through groups ({chain}): it draws nothing")
            return []
        values = self.group_values(node, sub)
        key = (sub.name, self.label if uses_objects(sub) else "", tuple(sorted(values.items())))
        if key not in self.assemblies:
            reader = TreeReader(sub, self.owner_matrix, self.dg, self.label, parent=self, inputs=values)
            roots = reader.roots()
            self.assemblies[key] = Assembly(f"node tree {sub.name}", roots) if roots else None
        assembly = self.assemblies[key]
        return [Instance(name, m, assembly)] if assembly is not None else []


def _algebraic(reader: TreeReader, node, name: str, m: np.ndarray) -> Optional[Algebraic]:
    # the original tree's: assigning a custom property from a script updates no evaluated copy
    names = read_scene.custom_numbers(getattr(reader.tree, "original", reader.tree))
    try:
        poly = parse(node.polynomial, names)
    except PolynomialError as exc:
        reader.report(node, f"polynomial: {exc}", fatal=True)
        return None
    return Algebraic(name, m, poly, bound_radius=reader.value(node, "bound_radius"), mode=node.mode,
                     estimator=node.estimator,
                     taylor_lambda=float(node.taylor_lambda), taylor_r0=float(node.taylor_r0),
                     taylor_iterations=int(node.taylor_iterations), **_surface(node))


def _mandelbulb(reader: TreeReader, node, name: str, m: np.ndarray) -> Optional[Fractal]:
    try:
        return Fractal(name, m, "MANDELBULB", power=reader.value(node, "power"), iterations=int(node.iterations),
                       bailout=reader.value(node, "bailout"), **_surface(node))
    except ValueError as exc:  # values set from Python past the properties' limits
        reader.report(node, str(exc).split(": ", 1)[-1], fatal=True)
        return None


def _custom(reader: TreeReader, node, name: str, m: np.ndarray) -> Optional[Custom]:
    found: list[Problem] = []
    made = read_scene.user_code_leaf(name, node.text, reader.value(node, "lipschitz"), m, _surface(node), found)
    reader.leaf_problems(node, found)
    return made


_LEAVES = {"SDFNodeAlgebraic": _algebraic, "SDFNodeMandelbulb": _mandelbulb, "SDFNodeCustom": _custom}


def read_node_tree(tree, owner_matrix: np.ndarray, depsgraph, label: str,
                   assemblies: Optional[dict] = None) -> tuple[list[Node], list[Problem]]:
    """The roots a tree draws, in its own coordinates, and its problems;
    ``assemblies`` (group trees already read, shared by one scene read)
    makes a group used by several trees one Assembly."""
    reader = TreeReader(tree, owner_matrix, depsgraph, label, assemblies=assemblies)
    roots = reader.roots()
    return roots, reader.problems


def uses_objects(tree, seen: Optional[set] = None) -> bool:
    """Whether the tree, or a group in it, reads objects' transforms (Object
    Info): then each object drawing it reads it on its own, relative to
    itself."""
    seen = seen if seen is not None else set()
    seen.add(tree.name)
    for n in tree.nodes:
        if n.bl_idname == "SDFNodeObjectInfo":
            return True
        if n.bl_idname == "SDFNodeGroup" and n.node_tree is not None and n.node_tree.name not in seen:
            if uses_objects(n.node_tree, seen):
                return True
    return False
