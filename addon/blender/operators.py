# SPDX-License-Identifier: GPL-3.0-or-later
"""Operators and menu entries."""
from __future__ import annotations

import bpy
from bpy.props import BoolProperty, EnumProperty, FloatProperty, IntProperty, StringProperty
from bpy_extras import object_utils

from ..core.naming import natural_key, reordered
from .bake import BakeError, bake_steps
from .props import OPERATION_ITEMS, PRIMITIVE_ITEMS
from .read_scene import node_parent, operands

# How the carrier empty looks in the viewport, per primitive.
_EMPTY_DISPLAY = {"SPHERE": "SPHERE", "BOX": "CUBE", "TORUS": "CIRCLE", "CYLINDER": "CIRCLE",
                  "CAPSULE": "SINGLE_ARROW", "PLANE": "PLAIN_AXES"}


def _new_empty(context, name: str, display: str, operator=None):
    """A new selected, active empty at the 3D cursor; with ``operator`` (an
    AddObjectHelper) placed by its Align, Location and Rotation."""
    if operator is not None:
        for o in list(context.view_layer.objects.selected):
            o.select_set(False)
        obj = object_utils.object_data_add(context, None, operator=operator, name=name)
        obj.empty_display_type = display
        return obj
    obj = bpy.data.objects.new(name, None)
    obj.empty_display_type = display
    context.collection.objects.link(obj)
    obj.location = context.scene.cursor.location
    for o in list(context.view_layer.objects.selected):
        o.select_set(False)
    obj.select_set(True)
    context.view_layer.objects.active = obj
    return obj


class SDF_OT_add_primitive(object_utils.AddObjectHelper, bpy.types.Operator):
    """Add an empty that draws an SDF primitive at the 3D cursor"""

    bl_idname = "sdf.add_primitive"
    bl_label = "Add SDF Primitive"
    bl_options = {"REGISTER", "UNDO"}

    primitive: EnumProperty(name="Primitive", items=PRIMITIVE_ITEMS, default="SPHERE",
                            description="The shape the new object draws")

    @classmethod
    def poll(cls, context):
        return context.mode == "OBJECT"

    def execute(self, context):
        label = dict((k, n) for k, n, _ in PRIMITIVE_ITEMS)[self.primitive]
        obj = _new_empty(context, f"SDF {label}", _EMPTY_DISPLAY[self.primitive], self)
        obj.sdf.kind = "PRIMITIVE"
        obj.sdf.primitive = self.primitive
        return {"FINISHED"}


class SDF_OT_add_algebraic(object_utils.AddObjectHelper, bpy.types.Operator):
    """Add an empty that draws the zero set of a polynomial at the 3D cursor"""

    bl_idname = "sdf.add_algebraic"
    bl_label = "Add SDF Algebraic Surface"
    bl_options = {"REGISTER", "UNDO"}

    polynomial: StringProperty(name="Polynomial", default="x^2 + y^2 + z^2 - 1",
                               description="Polynomial in local x, y, z; edit it later in the object's SDF panel")

    @classmethod
    def poll(cls, context):
        return context.mode == "OBJECT"

    def execute(self, context):
        obj = _new_empty(context, "SDF Algebraic", "SPHERE", self)
        obj.sdf.kind = "ALGEBRAIC"
        obj.sdf.polynomial = self.polynomial
        obj.empty_display_size = obj.sdf.bound_radius
        return {"FINISHED"}


class SDF_OT_add_fractal(object_utils.AddObjectHelper, bpy.types.Operator):
    """Add an empty that draws the Mandelbulb fractal at the 3D cursor"""

    bl_idname = "sdf.add_fractal"
    bl_label = "Add SDF Mandelbulb"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return context.mode == "OBJECT"

    def execute(self, context):
        obj = _new_empty(context, "SDF Mandelbulb", "SPHERE", self)
        obj.sdf.kind = "FRACTAL"
        obj.sdf.fractal = "MANDELBULB"
        obj.empty_display_size = min(obj.sdf.bailout, 2.0)
        return {"FINISHED"}


# The Text a new Custom GLSL object starts with.
CUSTOM_TEMPLATE = """\
// The distance from p (this object's local coordinates) to your surface.
// Return a bound: never more than the true distance, or set the object's
// Lipschitz value to how much faster than a distance your function grows.
// Helpers and constants may have any name; #define is not supported.

float sdf(vec3 p)
{
    vec3 q = abs(p) - vec3(0.6);
    float box = length(max(q, 0.0)) + min(max(q.x, max(q.y, q.z)), 0.0);
    return max(box, -(length(p) - 0.8));
}
"""


class SDF_OT_add_custom(object_utils.AddObjectHelper, bpy.types.Operator):
    """Add an empty that draws your own GLSL distance function, with a new Text to write it in"""

    bl_idname = "sdf.add_custom"
    bl_label = "Add SDF Custom GLSL"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return context.mode == "OBJECT"

    def execute(self, context):
        obj = _new_empty(context, "SDF Custom", "CUBE", self)
        obj.sdf.kind = "CUSTOM"
        _give_template_text(self, obj)
        return {"FINISHED"}


def _give_template_text(op, obj) -> None:
    """A new Text holding CUSTOM_TEMPLATE, as the object's GLSL."""
    text = bpy.data.texts.new(f"{obj.name}.glsl")
    text.from_string(CUSTOM_TEMPLATE)
    obj.sdf.text = text
    op.report({"INFO"}, f"Edit Text '{text.name}' in a Text Editor; the viewport follows each edit")


class SDF_OT_new_glsl_text(bpy.types.Operator):
    """Make a new Text for this object's GLSL, starting from a distance function that draws"""

    bl_idname = "sdf.new_glsl_text"
    bl_label = "New GLSL Text"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return context.object is not None

    def execute(self, context):
        _give_template_text(self, context.object)
        return {"FINISHED"}


class SDF_OT_inherit_color(bpy.types.Operator):
    """Forget this object's own value: it takes its SDF parent operation's again (or the default)"""

    bl_idname = "sdf.inherit_color"
    bl_label = "Inherit"
    bl_options = {"REGISTER", "UNDO"}

    value: EnumProperty(name="Value", default="COLOR",
                        items=(("COLOR", "Color", "The surface color"), ("SPECULAR", "Specular", "The specular"),
                               ("ROUGHNESS", "Roughness", "The roughness")),
                        description="Which of the object's surface values to inherit again")

    @classmethod
    def poll(cls, context):
        return context.object is not None

    def execute(self, context):
        context.object.sdf.property_unset(self.value.lower())
        context.object.update_tag()  # a change the viewport's per-change cache sees
        from .overlay import tag_redraw

        tag_redraw()
        return {"FINISHED"}


class SDF_OT_add_operation(bpy.types.Operator):
    """Add an SDF set operation at the 3D cursor; selected SDF objects can become its operands"""

    bl_idname = "sdf.add_operation"
    bl_label = "Add SDF Operation"
    bl_options = {"REGISTER", "UNDO"}

    operation: EnumProperty(name="Operation", items=OPERATION_ITEMS, default="UNION",
                            description="How the new object combines its SDF children")
    wrap_selected: BoolProperty(name="Wrap Selected", default=True,
                                description="Make the selected SDF objects operands of the new operation, "
                                            "keeping their world placement (for a Difference, the active "
                                            "object is the shape the others cut)")
    blend: bpy.props.FloatProperty(name="Blend", default=0.0, min=0.0, soft_max=2.0, unit="LENGTH",
                                   description="Blend radius of the new operation (0 = sharp)")

    @classmethod
    def poll(cls, context):
        return context.mode == "OBJECT"

    def execute(self, context):
        picked = [o for o in context.view_layer.objects.selected if o.sdf.kind != "NONE"] if self.wrap_selected else []
        active = context.view_layer.objects.active
        label = dict((k, n) for k, n, _ in OPERATION_ITEMS)[self.operation]
        op = _new_empty(context, f"SDF {label}", "PLAIN_AXES")
        op.sdf.kind = "OPERATION"
        op.sdf.operation = self.operation
        op.sdf.blend = self.blend
        if picked:
            center = sum((o.matrix_world.translation for o in picked), picked[0].matrix_world.translation * 0)
            op.location = center / len(picked)
            context.view_layer.update()
            parent = picked[0].parent
            op.parent = parent if all(o.parent == parent for o in picked) else None
            if op.parent is not None:
                op.matrix_parent_inverse = op.parent.matrix_world.inverted()
            context.view_layer.update()
            for o in picked:
                world = o.matrix_world.copy()
                o.parent = op
                o.matrix_parent_inverse = op.matrix_world.inverted()
                o.matrix_world = world
            if self.operation == "DIFFERENCE" and active in picked:
                # the active object is the base shape: first, the others in the Outliner's order
                rest = sorted((o for o in picked if o != active), key=lambda o: natural_key(o.name))
                for i, o in enumerate([active, *rest]):
                    o.sdf.order = i + 1
        return {"FINISHED"}


class SDF_OT_move_operand(bpy.types.Operator):
    """Move this operand up or down among its operation's operands (for a Difference, the first is the shape the others cut)"""

    bl_idname = "sdf.move_operand"
    bl_label = "Move SDF Operand"
    bl_options = {"REGISTER", "UNDO"}

    name: StringProperty(name="Object", description="Name of the operand to move")
    direction: EnumProperty(name="Direction", items=(("UP", "Up", "One place earlier"),
                                                     ("DOWN", "Down", "One place later")),
                            description="Which way to move the operand")

    def execute(self, context):
        obj = bpy.data.objects.get(self.name)
        parent = node_parent(obj) if obj is not None else None
        if parent is None:
            self.report({"ERROR"}, f"'{self.name}' is no operand of an SDF operation")
            return {"CANCELLED"}
        siblings = operands(parent, parent.children_recursive)
        names = reordered([o.name for o in siblings], [o.name for o in siblings].index(obj.name),
                          -1 if self.direction == "UP" else 1)
        for i, name in enumerate(names):  # every operand gets its place: later ones cannot jump ahead
            bpy.data.objects[name].sdf.order = i + 1
        return {"FINISHED"}


class SDF_OT_reset_order(bpy.types.Operator):
    """Forget the operands' positions: they follow the Outliner's order of their names again"""

    bl_idname = "sdf.reset_order"
    bl_label = "Reset Operand Order"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return context.object is not None and context.object.sdf.kind == "OPERATION"

    def execute(self, context):
        for o in operands(context.object, context.object.children_recursive):
            o.sdf.order = 0
        return {"FINISHED"}


class SDF_OT_select(bpy.types.Operator):
    """Select this object and make it active"""

    bl_idname = "sdf.select"
    bl_label = "Select SDF Object"
    bl_options = {"REGISTER", "UNDO"}

    name: StringProperty(name="Object", description="Name of the object to select")

    def execute(self, context):
        obj = context.scene.objects.get(self.name)
        if obj is None:
            self.report({"ERROR"}, f"No object named '{self.name}' in this scene")
            return {"CANCELLED"}
        for o in list(context.view_layer.objects.selected):
            o.select_set(False)
        obj.select_set(True)
        context.view_layer.objects.active = obj
        return {"FINISHED"}


class SDF_OT_select_pick(bpy.types.Operator):
    """Select the SDF object whose surface is under the mouse; a click elsewhere selects as usual"""

    bl_idname = "sdf.select_pick"
    bl_label = "Select SDF Surface"
    bl_options = {"REGISTER", "UNDO"}

    extend: BoolProperty(name="Extend", default=False, options={"SKIP_SAVE"},
                         description="Toggle the object in the selection instead of selecting it alone")

    @classmethod
    def poll(cls, context) -> bool:
        return (context.area is not None and context.area.type == "VIEW_3D" and context.mode == "OBJECT"
                and context.region_data is not None)

    def invoke(self, context, event):
        from . import pick

        region, rv3d = context.region, context.region_data
        try:
            name = pick.pick(context.scene, rv3d.view_matrix, rv3d.window_matrix, region.width, region.height,
                             event.mouse_region_x, event.mouse_region_y)
        except Exception as exc:  # a shader that fails here fails in the overlay too, which reports it
            print(f"SDF: selecting by surface failed: {exc}")
            return {"PASS_THROUGH"}
        obj = bpy.data.objects.get(name) if name is not None else None
        if obj is None or not pick.select_object(context.view_layer, obj, self.extend):
            return {"PASS_THROUGH"}  # Blender's own click select takes it
        if obj.sdf.kind == "NODES" and obj.sdf.node_tree is not None:
            # the node whose part it is, selected in the tree (the node editor shows it)
            try:
                node = pick.pick_node(context.scene, obj, rv3d.view_matrix, rv3d.window_matrix, region.width,
                                      region.height, event.mouse_region_x, event.mouse_region_y)
            except Exception as exc:
                print(f"SDF: selecting the node failed: {exc}")
                node = None
            if node is not None:
                pick.select_node(obj.sdf.node_tree, node)
        return {"FINISHED"}


def modal_bake(context, invoked: bool) -> bool:
    """Whether Bake SDF Frame runs modally, a tile per timer event: when a
    user started it (through its file browser) in a window of an interactive
    Blender. A script's call bakes at once and has the file when it returns,
    as ``bpy.ops.render.render()`` does; background Blender has no events."""
    return invoked and context.window is not None and not bpy.app.background


class SDF_OT_bake(bpy.types.Operator):
    """Sphere-trace the scene camera's view of the SDF scene and save it as EXR (all passes) or PNG"""

    bl_idname = "sdf.bake"
    bl_label = "Bake SDF Frame"
    bl_options = {"REGISTER"}

    filepath: StringProperty(name="File Path", subtype="FILE_PATH",
                             description="Where to write the frame: .exr keeps color, depth, normal and step "
                                         "passes as float; .png is 8-bit through the scene's color management")
    filter_glob: StringProperty(default="*.exr;*.png", options={"HIDDEN"})
    samples: IntProperty(name="Samples", default=0, min=0, soft_max=64,
                         description="Anti-aliasing rays per pixel; 0 uses the scene's SDF setting")
    invoked: BoolProperty(options={"HIDDEN", "SKIP_SAVE"},
                          description="Started from the interface, so the bake runs a tile at a time with Esc")

    def invoke(self, context, event):
        self.invoked = True
        if not self.filepath:
            self.filepath = bpy.path.ensure_ext(bpy.path.display_name_sanitize(context.scene.name) or "sdf", ".exr")
        context.window_manager.fileselect_add(self)
        return {"RUNNING_MODAL"}

    def execute(self, context):
        if not self.filepath:
            self.report({"ERROR"}, "Bake SDF Frame: choose an output file")
            return {"CANCELLED"}
        modal = modal_bake(context, self.invoked)
        self._steps = bake_steps(context.scene, self.filepath, samples=self.samples or None, private=modal)
        self._done = self._total = 0
        if not modal:  # a script or the command line: bake at once
            while self._advance(context) == "RUNNING":
                pass
            return self._ended
        # in the UI: a tile per timer event, so Blender keeps drawing; Esc cancels
        if self._advance(context) != "RUNNING":
            return self._ended
        wm = context.window_manager
        wm.progress_begin(0, self._total)
        self._timer = wm.event_timer_add(0.001, window=context.window)
        wm.modal_handler_add(self)
        return {"RUNNING_MODAL"}

    def modal(self, context, event):
        if event.type == "ESC":
            self._steps.close()  # nothing is written before the last tile
            self._end_modal(context)
            self.report({"WARNING"}, f"Bake SDF Frame: cancelled after {self._done} of {self._total} tiles; "
                                     "nothing was written")
            return {"CANCELLED"}
        if event.type != "TIMER" or getattr(event, "timer", None) not in (None, self._timer):
            return {"PASS_THROUGH"}
        if self._advance(context) == "RUNNING":
            context.window_manager.progress_update(self._done)
            if context.workspace is not None:
                context.workspace.status_text_set(f"Baking SDF frame: tile {self._done} of {self._total} "
                                                  "(Esc to cancel)")
            return {"PASS_THROUGH"}
        self._end_modal(context)
        return self._ended

    def _advance(self, context) -> str:
        """Draw the next tile: 'RUNNING' while tiles are left, else 'ENDED'
        with self._ended the operator's result, reported."""
        try:
            self._done, self._total = next(self._steps)
            return "RUNNING"
        except StopIteration as finished:
            res = finished.value
        except BakeError as exc:
            self.report({"ERROR"}, f"Bake SDF Frame: {exc}")
            self._ended = {"CANCELLED"}
            return "ENDED"
        for p in res.problems:
            self.report({"WARNING"}, str(p))
        self.report({"INFO"}, f"Baked {res.paths[0]} ({res.width}x{res.height}, {res.seconds:.2f} s)")
        self._ended = {"FINISHED"}
        return "ENDED"

    def _end_modal(self, context) -> None:
        wm = context.window_manager
        wm.event_timer_remove(self._timer)
        wm.progress_end()
        if context.workspace is not None:
            context.workspace.status_text_set(None)


def _render_menu(self, context):
    self.layout.separator()
    self.layout.operator(SDF_OT_bake.bl_idname, icon="RENDER_STILL")


def new_node_tree(name: str = "SDF Nodes"):
    """A new SDF node tree holding a sphere linked into the output, the
    start every tree needs."""
    tree = bpy.data.node_groups.new(name, "SDFNodeTree")
    out = tree.nodes.new("SDFNodeOutput")
    out.location = (200.0, 0.0)
    sphere = tree.nodes.new("SDFNodeSphere")
    sphere.location = (-100.0, 0.0)
    tree.links.new(sphere.outputs[0], out.inputs[0])
    return tree


class SDF_OT_new_node_tree(bpy.types.Operator):
    """Make a new SDF node tree (a sphere linked into its output) for this object to draw"""

    bl_idname = "sdf.new_node_tree"
    bl_label = "New SDF Node Tree"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return context.object is not None

    def execute(self, context):
        obj = context.object
        obj.sdf.kind = "NODES"
        obj.sdf.node_tree = new_node_tree()
        return {"FINISHED"}


class SDF_OT_convert_to_nodes(bpy.types.Operator):
    """Convert the active SDF object and its SDF children into a node tree drawn by a new object in its place; the objects are kept in an excluded collection"""

    bl_idname = "sdf.convert_to_nodes"
    bl_label = "Convert to SDF Nodes"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        obj = context.object
        return context.mode == "OBJECT" and obj is not None and obj.sdf.kind in ("PRIMITIVE", "OPERATION")

    def execute(self, context):
        from .convert_nodes import ConvertError, convert

        try:
            tree, drawer = convert(context.object, context.scene)
        except ConvertError as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        for o in list(context.view_layer.objects.selected):
            o.select_set(False)
        drawer.select_set(True)
        context.view_layer.objects.active = drawer
        self.report({"INFO"}, f"'{drawer.name}' draws node tree '{tree.name}'; the objects are in an excluded "
                              "collection")
        return {"FINISHED"}


class SDF_OT_convert_to_mesh(bpy.types.Operator):
    """Mesh the active SDF object's tree (or, with none active, the whole SDF scene) into a new mesh object with the SDF colors as a color attribute; the SDF objects stay"""

    bl_idname = "sdf.convert_to_mesh"
    bl_label = "Convert SDF to Mesh"
    bl_options = {"REGISTER", "UNDO"}

    target: EnumProperty(name="Mesh", items=(
        ("ACTIVE", "Active Tree", "The tree of the active SDF object: its top SDF object, or the node-tree object"),
        ("SCENE", "Whole Scene", "Every SDF object that renders")), default="ACTIVE",
        description="What to mesh")
    size_mode: EnumProperty(name="Size", items=(
        ("RESOLUTION", "Resolution", "Cells along the longest side of the bounds"),
        ("VOXEL", "Voxel Size", "The grid's spacing in scene units")), default="RESOLUTION",
        description="How the grid's spacing is given")
    resolution: IntProperty(name="Resolution", default=128, min=8, soft_max=512, max=2048,
                            description="Cells along the longest side of the meshed shapes' bounds")
    voxel_size: FloatProperty(name="Voxel Size", default=0.05, min=1e-5, soft_min=0.001, subtype="DISTANCE",
                              description="Spacing of the grid the surface is found on")
    adaptivity: FloatProperty(name="Adaptivity", default=0.0, min=0.0, max=1.0, subtype="FACTOR",
                              description="Fewer triangles on flat areas: at 1 the surface may move by up to half a "
                                          "voxel; creases keep their vertices")
    smooth: BoolProperty(name="Shade Smooth", default=False,
                         description="Smooth shading (flat keeps the sharp edges the mesher finds crisp)")

    @classmethod
    def poll(cls, context):
        return context.mode == "OBJECT"

    def invoke(self, context, event):
        from .meshing import root_name

        if root_name(context.object) is None:
            self.target = "SCENE"
        return self.execute(context)

    def execute(self, context):
        from .meshing import MeshingError, mesh_object, mesh_scene, root_name

        name = root_name(context.object) if self.target == "ACTIVE" else None
        if self.target == "ACTIVE" and name is None:
            self.report({"ERROR"}, "Convert SDF to Mesh: the active object is not an SDF object (choose Whole Scene)")
            return {"CANCELLED"}
        wm = context.window_manager
        stages = ["bricks", "sampling", "surface", "placing", "merging", "coloring"]
        wm.progress_begin(0, len(stages))

        def progress(stage: str) -> None:
            wm.progress_update(next((i for i, s in enumerate(stages) if s in stage), 0))

        try:
            mesh = mesh_scene(context.scene, voxel=self.voxel_size if self.size_mode == "VOXEL" else None,
                              resolution=self.resolution if self.size_mode == "RESOLUTION" else None,
                              object_name=name, progress=progress, adaptivity=self.adaptivity)
        except MeshingError as exc:
            self.report({"ERROR"}, f"Convert SDF to Mesh: {exc}")
            return {"CANCELLED"}
        finally:
            wm.progress_end()
        if len(mesh.triangles) == 0:
            self.report({"ERROR"}, f"Convert SDF to Mesh: no surface at voxel size {mesh.stats['voxel']:g}; use a "
                                   "finer grid")
            return {"CANCELLED"}
        obj = mesh_object(mesh, f"{name or context.scene.name} Mesh", context.collection, self.smooth)
        for o in list(context.view_layer.objects.selected):
            o.select_set(False)
        obj.select_set(True)
        context.view_layer.objects.active = obj
        for line in mesh.warnings():
            self.report({"WARNING"}, line)
        merged = mesh.stats.get("triangles_before_adaptivity")
        self.report({"INFO"}, f"'{obj.name}': {len(mesh.triangles)} triangles at voxel size {mesh.stats['voxel']:g}"
                              + (f" (merged from {merged})" if merged else ""))
        return {"FINISHED"}


def _object_convert_menu(self, context):
    self.layout.operator(SDF_OT_convert_to_mesh.bl_idname, icon="MESH_DATA")


def _node_menu(self, context):
    if getattr(context.space_data, "tree_type", "") == "SDFNodeTree":
        self.layout.separator()
        self.layout.operator(SDF_OT_convert_to_mesh.bl_idname, icon="MESH_DATA")


_classes = (SDF_OT_new_glsl_text, SDF_OT_convert_to_mesh, SDF_OT_convert_to_nodes, SDF_OT_new_node_tree, SDF_OT_bake, SDF_OT_add_primitive, SDF_OT_add_algebraic, SDF_OT_add_fractal, SDF_OT_add_custom,
            SDF_OT_add_operation, SDF_OT_inherit_color, SDF_OT_move_operand, SDF_OT_reset_order, SDF_OT_select,
            SDF_OT_select_pick)

# Click and Shift+click on an SDF surface in the 3D view (before Blender's own select, which
# sees only the empties)
_keymap_items: list = []


def _register_keymap() -> None:
    keyconfig = bpy.context.window_manager.keyconfigs.addon
    if keyconfig is None:  # background mode: no key configurations
        return
    km = keyconfig.keymaps.new(name="3D View", space_type="VIEW_3D")
    for shift in (False, True):
        item = km.keymap_items.new(SDF_OT_select_pick.bl_idname, "LEFTMOUSE", "CLICK", shift=shift)
        item.properties.extend = shift
        _keymap_items.append((km, item))


def register() -> None:
    for c in _classes:
        bpy.utils.register_class(c)
    bpy.types.TOPBAR_MT_render.append(_render_menu)
    bpy.types.VIEW3D_MT_object_convert.append(_object_convert_menu)
    bpy.types.NODE_MT_node.append(_node_menu)
    _register_keymap()


def unregister() -> None:
    for km, item in _keymap_items:
        km.keymap_items.remove(item)
    _keymap_items.clear()
    bpy.types.NODE_MT_node.remove(_node_menu)
    bpy.types.VIEW3D_MT_object_convert.remove(_object_convert_menu)
    bpy.types.TOPBAR_MT_render.remove(_render_menu)
    for c in reversed(_classes):
        bpy.utils.unregister_class(c)
