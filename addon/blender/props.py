# SPDX-License-Identifier: GPL-3.0-or-later
"""Property groups: ``obj.sdf`` (what an object contributes to the SDF scene)
and ``scene.sdf`` (how the scene is traced)."""
from __future__ import annotations

import bpy
from bpy.props import (BoolProperty, BoolVectorProperty, EnumProperty, FloatProperty, FloatVectorProperty, IntProperty,
                       PointerProperty, StringProperty)

from ..core.codegen import DEFAULT_STEP_METHOD
from ..core.ir import DEFAULT_ALBEDO, DEFAULT_ROUGHNESS, DEFAULT_SPECULAR
from ..core.normals import DEFAULT_NORMAL_EPSILON, DEFAULT_NORMAL_METHOD


def _redraw(self, context) -> None:
    """Redraw 3D views so the overlay picks up the edit at once."""
    from .overlay import tag_redraw

    tag_redraw()


def _shape_changed(self, context) -> None:
    """Redraw, and size the empty that shows a primitive to the primitive."""
    obj = self.id_data
    if isinstance(obj, bpy.types.Object) and obj.type == "EMPTY" and self.kind == "PRIMITIVE":
        extent = {"SPHERE": self.radius, "BOX": max(self.size), "TORUS": self.radius + self.minor_radius,
                  "CYLINDER": max(self.radius, 0.5 * self.height),
                  "CAPSULE": max(self.radius, 0.5 * self.height)}.get(self.primitive)
        if extent is not None and extent > 0.0 and obj.empty_display_size != extent:
            obj.empty_display_size = extent
    _redraw(self, context)


KIND_ITEMS = (
    ("NONE", "None", "The object is not part of the SDF scene"),
    ("PRIMITIVE", "Primitive", "An exact distance function placed by this object's transform"),
    ("OPERATION", "Operation", "A set operation over this object's SDF children, in the Outliner's order "
                              "unless reordered in its panel"),
    ("ALGEBRAIC", "Algebraic", "The zero set of a polynomial in local x, y, z, inside a bound sphere"),
    ("FRACTAL", "Fractal", "A fractal solid (the Mandelbulb) in this object's local coordinates"),
    ("CUSTOM", "Custom GLSL", "Your own distance function: a Text that defines float sdf(vec3 p) in this "
                              "object's local coordinates"),
    ("NODES", "Nodes", "An SDF node tree, placed at this object's transform; many objects may draw one tree"),
    ("MODIFIER", "Modifier", "A modifier (round, shell, mirror, elongate, array) applied to this object's SDF "
                             "children, in this object's local frame"),
)

MODIFIER_ITEMS = (
    ("ROUND", "Round", "Grow the shapes by a radius, rounding their edges"),
    ("SHELL", "Shell", "A hollow wall around the shapes' surface"),
    ("MIRROR", "Mirror", "Mirror the positive side of each chosen local axis onto the negative side"),
    ("ELONGATE", "Elongate", "Stretch the shapes from this object's origin"),
    ("ARRAY", "Array", "Copies of the shapes along an offset"),
    ("RADIAL", "Radial Array", "Copies of the shapes around this object's local Z axis"),
    ("DISPLACE", "Displace", "Roughen the shapes' surface with noise"),
    ("TWIST", "Twist", "Twist the shapes about a local axis"),
    ("BEND", "Bend", "Bend the shapes about a local axis, at a rate along the next axis"),
)


def _is_sdf_tree(self, tree) -> bool:
    return tree.bl_idname == "SDFNodeTree"

FRACTAL_ITEMS = (
    ("MANDELBULB", "Mandelbulb", "The power-n Mandelbulb: z -> z^n + c with the triplex power, c the local point"),
)

MODE_ITEMS = (
    ("SURFACE", "Surface", "Draw the two-sided zero set f = 0"),
    ("SOLID", "Solid", "Treat f < 0 as inside, clipped to the bound sphere, so the object works as a CSG operand"),
)

ESTIMATOR_ITEMS = (
    ("EXACT", "Exact (Default)", "Exact coefficients of f along the ray, re-centered inside the bound sphere, "
                                 "and guaranteed root isolation: never steps past the first root"),
    ("LIPSCHITZ", "Lipschitz", "A Lipschitz fixed-point step on exact re-centered ray coefficients, always "
                               "safe"),
    ("TAYLOR", "Taylor (Paper)", "The published Taylor estimate, with its divisions by the point's coordinates, "
                                 "which can overshoot"),
    ("QUADRATIC", "Quadratic", "Second-order estimate from value, gradient and Hessian at the point; can overshoot"),
    ("LINEAR", "Linear", "|f| / |grad f|, the first-order estimate; can overshoot"),
)

PRIMITIVE_ITEMS = (
    ("SPHERE", "Sphere", "Sphere of the given radius around the object's origin"),
    ("BOX", "Box", "Box with the given half extents along local X, Y, Z, optionally with rounded edges"),
    ("TORUS", "Torus", "Ring in the local XY plane around local Z"),
    ("CYLINDER", "Cylinder", "Capped cylinder along local Z, centered on the origin"),
    ("CAPSULE", "Capsule", "Cylinder with hemispherical caps along local Z, centered on the origin"),
    ("PLANE", "Plane", "Infinite ground: everything below the local XY plane is solid; local +Z points out"),
)

OPERATION_ITEMS = (
    ("UNION", "Union", "Everything inside any operand"),
    ("INTERSECTION", "Intersection", "Only what is inside every operand"),
    ("DIFFERENCE", "Difference", "The first operand minus all the others"),
    ("META", "Meta", "A meta-surface: the operands summed as fields, metaball style, so that nearby ones "
                     "flow together; Blend is the field radius"),
)


# the field radius a Meta starts with (Shift+A, or switching an operation
# to Meta while its blend is 0, which would make it a plain union)
NEW_META_RADIUS = 0.5


def _operation_changed(self, context) -> None:
    if self.operation == "META" and self.blend == 0.0:
        self.blend = NEW_META_RADIUS
    _redraw(self, context)


class SDF_PG_object(bpy.types.PropertyGroup):
    """What one object contributes to the SDF scene."""

    kind: EnumProperty(name="SDF Kind", update=_redraw, items=KIND_ITEMS, default="NONE",
                       description="Whether and how this object takes part in the SDF scene")
    primitive: EnumProperty(name="Primitive", update=_shape_changed, items=PRIMITIVE_ITEMS, default="SPHERE",
                            description="The shape this object draws")
    operation: EnumProperty(name="Operation", update=_operation_changed, items=OPERATION_ITEMS, default="UNION",
                            description="How this object combines its SDF children")
    blend: FloatProperty(name="Blend", update=_redraw, default=0.0, min=0.0, soft_max=2.0, subtype="DISTANCE", unit="LENGTH",
                         description="Blend radius in world units: 0 gives a sharp crease, larger values a "
                                     "smooth fillet of about this width (for Meta, how far each operand's "
                                     "field reaches)")
    radius: FloatProperty(name="Radius", update=_shape_changed, default=1.0, min=0.0, soft_max=10.0, subtype="DISTANCE", unit="LENGTH",
                          description="Sphere radius; major radius of a torus (its ring); radius of a cylinder or capsule "
                                      "(local units, scaled by the object's transform)")
    size: FloatVectorProperty(name="Half Size", update=_shape_changed, size=3, default=(1.0, 1.0, 1.0), min=0.0,
                              soft_max=10.0, subtype="XYZ_LENGTH", unit="LENGTH",
                              description="Half extents of the box along local X, Y and Z")
    rounding: FloatProperty(name="Rounding", update=_redraw, default=0.0, min=0.0, soft_max=1.0, subtype="DISTANCE", unit="LENGTH",
                            description="Radius of the box's rounded edges; the outer size stays the same")
    minor_radius: FloatProperty(name="Minor Radius", update=_shape_changed, default=0.25, min=0.0, soft_max=5.0,
                                subtype="DISTANCE", unit="LENGTH",
                                description="Radius of the torus tube")
    polynomial: StringProperty(name="Polynomial", update=_redraw, default="x^2 + y^2 + z^2 - 1",
                               description="Polynomial in local x, y, z: numbers, + - * ^ (whole powers), "
                                           "parentheses, and names of this object's custom properties, e.g. "
                                           "(x^2+y^2+z^2)(K1 x^2 + K2 y^2) - 2z(x^2+y^2)")
    bound_radius: FloatProperty(name="Bound Radius", update=_redraw, default=2.0, min=1e-4, soft_max=100.0,
                                subtype="DISTANCE", unit="LENGTH",
                                description="The surface is drawn inside this sphere around the object's origin "
                                            "(local units); algebraic surfaces are usually unbounded")
    mode: EnumProperty(name="Mode", update=_redraw, items=MODE_ITEMS, default="SURFACE",
                       description="Two-sided surface, or a solid usable in CSG operations")
    estimator: EnumProperty(name="Estimator", update=_redraw, items=ESTIMATOR_ITEMS, default="EXACT",
                            description="How the tracer finds the surface along each ray")
    taylor_lambda: FloatProperty(name="Relaxation", update=_redraw, default=0.5, min=0.01, max=1.0,
                                 description="Relaxation lambda of the Taylor fixed-point iteration")
    taylor_r0: FloatProperty(name="Start Radius", update=_redraw, default=0.0, min=0.0, soft_max=10.0, subtype="DISTANCE", unit="LENGTH",
                             description="Start radius r0 of the Taylor iteration; 0 starts from the linear "
                                         "estimate |f| / |grad f|")
    taylor_iterations: IntProperty(name="Iterations", update=_redraw, default=4, min=1, soft_max=32,
                                   description="Fixed-point iterations per step (Taylor and Lipschitz estimators)")
    color: FloatVectorProperty(name="Color", update=_redraw, size=3, subtype="COLOR", default=DEFAULT_ALBEDO,
                               min=0.0, max=1.0,
                               description="Surface color (albedo), taken from the SDF parent operation, or the "
                                           "clay default, until you set it")
    specular: FloatProperty(name="Specular", update=_redraw, default=DEFAULT_SPECULAR, min=0.0, max=1.0,
                            subtype="FACTOR",
                            description="Strength of the glossy reflection as the Principled BSDF's IOR Level (0 "
                                        "matte, 0.5 plastic), taken from the SDF parent operation until you set it")
    roughness: FloatProperty(name="Roughness", update=_redraw, default=DEFAULT_ROUGHNESS, min=0.0, max=1.0,
                             subtype="FACTOR",
                             description="How blurred the glossy reflection is (0 mirror-like, 1 broad), taken from "
                                         "the SDF parent operation until you set it")
    fractal: EnumProperty(name="Fractal", update=_redraw, items=FRACTAL_ITEMS, default="MANDELBULB",
                          description="Which fractal this object draws")
    power: FloatProperty(name="Power", update=_redraw, default=8.0, min=2.0, soft_max=16.0,
                         description="The exponent n of z -> z^n + c; 8 gives the classic bulb")
    iterations: IntProperty(name="Iterations", update=_redraw, default=12, min=1, max=256, soft_max=32,
                            description="Iterations of z -> z^n + c per distance evaluation: more show finer "
                                        "detail and cost proportionally more time")
    bailout: FloatProperty(name="Bailout", update=_redraw, default=2.0, min=1.0, soft_max=8.0, subtype="DISTANCE", unit="LENGTH",
                           description="An orbit that passes this radius has escaped; the solid lies within "
                                       "min(Bailout, 2) of the object's origin (local units)")
    text: PointerProperty(name="Text", type=bpy.types.Text, update=_redraw,
                          description="The Text holding your GLSL, which defines float sdf(vec3 p), the distance "
                                      "to your surface in this object's local coordinates (helpers allowed, no "
                                      "#define)")
    lipschitz: FloatProperty(name="Lipschitz", update=_redraw, default=1.0, min=1e-3, soft_max=100.0,
                             description="A bound on the length of sdf()'s gradient, which its value is divided by "
                                         "so that tracing never steps through the surface (1 for a true distance)")
    height: FloatProperty(name="Height", update=_shape_changed, default=2.0, min=0.0, soft_max=20.0, subtype="DISTANCE", unit="LENGTH",
                          description="Full height along local Z (for a capsule, tip to tip including the caps)")
    modifier: EnumProperty(name="Modifier", update=_redraw, items=MODIFIER_ITEMS, default="ROUND",
                           description="What the modifier does to this object's SDF children")
    modifier_amount: FloatProperty(name="Amount", update=_redraw, default=0.1, min=0.0, soft_max=1.0, subtype="DISTANCE", unit="LENGTH",
                                   description="How far Round grows the surface, Shell's wall thickness, or "
                                               "Displace's noise amplitude (local units)")
    modifier_axes: BoolVectorProperty(name="Axes", update=_redraw, size=3, default=(True, False, False),
                                      subtype="XYZ", description="The local axes mirrored across")
    modifier_size: FloatVectorProperty(name="Length", update=_redraw, size=3, default=(0.5, 0.0, 0.0), min=0.0,
                                       soft_max=5.0, subtype="XYZ", unit="LENGTH",
                                       description="How far each half is pushed out along each local axis")
    modifier_count: IntProperty(name="Count", update=_redraw, default=3, min=1, max=10000, soft_max=100,
                                description="How many copies an array makes (the first where the shapes are), or "
                                            "Displace's noise octaves (1 to 16)")
    modifier_rate: FloatProperty(name="Rate", update=_redraw, default=1.0, soft_min=-10.0, soft_max=10.0,
                                 description="Twist and Bend: how far space turns per local unit, in radians; the "
                                             "field is divided by a factor that grows with it and the shapes' "
                                             "extent")
    modifier_axis: EnumProperty(name="Axis", update=_redraw, default="Z",
                                items=(("X", "X", "The local X axis"), ("Y", "Y", "The local Y axis"),
                                       ("Z", "Z", "The local Z axis")),
                                description="Twist and Bend: the local axis space turns about")
    modifier_scale: FloatProperty(name="Scale", update=_redraw, default=4.0, min=0.0, soft_max=50.0,
                                  description="Displace: frequency of the noise's first octave, in waves per "
                                              "local unit")
    modifier_offset: FloatVectorProperty(name="Offset", update=_redraw, size=3, default=(2.0, 0.0, 0.0),
                                         subtype="TRANSLATION", unit="LENGTH",
                                         description="From one copy to the next, in local units")
    node_tree: PointerProperty(name="Node Tree", type=bpy.types.NodeTree, poll=_is_sdf_tree, update=_redraw,
                               description="The SDF node tree this object draws, at its own transform")
    order: IntProperty(name="Operand Order", update=_redraw, default=0, min=0,
                       description="Position among its operation's operands, set by moving it up or down in the "
                                   "operation's panel; 0 keeps the Outliner's order, after any operands that "
                                   "have a position")


STEP_METHOD_ITEMS = [
    ("SPHERE", "Sphere", "Sphere tracing: each step is the distance bound, the slowest where "
                         "rays graze surfaces"),
    ("RELAXED", "Relaxed", "Over-relaxed steps of 1.6 times the bound, falling back to plain steps once one "
                           "overshoots"),
    ("ACCELERATED", "Accelerated", "Steps sized from the slope of the last two distances, as long as a plane "
                                   "at that slope allows (the default)"),
]


NORMAL_METHOD_ITEMS = [
    ("FORWARD", "Forward", "One-sided differences along the axes: 4 samples, error of first order in the radius"),
    ("CENTRAL", "Central", "Symmetric differences along the axes: 6 samples, error of second order"),
    ("TETRAHEDRON", "Tetrahedron", "Alternate corners of a cube: 4 samples, as cheap as Forward and more even "
                                   "(the default)"),
    ("OCTAHEDRON", "Octahedron", "An octahedron: the same six samples as Central"),
    ("CUBE", "Cube", "The corners of a cube: 8 samples, second order"),
    ("ICOSAHEDRON", "Icosahedron", "The corners of an icosahedron: 12 samples, fourth order (the most accurate "
                                   "on curved surfaces for its cost)"),
    ("DODECAHEDRON", "Dodecahedron", "The corners of a dodecahedron: 20 samples, fourth order"),
]


def _proxy_toggled(settings, context) -> None:
    from . import proxy

    proxy.on_toggle(settings, context)


class SDF_PG_scene(bpy.types.PropertyGroup):
    """How the scene's SDF objects are traced and baked."""

    culling: BoolProperty(
        name="Culling", update=_redraw, default=False,
        description="Skip far groups of large unions (16 or more operands) by their bounding spheres, "
                    "with the same image (faster on some GPUs, slower on others)")
    max_steps: IntProperty(name="Step Budget", update=_redraw, default=256, min=1, soft_max=2048,
                           description="Most distance evaluations per ray; a ray that runs out close to a surface "
                                       "ends there, others are misses")
    step_method: EnumProperty(
        name="Step Method", update=_redraw, items=STEP_METHOD_ITEMS, default=DEFAULT_STEP_METHOD,
        description="How far each tracing step goes; no method lets a ray pass the first surface "
                    "(scenes with algebraic surfaces always use Sphere)")
    preview_step_method: EnumProperty(
        name="Preview Steps", update=_redraw, default="SAME",
        items=[("SAME", "Same", "The Step Method of the full-quality passes")] + STEP_METHOD_ITEMS,
        description="Step method of the viewport's quick first pass after a change, which takes "
                    "at most 96 steps (later passes use Step Method)")
    hit_threshold: FloatProperty(name="Hit Threshold", update=_redraw, default=0.25, min=1e-4, soft_max=2.0, precision=3,
                                 description="A ray hits when the distance bound falls below this fraction of "
                                             "the pixel's footprint at that depth, so far surfaces cost no more "
                                             "steps and near ones stay sharp")
    max_distance: FloatProperty(name="Max Distance", update=_redraw, default=1000.0, min=1e-3, soft_max=10000.0,
                                subtype="DISTANCE", unit="LENGTH",
                                description="Rays that travel farther than this show the background")
    samples: IntProperty(name="Samples", update=_redraw, default=16, min=1, soft_max=64,
                         description="Anti-aliasing rays per pixel for baked color: the pixel center, then "
                                     "pairs mirrored about it (depth, normal and step passes always use the "
                                     "pixel-center ray)")
    shadows: BoolProperty(name="Shadows", update=_redraw, default=True,
                          description="Every lamp with Cast Shadow on casts shadows, soft as its size or Angle "
                                      "makes them as samples accumulate")
    ambient_occlusion: BoolProperty(
        name="Ambient Occlusion", update=_redraw, default=False,
        description="Darken the World's light where nearby surfaces hide it, refining as "
                    "samples accumulate")
    ao_distance: FloatProperty(
        name="AO Distance", update=_redraw, default=1.0, min=1e-3, soft_max=20.0, subtype="DISTANCE", unit="LENGTH",
        description="How far ambient-occlusion rays look for surfaces (world units): nearer ones darken, "
                    "farther ones do not")
    ao_samples: IntProperty(
        name="AO Samples", update=_redraw, default=4, min=1, max=64,
        description="Ambient-occlusion rays per shaded sample; more converge with fewer anti-aliasing "
                    "samples and cost proportionally more time")
    normal_method: EnumProperty(
        name="Normal Stencil", update=_redraw, items=NORMAL_METHOD_ITEMS, default=DEFAULT_NORMAL_METHOD,
        description="Where the distance is sampled around a hit to estimate the surface normal; "
                    "more samples cost more time per shaded pixel")
    normal_epsilon: FloatProperty(
        name="Normal Radius", update=_redraw, default=DEFAULT_NORMAL_EPSILON, min=1e-4, soft_max=1.0, precision=3,
        description="Radius of the normal stencil as a fraction of the pixel's footprint at the "
                    "hit: smaller follows sharp edges more closely, larger smooths them")
    show_in_viewport: BoolProperty(name="Show in Viewport", default=True, update=_redraw,
                                   description="Draw the SDF scene in every 3D viewport, depth-composited "
                                               "with Blender's own geometry")
    viewport_samples: IntProperty(name="Viewport Samples", default=0, min=0, soft_max=256, update=_redraw,
                                  description="Samples a still viewport accumulates before it stops refining; "
                                              "0 uses the extension preference")
    mesh_proxy: BoolProperty(name="Live Mesh Proxy", default=False, update=_proxy_toggled,
                             description="Keep a low-resolution mesh of the SDF scene that follows edits, so the "
                                         "shapes show in Solid view, EEVEE and Cycles")
    proxy_resolution: IntProperty(name="Proxy Resolution", default=48, min=8, max=256,
                                  update=_proxy_toggled,
                                  description="Cells along the longest side of the SDF shapes' bounds for the live "
                                              "mesh proxy")
    tile_size: IntProperty(name="Tile Size", update=_redraw, default=512, min=16, soft_max=4096,
                           description="Edge in pixels of the tiles a render is drawn in; smaller tiles keep each "
                                       "GPU draw short")


def _update_passes(self, context) -> None:
    """A pass switched on or off: the compositor's Render Layers node shows
    the engine's passes again."""
    layer = getattr(context, "view_layer", None)
    if layer is not None and hasattr(layer, "update_render_passes"):
        layer.update_render_passes()


class SDF_PG_view_layer(bpy.types.PropertyGroup):
    """``view_layer.sdf``: the SDF render engine's own passes."""

    use_pass_steps: BoolProperty(name="Steps", default=False, update=_update_passes,
                                 description="Render pass 'SDF Steps': the sphere-tracing iterations of each "
                                             "pixel's center ray, to find where the tracer works hardest")


_classes = (SDF_PG_object, SDF_PG_scene, SDF_PG_view_layer)


def register() -> None:
    for c in _classes:
        bpy.utils.register_class(c)
    bpy.types.Object.sdf = PointerProperty(type=SDF_PG_object)
    bpy.types.Scene.sdf = PointerProperty(type=SDF_PG_scene)
    bpy.types.ViewLayer.sdf = PointerProperty(type=SDF_PG_view_layer)


def unregister() -> None:
    del bpy.types.ViewLayer.sdf
    del bpy.types.Scene.sdf
    del bpy.types.Object.sdf
    for c in reversed(_classes):
        bpy.utils.unregister_class(c)
