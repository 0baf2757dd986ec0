# SPDX-License-Identifier: GPL-3.0-or-later
"""Reading Blender data into the core's plain structures: objects -> SceneTree,
camera -> View, lamps -> Lighting, scene.sdf -> TraceSettings."""
from __future__ import annotations

import math
import os
from typing import Optional

import bpy
import numpy as np

from ..core.bounds import blend_problems, value_range_problem
from ..core.frame import MAX_LAMPS, Lamp, Lighting, TraceSettings, View
from ..core import naming, user_glsl
from . import read_nodes
from ..core.ir import (Algebraic, Assembly, Custom, Fractal, Instance, Modifier, Node, Operation, Primitive,
                       Problem, SceneTree, affine_inverse_and_scale, transformed)
from ..core.polynomial import PolynomialError, parse
from ..gpu.renderer import get_renderer
from ..output.image_io import DisplayTransform


def _matrix(m) -> np.ndarray:
    return np.array([list(row) for row in m], dtype=np.float64)


def own_value(obj, name: str) -> Optional[float]:
    """The object's specular or roughness if it set one, else None: it
    inherits its SDF parent operation's (the default 0.5 where none sets it)."""
    if not obj.sdf.is_property_set(name):
        return None
    return min(max(float(getattr(obj.sdf, name)), 0.0), 1.0)


def own_surface(obj) -> dict:
    """The color, specular and roughness an object sets (None: inherited)."""
    return dict(color=own_color(obj), specular=own_value(obj, "specular"), roughness=own_value(obj, "roughness"))


def own_color(obj) -> Optional[tuple[float, float, float]]:
    """The object's color if it set one (obj.sdf.color was assigned), else
    None: it inherits its SDF parent operation's."""
    if not obj.sdf.is_property_set("color"):
        return None
    return tuple(min(max(float(c), 0.0), 1.0) for c in obj.sdf.color)


def _primitive(obj, matrix: np.ndarray, problems: list[Problem]) -> Optional[Primitive]:
    s = obj.sdf
    prim = Primitive(obj.name, s.primitive, matrix, radius=s.radius, size=tuple(s.size),
                     rounding=s.rounding, minor_radius=s.minor_radius, height=s.height, **own_surface(obj))
    problem = value_range_problem(prim)
    if problem is not None:
        problems.append(problem)
        return None
    sizes = {
        "SPHERE": (s.radius,),
        "BOX": tuple(s.size),
        "TORUS": (s.radius, s.minor_radius),
        "CYLINDER": (s.radius, s.height),
        "CAPSULE": (s.radius,),
        "PLANE": (1.0,),
    }[s.primitive]
    if min(sizes) <= 0.0:
        problems.append(Problem(obj.name, f"{s.primitive.lower()} has zero size and draws nothing"))
    if abs(np.linalg.det(matrix[:3, :3])) < 1e-18:
        problems.append(Problem(obj.name, "object scale is zero on some axis; it draws nothing"))
    return prim


def bake_view_layer(scene: bpy.types.Scene):
    """The view layer a bake renders: the context's for the context's scene,
    else the scene's first."""
    if bpy.context.scene == scene and bpy.context.view_layer is not None:
        return bpy.context.view_layer
    return scene.view_layers[0]


def depsgraph_for(scene: bpy.types.Scene):
    """The evaluated (viewport) depsgraph of any scene, not only the context's."""
    if bpy.context.scene == scene:
        return bpy.context.evaluated_depsgraph_get()
    with bpy.context.temp_override(scene=scene, view_layer=scene.view_layers[0]):
        return bpy.context.evaluated_depsgraph_get()


def custom_numbers(obj) -> dict[str, float]:
    """The object's numeric custom properties: the names a polynomial may use."""
    out = {}
    for key in obj.keys():
        value = obj[key]
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            out[key] = float(value)
    return out


def _algebraic(obj, matrix: np.ndarray, problems: list[Problem]) -> Optional[Algebraic]:
    s = obj.sdf
    try:
        poly = parse(s.polynomial, custom_numbers(obj))
    except PolynomialError as exc:
        problems.append(Problem(obj.name, f"polynomial: {exc}", fatal=True))
        return None
    return Algebraic(obj.name, matrix, poly, bound_radius=s.bound_radius, mode=s.mode, estimator=s.estimator,
                     taylor_lambda=s.taylor_lambda, taylor_r0=s.taylor_r0, taylor_iterations=s.taylor_iterations,
                     **own_surface(obj))


def _fractal(obj, matrix: np.ndarray, problems: list[Problem]) -> Optional[Fractal]:
    s = obj.sdf
    try:
        return Fractal(obj.name, matrix, s.fractal, power=float(s.power), iterations=int(s.iterations),
                       bailout=float(s.bailout), **own_surface(obj))
    except ValueError as exc:  # values set from Python past the properties' limits
        problems.append(Problem(obj.name, str(exc).split(": ", 1)[-1], fatal=True))
        return None


def _custom(obj, matrix: np.ndarray, problems: list[Problem]) -> Optional[Custom]:
    """User GLSL: its Text, checked on its own by Blender's shader compiler
    (once per content); a Text that fails is reported with its line and the
    object draws nothing."""
    return user_code_leaf(obj.name, obj.sdf.text, float(obj.sdf.lipschitz), matrix, own_surface(obj), problems)


def user_code_leaf(name: str, text, lipschitz: float, matrix: np.ndarray, surface: dict,
                   problems: list[Problem]) -> Optional[Custom]:
    """A user-GLSL leaf from its Text (an object's or a node's), or None with
    the problem reported under ``name``."""
    if text is None:
        problems.append(Problem(name, "no Text: choose the Text that defines float sdf(vec3 p) (the one "
                                      "it had was deleted, or none was set)", fatal=True))
        return None
    source = text.as_string()
    try:
        errors = get_renderer().check_user_code(source)
    except user_glsl.UserCodeError as exc:
        where = f"Text '{text.name}' line {exc.line}" if exc.line else f"Text '{text.name}'"
        problems.append(Problem(name, f"{where}: {exc.message}", fatal=True))
        return None
    if errors:
        problems.append(Problem(name, user_glsl.error_text(text.name, errors), fatal=True))
        return None
    try:
        return Custom(name, matrix, source, text.name, lipschitz=lipschitz, **surface)
    except ValueError as exc:
        problems.append(Problem(name, str(exc).split(": ", 1)[-1], fatal=True))
        return None


def object_modifier(s) -> Modifier:
    """The Modifier an object's (or node's) values describe."""
    kind = s.modifier
    if kind in ("ROUND", "SHELL"):
        return Modifier(kind, amount=float(s.modifier_amount))
    if kind == "MIRROR":
        return Modifier(kind, axes=tuple(bool(a) for a in s.modifier_axes))
    if kind == "ELONGATE":
        return Modifier(kind, size=tuple(max(float(v), 0.0) for v in s.modifier_size))
    if kind == "ARRAY":
        return Modifier(kind, count=int(s.modifier_count), offset=tuple(float(v) for v in s.modifier_offset))
    if kind == "DISPLACE":
        return Modifier(kind, amount=max(float(s.modifier_amount), 0.0), scale=max(float(s.modifier_scale), 0.0),
                        count=int(s.modifier_count))
    if kind in ("TWIST", "BEND"):
        return Modifier(kind, amount=float(s.modifier_rate), axis="XYZ".index(s.modifier_axis))
    return Modifier(kind, count=int(s.modifier_count))


def custom_texts(names) -> tuple:
    """The Text and a hash of its content of each named user-GLSL object:
    editing a Text fires no depsgraph update, so the viewport compares these."""
    out = []
    for name in names:
        o = bpy.data.objects.get(name)
        t = o.sdf.text if o is not None else None
        out.append((name, t.name if t is not None else None, hash(t.as_string()) if t is not None else None))
    return tuple(out)


def camera_problem(scene: bpy.types.Scene, depsgraph) -> str:
    """Why the scene camera cannot render this frame ('' when it can): it is
    disabled in renders (an animated Disable in Renders included) or no
    longer in the scene."""
    cam = scene.camera
    if cam.name not in scene.objects:
        return f"camera '{cam.name}' is no longer in scene '{scene.name}': link it again or set another scene camera"
    if cam.evaluated_get(depsgraph).hide_render:
        return (f"camera '{cam.name}' is disabled in renders: enable it (Object Properties > Visibility > "
                "Renders) or set another scene camera")
    return ""


_LEAVES = {"PRIMITIVE": _primitive, "ALGEBRAIC": _algebraic, "FRACTAL": _fractal, "CUSTOM": _custom}
# persistent_id entries past the instance's depth
_NO_LEVEL = 2147483647


def is_instancer(obj) -> bool:
    """An object that instances a collection (Object Properties > Instancing
    > Collection): a node of the SDF tree that draws the collection's SDF
    objects at its own placement."""
    return obj.instance_type == "COLLECTION" and obj.instance_collection is not None


def is_node(obj) -> bool:
    """Whether an object is a node of the SDF tree: an SDF object or a
    collection instance."""
    return obj.sdf.kind != "NONE" or is_instancer(obj)


def node_parent(obj) -> Optional[bpy.types.Object]:
    """Nearest ancestor that is itself a node (other objects in between are
    transparent)."""
    p = obj.parent
    while p is not None and not is_node(p):
        p = p.parent
    return p


def operand_sort_key(obj):
    """The order of an operation's operands: an explicit order set in the
    panel first, then as the Outliner lists names (core/naming.py)."""
    return naming.operand_key(obj.name, int(obj.sdf.order))


def operands(obj, candidates) -> list:
    """The nodes among ``candidates`` whose nearest node ancestor is ``obj``,
    in operand order."""
    return sorted((o for o in candidates if is_node(o) and node_parent(o) == obj), key=operand_sort_key)


class _Visible:
    """What the depsgraph draws: the names of the objects it shows at top
    level, and for every instanced collection the names of the objects its
    instances show (Blender's own visibility rules: collections disabled in
    renders or viewports, excluded from the view layer, hidden, or objects
    disabled inside an instanced collection). A render depsgraph (a render
    engine's) shows what renders; a viewport one what that view layer shows."""

    def __init__(self, depsgraph) -> None:
        layer = depsgraph.view_layer
        viewport = depsgraph.mode != "RENDER"
        self.top: set[str] = set()
        self.members: dict[str, set[str]] = {}
        self.lamps: list[tuple[str, object, np.ndarray]] = []  # (label, light object, world matrix)
        self.unsupported: dict[str, str] = {}  # instancer -> what it instances that is not drawn
        entries: dict[tuple, tuple] = {}  # (top instancer, persistent id) -> (object, its own instancer key)
        instanced = []
        for inst in depsgraph.object_instances:
            ob = inst.object.original
            if not inst.is_instance:
                if viewport and not ob.visible_get(view_layer=layer):
                    continue
                self.top.add(ob.name)
                if ob.type == "LIGHT":
                    self.lamps.append((ob.name, ob, _matrix(inst.matrix_world)))
                continue
            pid = tuple(i for i in inst.persistent_id if i != _NO_LEVEL)
            top = inst.parent.original
            entries[(top.name, pid)] = (ob, top)
            instanced.append((ob, top, pid, inst))
        for ob, top, pid, inst in instanced:
            if top.name not in self.top:
                continue
            owner = top if len(pid) <= 1 else entries.get((top.name, pid[1:]), (None,))[0]
            if owner is None:
                continue
            if ob.type == "LIGHT":
                self.lamps.append((f"{top.name} > {ob.name}", ob, _matrix(inst.matrix_world)))
            if not is_instancer(owner):
                if is_node(ob) and ob.sdf.kind != "NONE":
                    self.unsupported.setdefault(top.name, "instances SDF objects another way than as a "
                                                          "collection instance (Geometry Nodes, vertices or "
                                                          "faces); only collection instances are drawn")
                continue
            self.members.setdefault(owner.instance_collection.name, set()).add(ob.name)


class _Reader:
    """One read of the scene into a SceneTree: the top level, and each
    instanced collection once as an Assembly."""

    def __init__(self, depsgraph, visible: _Visible) -> None:
        self.dg = depsgraph
        self.visible = visible
        self.problems: list[Problem] = []
        self.assemblies: dict[str, Optional[Assembly]] = {}
        self.node_assemblies: dict[tuple, Optional[Assembly]] = {}
        self.group_assemblies: dict[tuple, Optional[Assembly]] = {}
        self.reading: set[str] = set()

    def level(self, objects, shown: set[str], where: str = "") -> list[Node]:
        """The roots of one level: ``objects`` are every object of the level
        (hidden ones too: a hidden node drops out with its subtree), ``shown``
        the names drawn."""
        nodes = [o for o in objects if is_node(o)]
        names = {o.name for o in nodes}
        children: dict[Optional[str], list] = {}
        for o in nodes:
            p = node_parent(o)
            children.setdefault(p.name if p is not None and p.name in names else None, []).append(o)

        def build(o) -> Optional[Node]:
            if o.name not in shown:
                return None
            kids = [n for n in (build(c) for c in sorted(children.get(o.name, []), key=operand_sort_key))
                    if n is not None]
            if is_instancer(o):
                placed = self.instance(o)
                if placed is not None:
                    kids.insert(0, placed)
            kind = o.sdf.kind
            if kind == "NODES":
                placed = self.node_instance(o)
                if placed is not None:
                    kids.insert(0, placed)
            if kind in _LEAVES:
                matrix = _matrix(o.evaluated_get(self.dg).matrix_world)
                leaf = _LEAVES[kind](o, matrix, self.problems)
                if leaf is None:  # bad input: reported, the rest of the scene still draws
                    return Operation(o.name, "UNION", 0.0, kids) if kids else None
                # children of a leaf inherit its surface, as operands an operation's
                return Operation(o.name, "UNION", 0.0, [leaf, *kids], color=leaf.color, specular=leaf.specular,
                                 roughness=leaf.roughness) if kids else leaf
            if kind == "MODIFIER":
                return self.modifier(o, kids)
            if kind in ("NONE", "NODES"):  # a collection instance or a node tree: what it draws, and its children
                if not kids:
                    return None
                return kids[0] if len(kids) == 1 else Operation(o.name, "UNION", 0.0, kids)
            if not kids:
                self.problems.append(Problem(o.name, f"{o.sdf.operation.lower()} has no SDF operands "
                                                     "(parent SDF objects to it)"))
            op = Operation(o.name, o.sdf.operation, max(float(o.sdf.blend), 0.0), kids, **own_surface(o))
            self.problems.extend(blend_problems(op))
            return op

        return [n for n in (build(o) for o in sorted(children.get(None, []), key=operand_sort_key)) if n is not None]

    def instance(self, obj) -> Optional[Instance]:
        """The collection ``obj`` instances, placed at its transform less the
        collection's instance offset."""
        coll = obj.instance_collection
        assembly = self.assembly(coll, obj)
        if assembly is None:
            return None
        m = _matrix(obj.evaluated_get(self.dg).matrix_world)
        offset = np.eye(4)
        offset[:3, 3] = -np.array(coll.instance_offset, dtype=np.float64)
        return Instance(obj.name, m @ offset, assembly)

    def modifier(self, obj, kids: list) -> Optional[Node]:
        """A modifier object: its SDF children, in its local frame, as an
        assembly the modifier applies to (placed at its transform)."""
        if not kids:
            self.problems.append(Problem(obj.name, "the modifier has no SDF children to modify (parent SDF "
                                                   "objects to it)"))
            return None
        m = _matrix(obj.evaluated_get(self.dg).matrix_world)
        inv, sigma = affine_inverse_and_scale(m)
        if sigma == 0.0:
            self.problems.append(Problem(obj.name, "object scale is zero on some axis; it draws nothing"))
            return None
        local = [transformed(k, inv) for k in kids]
        if any(isinstance(leaf, Algebraic) for leaf in SceneTree(local).primitives()):
            self.problems.append(Problem(obj.name, "algebraic surfaces cannot be modified (their estimators take "
                                                   "world points); it draws nothing", fatal=True))
            return None
        return Instance(obj.name, m, Assembly(obj.name, local), modifier=object_modifier(obj.sdf))

    def node_instance(self, obj) -> Optional[Instance]:
        """The node tree ``obj`` draws, placed at its transform: one Assembly
        a tree, shared by every object drawing it (a tree that reads objects'
        transforms is read for each object on its own)."""
        tree = obj.sdf.node_tree
        if tree is None:
            self.problems.append(Problem(obj.name, "no node tree: choose the SDF node tree it draws"))
            return None
        m = _matrix(obj.evaluated_get(self.dg).matrix_world)
        key = ("nodes", tree.name, obj.name if read_nodes.uses_objects(tree) else "")
        if key not in self.node_assemblies:
            # the evaluated tree: its animated and driven values at this frame
            roots, problems = read_nodes.read_node_tree(tree.evaluated_get(self.dg), m, self.dg, obj.name,
                                                        self.group_assemblies)
            self.problems.extend(problems)
            self.node_assemblies[key] = Assembly(f"node tree {tree.name}", roots) if roots else None
        assembly = self.node_assemblies[key]
        return Instance(obj.name, m, assembly) if assembly is not None else None

    def assembly(self, coll, instancer) -> Optional[Assembly]:
        if coll.name in self.assemblies:
            return self.assemblies[coll.name]
        if coll.name in self.reading:  # Blender refuses such cycles; never recurse forever
            self.problems.append(Problem(instancer.name, f"collection '{coll.name}' instances itself"))
            return None
        self.reading.add(coll.name)
        roots = self.level(coll.all_objects, self.visible.members.get(coll.name, set()))
        self.reading.discard(coll.name)
        out = self.assemblies[coll.name] = Assembly(coll.name, roots) if roots else None
        return out


def read_tree(scene: bpy.types.Scene, depsgraph, for_render: bool = True,
              visible: Optional[_Visible] = None) -> SceneTree:
    """The scene's SDF objects as a tree, as the depsgraph shows them.

    Children of an OPERATION are its operands, in operand order
    (:func:`operand_sort_key`); SDF children of a PRIMITIVE are unioned with
    it; nodes without a node ancestor are roots. A collection instance is a
    node drawing the collection's SDF objects (an Assembly, read once however
    often it is placed). What is drawn is what the depsgraph shows: a render
    depsgraph's objects for renders, a viewport one's visible objects for
    the viewport (``for_render`` is kept for callers; the depsgraph decides).
    A hidden node drops out with its subtree.
    """
    visible = visible if visible is not None else _Visible(depsgraph)
    reader = _Reader(depsgraph, visible)
    roots = reader.level(scene.objects, visible.top)
    problems = reader.problems + [Problem(name, msg) for name, msg in sorted(visible.unsupported.items())]
    return SceneTree(roots, problems)


def render_size(scene: bpy.types.Scene, width: Optional[int] = None, height: Optional[int] = None) -> tuple[int, int]:
    """Output size: render resolution x percentage, or the overrides (one
    override alone keeps the render aspect ratio)."""
    r = scene.render
    w = max(1, r.resolution_x * r.resolution_percentage // 100)
    h = max(1, r.resolution_y * r.resolution_percentage // 100)
    if width and height:
        return width, height
    if width:
        return width, max(1, round(width * h / w))
    if height:
        return max(1, round(height * w / h)), height
    return w, h


def camera_view(scene: bpy.types.Scene, depsgraph, width: int, height: int) -> View:
    """The scene camera as a View (lens, sensor fit, shift, ortho, pixel aspect)."""
    cam = scene.camera.evaluated_get(depsgraph)
    proj = _matrix(cam.calc_matrix_camera(depsgraph, x=width, y=height,
                                          scale_x=scene.render.pixel_aspect_x,
                                          scale_y=scene.render.pixel_aspect_y))
    c2w = _matrix(cam.matrix_world)
    c2w[:3, :3] /= np.linalg.norm(c2w[:3, :3], axis=0, keepdims=True)  # renders ignore camera scale
    return View(c2w, proj, width, height)


def trace_settings(scene: bpy.types.Scene) -> TraceSettings:
    s = scene.sdf
    return TraceSettings(max_steps=s.max_steps, hit_threshold=s.hit_threshold, max_distance=s.max_distance,
                         normal_epsilon=s.normal_epsilon, ao_distance=s.ao_distance, ao_samples=s.ao_samples)


def visibility(depsgraph) -> _Visible:
    """What a depsgraph shows (objects, instances, lamps): read once and
    passed to :func:`read_tree` and :func:`lighting`."""
    return _Visible(depsgraph)


def _unit(v) -> np.ndarray:
    v = np.asarray(v, dtype=np.float64)
    n = float(np.linalg.norm(v))
    return v / n if n > 0.0 else np.array([0.0, 0.0, 1.0])


def _node_emission(label: str, tree, output_type: str, shader_type: str, problems: list[Problem],
                   what: str) -> Optional[np.ndarray]:
    """Color x Strength of the shader node an output node's Surface is
    linked from (a light's Emission, the World's Background), reporting
    what is not supported; None when nothing is linked (no light)."""
    outputs = [n for n in tree.nodes if n.type == output_type]
    out = next((n for n in outputs if getattr(n, "is_active_output", False)), outputs[0] if outputs else None)
    if out is None or not out.inputs["Surface"].is_linked:
        return None
    node = out.inputs["Surface"].links[0].from_node
    if node.type != shader_type:
        problems.append(Problem(label, f"{what}: a {node.bl_label} node is not supported (only {shader_type.title()} "
                                       "with a color and strength); it gives no light"))
        return None
    color, strength = node.inputs["Color"], node.inputs["Strength"]
    if color.is_linked or strength.is_linked:
        problems.append(Problem(label, f"{what}: textures, sky and IES on the {node.bl_label} are not supported; "
                                       "its unlinked Color x Strength is used"))
    return np.array(color.default_value[:3], dtype=np.float64) * float(strength.default_value)


def _lamp_color(label: str, light, problems: list[Problem]) -> np.ndarray:
    """A light's color as Cycles emits it: Color x 2^Exposure, times the
    blackbody color of its Temperature where used, times its node tree's
    Emission (4.x/5.x lights may use nodes)."""
    c = np.array(light.color, dtype=np.float64) * 2.0 ** float(getattr(light, "exposure", 0.0))
    if getattr(light, "use_temperature", False):
        c = c * np.array(light.temperature_color, dtype=np.float64)
    if light.node_tree is not None and (bpy.app.version >= (5, 0, 0) or light.use_nodes):
        emission = _node_emission(label, light.node_tree, "OUTPUT_LIGHT", "EMISSION", problems, "light node tree")
        c = c * emission if emission is not None else np.zeros(3)
    return c


def lamp(label: str, obj, m: np.ndarray, depsgraph, problems: list[Problem]) -> Optional[Lamp]:
    """One lamp in Cycles' units (measured against Cycles: README "Lamps,
    World and materials"): Sun irradiance, point and spot intensity
    power / 4 pi (Normalize off: power / pi, times 4 pi R^2 with a radius),
    area radiance power / (pi area) (Normalize off: power / pi), areas and
    spot cones scaled by the object's scale; what Cycles does and this does
    not is reported."""
    data = obj.evaluated_get(depsgraph).data
    color = _lamp_color(label, data, problems) * float(data.energy)
    normalize = bool(getattr(data, "normalize", True))
    flags = dict(shadow=bool(data.use_shadow), diffuse=bool(getattr(obj, "visible_diffuse", True)),
                 glossy=bool(getattr(obj, "visible_glossy", True)))
    links = getattr(obj, "light_linking", None)
    if links is not None and (links.receiver_collection is not None or links.blocker_collection is not None):
        problems.append(Problem(label, "light linking is not supported: this lamp lights and is shadowed by everything"))
    z = m[:3, 2]
    if data.type == "SUN":
        half = 0.5 * float(data.angle)
        irradiance = color if normalize else color * math.pi * math.sin(half) ** 2
        return Lamp("SUN", tuple(irradiance), direction=tuple(_unit(z)), radius=float(data.angle), **flags)
    if data.type in ("POINT", "SPOT"):
        radius = max(float(data.shadow_soft_size), 0.0)
        if normalize:
            intensity = color / (4.0 * math.pi)
        else:
            intensity = color * radius * radius if radius > 0.0 else color / math.pi
        extra = {}
        if data.type == "SPOT":
            if getattr(data, "use_square", False):
                problems.append(Problem(label, "a square spot is not supported: it is drawn round"))
            lin = m[:3, :3]
            inv = np.linalg.inv(lin) if abs(np.linalg.det(lin)) > 1e-30 else np.eye(3)
            extra = dict(axes=tuple(map(tuple, inv)), spot_size=float(data.spot_size), spot_blend=float(data.spot_blend),
                         direction=tuple(-_unit(z)))
        return Lamp(data.type, tuple(intensity), position=tuple(m[:3, 3]), radius=radius,
                    sphere=not bool(getattr(data, "use_soft_falloff", True)), **extra, **flags)
    if data.type == "AREA":
        sx = float(data.size) * float(np.linalg.norm(m[:3, 0]))
        sy = float(data.size if data.shape in ("SQUARE", "DISK") else data.size_y) * float(np.linalg.norm(m[:3, 1]))
        u = _unit(m[:3, 0]) * 0.5 * sx
        v = _unit(m[:3, 1]) * 0.5 * sy
        rect = data.shape in ("SQUARE", "RECTANGLE")
        area = sx * sy if rect else 0.25 * math.pi * sx * sy
        if area <= 0.0:
            problems.append(Problem(label, "the area lamp has zero size and gives no light"))
            return None
        radiance = color / (math.pi * area) if normalize else color / math.pi
        return Lamp("RECT" if rect else "ELLIPSE", tuple(radiance), position=tuple(m[:3, 3]), direction=tuple(-_unit(z)),
                    axes=(tuple(u), tuple(v)), spread=float(getattr(data, "spread", math.pi)), **flags)
    problems.append(Problem(label, f"a {data.type.lower()} lamp is not supported"))
    return None


def world_light(scene: bpy.types.Scene, depsgraph, problems: list[Problem]) -> Optional[tuple]:
    """The World as a uniform environment: its Background node's unlinked
    Color x Strength (5.x Worlds always use nodes; a 4.x World without
    nodes: its color); black where nothing is linked to its output, as in
    Cycles; None without a World (the fixed sky then)."""
    if scene.world is None:
        return None
    world = scene.world.evaluated_get(depsgraph)
    label = f"World '{scene.world.name}'"
    if world.node_tree is None or (bpy.app.version < (5, 0, 0) and not world.use_nodes):
        return tuple(float(c) for c in world.color)  # 4.x without nodes (5.x Worlds always use them)
    emission = _node_emission(label, world.node_tree, "OUTPUT_WORLD", "BACKGROUND", problems, "World")
    return tuple(float(c) for c in emission) if emission is not None else (0.0, 0.0, 0.0)


def lighting(scene: bpy.types.Scene, depsgraph, for_render: bool = True, visible: Optional[_Visible] = None) -> Lighting:
    """Every lamp the depsgraph shows (instanced ones too; in the
    Outliner's order of their names, at most MAX_LAMPS; Lighting.ignored
    names the rest) and the World; with neither, the default key light and
    the fixed sky."""
    visible = visible if visible is not None else _Visible(depsgraph)
    problems: list[Problem] = []
    world = world_light(scene, depsgraph, problems)
    entries = sorted(visible.lamps, key=lambda e: naming.natural_key(e[0]))
    lamps = []
    for label, obj, m in entries[:MAX_LAMPS]:
        made = lamp(label, obj, m, depsgraph, problems)
        if made is not None:
            lamps.append(made)
    look = Lighting(world=world, transparent=bool(scene.render.film_transparent))
    if lamps or world is not None:
        look.lamps = tuple(lamps)
    look.ignored = tuple(label for label, _, _ in entries[MAX_LAMPS:])
    look.problems = tuple(problems)
    return look


def ocio_config_path() -> str:
    """The OCIO config Blender itself uses ($OCIO overrides the bundled one)."""
    env = os.environ.get("OCIO")
    if env and os.path.isfile(env):
        return env
    return os.path.join(bpy.utils.system_resource("DATAFILES", path="colormanagement"), "config.ocio")


def display_transform(scene: bpy.types.Scene) -> DisplayTransform:
    """The scene's color management for PNG output."""
    v = scene.view_settings
    return DisplayTransform(
        config=ocio_config_path(),
        display=scene.display_settings.display_device,
        view=v.view_transform,
        look="" if v.look in ("", "None") else v.look,
        exposure=float(v.exposure),
        gamma=float(v.gamma),
    )
