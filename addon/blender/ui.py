# SPDX-License-Identifier: GPL-3.0-or-later
"""Menus and panels: Shift+A > SDF, the object and scene panels, and the
N-panel tab with the SDF tree, its problems and the viewport's progress."""
from __future__ import annotations

import bpy

from ..core.ir import Algebraic, Custom, Fractal, Operation, Primitive
from . import overlay, proxy, read_scene
from .props import NEW_META_RADIUS, OPERATION_ITEMS, PRIMITIVE_ITEMS

_PRIMITIVE_ICONS = {"SPHERE": "MESH_UVSPHERE", "BOX": "MESH_CUBE", "TORUS": "MESH_TORUS",
                    "CYLINDER": "MESH_CYLINDER", "CAPSULE": "MESH_CAPSULE", "PLANE": "MESH_PLANE"}
_OPERATION_ICONS = {"UNION": "SELECT_EXTEND", "INTERSECTION": "SELECT_INTERSECT", "DIFFERENCE": "SELECT_SUBTRACT",
                    "META": "META_BALL"}


class VIEW3D_MT_sdf_add(bpy.types.Menu):
    bl_idname = "VIEW3D_MT_sdf_add"
    bl_label = "SDF"

    def draw(self, context):
        layout = self.layout
        layout.operator_context = "EXEC_REGION_WIN"
        for key, name, _ in PRIMITIVE_ITEMS:
            layout.operator("sdf.add_primitive", text=name, icon=_PRIMITIVE_ICONS[key]).primitive = key
        layout.operator("sdf.add_algebraic", text="Algebraic Surface", icon="FORCE_HARMONIC")
        layout.operator("sdf.add_fractal", text="Mandelbulb", icon="OUTLINER_OB_POINTCLOUD")
        layout.operator("sdf.add_custom", text="Custom GLSL", icon="TEXT")
        layout.separator()
        for key, name, _ in OPERATION_ITEMS:
            op = layout.operator("sdf.add_operation", text=name, icon=_OPERATION_ICONS[key])
            op.operation = key
            if key == "META":
                op.blend = NEW_META_RADIUS


def _add_menu(self, context):
    self.layout.menu(VIEW3D_MT_sdf_add.bl_idname, icon="META_BALL")


def draw_object_settings(layout, obj) -> None:
    """The obj.sdf fields that apply to the object's kind."""
    s = obj.sdf
    col = layout.column()
    col.use_property_split = True
    col.prop(s, "kind")
    if s.kind not in ("NONE", "NODES", "MODIFIER"):  # a node tree's surfaces are its nodes'
        for name in ("color", "specular", "roughness"):
            row = col.row(align=True)
            row.prop(s, name)
            if s.is_property_set(name):
                row.operator("sdf.inherit_color", text="", icon="X").value = name.upper()
            else:
                row.label(text="", icon="LINKED")
    if s.kind == "PRIMITIVE":
        col.prop(s, "primitive")
        p = s.primitive
        if p in ("SPHERE", "TORUS", "CYLINDER", "CAPSULE"):
            col.prop(s, "radius", text="Major Radius" if p == "TORUS" else "Radius")
        if p == "TORUS":
            col.prop(s, "minor_radius")
        if p in ("CYLINDER", "CAPSULE"):
            col.prop(s, "height")
        if p == "BOX":
            col.prop(s, "size")
            col.prop(s, "rounding")
    elif s.kind == "ALGEBRAIC":
        col.prop(s, "polynomial", text="f(x, y, z)")
        col.prop(s, "bound_radius")
        col.prop(s, "mode")
        col.prop(s, "estimator")
        if s.estimator == "TAYLOR":
            col.prop(s, "taylor_lambda")
            col.prop(s, "taylor_r0")
        if s.estimator in ("TAYLOR", "LIPSCHITZ"):
            col.prop(s, "taylor_iterations")
        names = sorted(k for k in obj.keys() if isinstance(obj[k], (int, float)) and not isinstance(obj[k], bool))
        col.label(text="Names: " + (", ".join(names) if names else "none (add custom properties to use names)"),
                  icon="PROPERTIES")
    elif s.kind == "FRACTAL":
        col.prop(s, "fractal")
        col.prop(s, "power")
        col.prop(s, "iterations")
        col.prop(s, "bailout")
    elif s.kind == "CUSTOM":
        col.template_ID(s, "text", new="sdf.new_glsl_text", open="text.open")
        col.prop(s, "lipschitz")
        problems = overlay.problems_of(obj.name)
        for msg in problems:
            col.label(text=msg, icon="ERROR")
        if not problems:
            col.label(text="Defines float sdf(vec3 p), in local coordinates", icon="INFO")
    elif s.kind == "MODIFIER":
        col.prop(s, "modifier")
        field = {"ROUND": ("modifier_amount",), "SHELL": ("modifier_amount",), "MIRROR": ("modifier_axes",),
                 "ELONGATE": ("modifier_size",), "ARRAY": ("modifier_count", "modifier_offset"),
                 "RADIAL": ("modifier_count",),
                 "DISPLACE": ("modifier_amount", "modifier_scale", "modifier_count"),
                 "TWIST": ("modifier_rate", "modifier_axis"), "BEND": ("modifier_rate", "modifier_axis")}[s.modifier]
        labels = {"SHELL": {"modifier_amount": "Thickness"}, "ROUND": {"modifier_amount": "Radius"},
                  "DISPLACE": {"modifier_amount": "Amplitude", "modifier_count": "Octaves"}}.get(s.modifier, {})
        for name in field:
            if name in labels:
                col.prop(s, name, text=labels[name])
            else:
                col.prop(s, name)
        for msg in overlay.problems_of(obj.name):
            col.label(text=msg, icon="ERROR")
    elif s.kind == "NODES":
        col.template_ID(s, "node_tree", new="sdf.new_node_tree")
        for msg in overlay.problems_of(obj.name):
            col.label(text=msg, icon="ERROR")
    elif s.kind == "OPERATION":
        col.prop(s, "operation")
        col.prop(s, "blend", text="Field Radius" if s.operation == "META" else "Blend")
        draw_operands(layout, obj)
    if s.kind in ("PRIMITIVE", "OPERATION"):
        layout.operator("sdf.convert_to_nodes", icon="NODETREE")
    if s.kind != "NONE":
        layout.operator("sdf.convert_to_mesh", icon="MESH_DATA")


def draw_operands(layout, obj) -> None:
    """An operation's operands in their order, each with Move Up / Down."""
    ops = read_scene.operands(obj, obj.children_recursive)
    box = layout.box()
    if not ops:
        box.label(text="No SDF operands: parent SDF objects to this one", icon="ERROR")
        return
    head = box.row()
    head.label(text=f"{len(ops)} operand{'s' if len(ops) != 1 else ''}, in order", icon="SORTALPHA")
    if any(o.sdf.order > 0 for o in ops):
        head.operator("sdf.reset_order", text="", icon="LOOP_BACK")
    for i, o in enumerate(ops):
        row = box.row(align=True)
        cut = obj.sdf.operation == "DIFFERENCE" and i > 0
        row.operator("sdf.select", text=f"{o.name}{'  (cuts)' if cut else ''}", emboss=False,
                     icon="OUTLINER_OB_GROUP_INSTANCE" if read_scene.is_instancer(o) and o.sdf.kind == "NONE"
                     else "OBJECT_DATA").name = o.name
        sub = row.row(align=True)
        sub.enabled = i > 0
        up = sub.operator("sdf.move_operand", text="", icon="TRIA_UP")
        up.name, up.direction = o.name, "UP"
        sub = row.row(align=True)
        sub.enabled = i < len(ops) - 1
        down = sub.operator("sdf.move_operand", text="", icon="TRIA_DOWN")
        down.name, down.direction = o.name, "DOWN"


NOT_SDF_TYPES = ("CAMERA", "LIGHT", "LIGHT_PROBE", "SPEAKER", "LATTICE", "ARMATURE")


class OBJECT_PT_sdf(bpy.types.Panel):
    bl_label = "SDF"
    bl_space_type = "PROPERTIES"
    bl_region_type = "WINDOW"
    bl_context = "object"

    @classmethod
    def poll(cls, context):
        obj = context.object
        # cameras, lamps and the like take no part in the SDF scene
        return obj is not None and (obj.type not in NOT_SDF_TYPES or obj.sdf.kind != "NONE")

    def draw(self, context):
        draw_object_settings(self.layout, context.object)


def _draw_sampling(layout, s, context) -> None:
    col = layout.column(align=True)
    col.prop(s, "samples", text="Render")
    col.prop(s, "viewport_samples", text="Viewport")


def _draw_tracing(layout, s, context) -> None:
    col = layout.column()
    col.prop(s, "step_method")
    col.prop(s, "max_steps")
    col.prop(s, "hit_threshold")
    col.prop(s, "max_distance")


def _draw_tracing_advanced(layout, s, context) -> None:
    col = layout.column()
    col.prop(s, "preview_step_method")
    col.prop(s, "culling")
    col.prop(s, "normal_method")
    col.prop(s, "normal_epsilon")
    col.prop(s, "tile_size")


def _draw_light(layout, s, context) -> None:
    col = layout.column()
    col.prop(s, "shadows")
    col.prop(s, "ambient_occlusion")
    sub = col.column()
    sub.active = s.ambient_occlusion
    sub.prop(s, "ao_distance")
    sub.prop(s, "ao_samples")


def _draw_proxy_header(layout, s, context) -> None:
    layout.prop(s, "mesh_proxy", text="")


def _draw_proxy(layout, s, context) -> None:
    col = layout.column()
    col.active = s.mesh_proxy
    col.prop(s, "proxy_resolution")
    if s.mesh_proxy and context.scene.name in proxy.problems:
        col.label(text=proxy.problems[context.scene.name], icon="ERROR")


def _draw_bake(layout, s, context) -> None:
    layout.operator("sdf.bake", icon="RENDER_STILL")


class _SettingsPanel:
    """One section of scene.sdf. Each is registered twice: in Render
    Properties while the SDF engine is active, and in Scene Properties under
    SDF Rendering while another engine is (the viewport overlay draws under
    any engine)."""
    bl_space_type = "PROPERTIES"
    bl_region_type = "WINDOW"
    section = staticmethod(_draw_sampling)
    header_section = None

    @classmethod
    def poll(cls, context):
        return (context.engine == overlay.ENGINE_ID) == (cls.bl_context == "render")

    def draw_header(self, context):
        if self.header_section is not None:
            self.header_section(self.layout, context.scene.sdf, context)

    def draw(self, context):
        self.layout.use_property_split = True
        self.layout.use_property_decorate = False
        self.section(self.layout, context.scene.sdf, context)


class SCENE_PT_sdf(_SettingsPanel, bpy.types.Panel):
    bl_label = "SDF Rendering"
    bl_context = "scene"

    def draw(self, context):
        self.layout.label(text="With the SDF render engine, these are in Render Properties", icon="INFO")


def _section(name: str, label: str, context_name: str, draw, parent: str = "", closed: bool = False,
             header=None) -> type:
    attrs = dict(bl_label=label, bl_context=context_name, section=staticmethod(draw))
    if header is not None:
        attrs["header_section"] = staticmethod(header)
    if parent:
        attrs["bl_parent_id"] = parent
    if closed:
        attrs["bl_options"] = {"DEFAULT_CLOSED"}
    return type(name, (_SettingsPanel, bpy.types.Panel), attrs)


def _sections(prefix: str, context_name: str, parent: str = "") -> tuple[type, ...]:
    """The settings panels of one properties tab, parents before children."""
    tracing = f"{prefix}_tracing"
    return (
        _section(f"{prefix}_sampling", "Sampling", context_name, _draw_sampling, parent),
        _section(tracing, "Tracing", context_name, _draw_tracing, parent),
        _section(f"{prefix}_tracing_advanced", "Advanced", context_name, _draw_tracing_advanced, tracing,
                 closed=True),
        _section(f"{prefix}_light", "Shadows and Occlusion", context_name, _draw_light, parent),
        _section(f"{prefix}_proxy", "Mesh Proxy", context_name, _draw_proxy, parent, closed=True,
                 header=_draw_proxy_header),
        _section(f"{prefix}_bake", "Bake", context_name, _draw_bake, parent, closed=True),
    )


RENDER_PANELS = _sections("RENDER_PT_sdf", "render")
SCENE_PANELS = _sections("SCENE_PT_sdf", "scene", parent="SCENE_PT_sdf")


class VIEW3D_PT_sdf_overlay(bpy.types.Panel):
    """SDF drawing in the 3D view's Overlays popover."""
    bl_label = "SDF"
    bl_space_type = "VIEW_3D"
    bl_region_type = "HEADER"
    bl_parent_id = "VIEW3D_PT_overlay"

    def draw(self, context):
        s = context.scene.sdf
        col = self.layout.column()
        col.prop(s, "show_in_viewport")
        sub = col.column()
        sub.active = s.show_in_viewport
        sub.prop(s, "viewport_samples")


def _window_state(context):
    area = context.area
    if area is None:
        return None
    for region in area.regions:
        if region.type == "WINDOW":
            return overlay.states().get(region.as_pointer())
    return None


def _header_status(self, context) -> None:
    """The 3D view header says when this view waits on a shader compile."""
    state = _window_state(context)
    if state is not None and state.compiling:
        self.layout.label(text="Compiling SDF shader…", icon="TIME")


class VIEW3D_PT_sdf_tree(bpy.types.Panel):
    bl_label = "SDF Scene"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "SDF"

    def draw(self, context):
        layout = self.layout
        scene = context.scene
        state = _window_state(context)
        box = layout.box()
        if state is None:
            box.label(text="Viewport: not drawn yet", icon="TIME")
        elif state.error:
            for i, line in enumerate(state.error.splitlines()[:6]):
                box.label(text=line, icon="ERROR" if i == 0 else "BLANK1")
        else:
            sch = state.schedule
            done = "converged" if sch.converged else "refining"
            box.label(text=f"Samples {sch.samples_done} / {sch.target_samples} ({done})", icon="RENDER_RESULT")
            box.label(text=f"Last pass {1000 * sch.last_pass_seconds:.0f} ms", icon="TIME")
        layout.prop(scene.sdf, "show_in_viewport")
        tree = overlay.prepare(scene, context.evaluated_depsgraph_get()).tree  # read once per change
        problems: dict[str, list[str]] = {}
        for p in tree.problems:
            problems.setdefault(p.name, []).append(p.message)
        col = layout.column(align=True)
        if not tree.roots:
            col.label(text="No SDF objects: Shift+A > SDF", icon="INFO")

        def row(node, depth: int) -> None:
            kids: list = []
            if isinstance(node, Operation) and node.children and not isinstance(node.children[0], Operation) \
                    and node.children[0].name == node.name:
                node, kids = node.children[0], node.children[1:]  # a leaf with SDF children
            elif isinstance(node, Operation):
                kids = node.children
            line = col.row(align=True)
            line.separator(factor=1.5 * depth)
            if isinstance(node, Primitive):
                icon, label = _PRIMITIVE_ICONS[node.shape], node.name
            elif isinstance(node, Algebraic):
                icon, label = "FORCE_HARMONIC", f"{node.name}  (degree {node.polynomial.degree}, {node.estimator.lower()})"
            elif isinstance(node, Fractal):
                icon, label = "OUTLINER_OB_POINTCLOUD", f"{node.name}  (Mandelbulb, power {node.power:g})"
            elif isinstance(node, Custom):
                icon, label = "TEXT", f"{node.name}  (GLSL in Text '{node.text}')"
            else:
                icon = _OPERATION_ICONS[node.op]
                label = f"{node.name}  ({node.op.lower()}{', blended' if node.blend > 0 else ''})"
            line.operator("sdf.select", text=label, icon=icon, emboss=False).name = node.name
            for msg in problems.get(node.name, ()):
                warn = col.row()
                warn.separator(factor=1.5 * depth + 2)
                warn.label(text=msg, icon="ERROR")
            for k in kids:
                row(k, depth + 1)

        for r in tree.roots:
            row(r, 0)
        drawn = {n.name for n in tree.primitives()} | {r.name for r in tree.roots}
        missing = [p for p in tree.problems if p.name not in drawn]
        if missing:
            col.separator()
            col.label(text="Not drawn:", icon="ERROR")
            for p in missing:
                line = col.row(align=True)
                line.operator("sdf.select", text=p.name, icon="OBJECT_DATA", emboss=False).name = p.name
                col.label(text=p.message, icon="BLANK1")


_classes = (VIEW3D_MT_sdf_add, OBJECT_PT_sdf, *RENDER_PANELS, SCENE_PT_sdf, *SCENE_PANELS,
            VIEW3D_PT_sdf_overlay, VIEW3D_PT_sdf_tree)


def register() -> None:
    for c in _classes:
        bpy.utils.register_class(c)
    bpy.types.VIEW3D_MT_add.append(_add_menu)
    bpy.types.VIEW3D_HT_header.append(_header_status)


def unregister() -> None:
    bpy.types.VIEW3D_HT_header.remove(_header_status)
    bpy.types.VIEW3D_MT_add.remove(_add_menu)
    for c in reversed(_classes):
        bpy.utils.unregister_class(c)
