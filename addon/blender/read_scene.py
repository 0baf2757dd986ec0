# SPDX-License-Identifier: GPL-3.0-or-later
"""Reading Blender data into the core's plain structures: objects -> SceneTree,
camera -> View, lamps -> Lighting, scene.sdf -> TraceSettings."""
from __future__ import annotations

import os
from typing import Optional

import bpy
import numpy as np

from ..core.bounds import blend_problems, value_range_problem
from ..core.frame import MAX_SUNS, Lighting, Sun, TraceSettings, View
from ..core import user_glsl
from ..core.ir import Algebraic, Custom, Fractal, Node, Operation, Primitive, Problem, SceneTree
from ..core.polynomial import PolynomialError, parse
from ..gpu.renderer import get_renderer
from ..output.image_io import DisplayTransform


def _matrix(m) -> np.ndarray:
    return np.array([list(row) for row in m], dtype=np.float64)


def _sdf_parent(obj) -> Optional[bpy.types.Object]:
    """Nearest ancestor that is itself an SDF object (non-SDF objects in
    between are transparent)."""
    p = obj.parent
    while p is not None and p.sdf.kind == "NONE":
        p = p.parent
    return p


def own_color(obj) -> Optional[tuple[float, float, float]]:
    """The object's colour if it set one (obj.sdf.color was assigned), else
    None: it inherits its SDF parent operation's."""
    if not obj.sdf.is_property_set("color"):
        return None
    return tuple(min(max(float(c), 0.0), 1.0) for c in obj.sdf.color)


def _primitive(obj, matrix: np.ndarray, problems: list[Problem]) -> Optional[Primitive]:
    s = obj.sdf
    prim = Primitive(obj.name, s.primitive, matrix, radius=s.radius, size=tuple(s.size),
                     rounding=s.rounding, minor_radius=s.minor_radius, height=s.height, color=own_color(obj))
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


def depsgraph_for(scene: bpy.types.Scene):
    """The evaluated depsgraph of any scene, not only the context's."""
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
                     color=own_color(obj))


def _fractal(obj, matrix: np.ndarray, problems: list[Problem]) -> Optional[Fractal]:
    s = obj.sdf
    try:
        return Fractal(obj.name, matrix, s.fractal, power=float(s.power), iterations=int(s.iterations),
                       bailout=float(s.bailout), color=own_color(obj))
    except ValueError as exc:  # values set from Python past the properties' limits
        problems.append(Problem(obj.name, str(exc).split(": ", 1)[-1], fatal=True))
        return None


def _custom(obj, matrix: np.ndarray, problems: list[Problem]) -> Optional[Custom]:
    """User GLSL: its Text, checked on its own by Blender's shader compiler
    (once per content); a Text that fails is reported with its line and the
    object draws nothing."""
    s = obj.sdf
    text = s.text
    if text is None:
        problems.append(Problem(obj.name, "no Text: choose the Text that defines float sdf(vec3 p) (the one "
                                          "it had was deleted, or none was set)", fatal=True))
        return None
    source = text.as_string()
    try:
        errors = get_renderer().check_user_code(source)
    except user_glsl.UserCodeError as exc:
        where = f"Text '{text.name}' line {exc.line}" if exc.line else f"Text '{text.name}'"
        problems.append(Problem(obj.name, f"{where}: {exc.message}", fatal=True))
        return None
    if errors:
        problems.append(Problem(obj.name, user_glsl.error_text(text.name, errors), fatal=True))
        return None
    try:
        return Custom(obj.name, matrix, source, text.name, lipschitz=float(s.lipschitz), color=own_color(obj))
    except ValueError as exc:
        problems.append(Problem(obj.name, str(exc).split(": ", 1)[-1], fatal=True))
        return None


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


def _hidden(obj, depsgraph, for_render: bool) -> bool:
    """Hidden for render, or (viewport) not visible in the depsgraph's view layer."""
    if for_render:
        return obj.hide_render
    return not obj.visible_get(view_layer=depsgraph.view_layer)


_LEAVES = {"PRIMITIVE": _primitive, "ALGEBRAIC": _algebraic, "FRACTAL": _fractal, "CUSTOM": _custom}


def read_tree(scene: bpy.types.Scene, depsgraph, for_render: bool = True) -> SceneTree:
    """The scene's SDF objects as a tree.

    Children of an OPERATION are its operands, ordered by object name; SDF
    children of a PRIMITIVE are unioned with it; objects without an SDF
    ancestor are roots. An object hidden (for render, or in the viewport when
    ``for_render`` is False) drops out with its SDF subtree.
    """
    problems: list[Problem] = []
    sdf_objects = [o for o in scene.objects if o.sdf.kind != "NONE"]
    in_scene = {o.name for o in sdf_objects}
    children: dict[Optional[str], list] = {}
    for o in sdf_objects:
        p = _sdf_parent(o)
        key = p.name if p is not None and p.name in in_scene else None
        children.setdefault(key, []).append(o)

    def hidden(o) -> bool:
        return _hidden(o, depsgraph, for_render)

    def build(o) -> Optional[Node]:
        if hidden(o):
            return None
        kids = [n for n in (build(c) for c in sorted(children.get(o.name, []), key=lambda c: c.name)) if n is not None]
        if o.sdf.kind in _LEAVES:
            matrix = _matrix(o.evaluated_get(depsgraph).matrix_world)
            leaf = _LEAVES[o.sdf.kind](o, matrix, problems)
            if leaf is None:  # bad input: reported, the rest of the scene still draws
                return Operation(o.name, "UNION", 0.0, kids) if kids else None
            # children of a leaf inherit its colour, as operands an operation's
            return Operation(o.name, "UNION", 0.0, [leaf, *kids], color=leaf.color) if kids else leaf
        if not kids:
            problems.append(Problem(o.name, f"{o.sdf.operation.lower()} has no SDF operands (parent SDF objects to it)"))
        op = Operation(o.name, o.sdf.operation, max(float(o.sdf.blend), 0.0), kids, color=own_color(o))
        problems.extend(blend_problems(op))
        return op

    roots = [n for n in (build(o) for o in sorted(children.get(None, []), key=lambda c: c.name)) if n is not None]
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


def lighting(scene: bpy.types.Scene, depsgraph, for_render: bool = True) -> Lighting:
    """Every visible Sun lamp (by name, at most MAX_SUNS; Lighting.ignored
    names the rest) with its direction, colour times strength and angle;
    without one, the default key light."""
    look = Lighting(transparent=bool(scene.render.film_transparent))
    lamps = sorted((o for o in scene.objects if o.type == "LIGHT" and o.data.type == "SUN"
                    and not _hidden(o, depsgraph, for_render)), key=lambda o: o.name)
    suns = []
    for lamp in lamps[:MAX_SUNS]:
        sun = lamp.evaluated_get(depsgraph)
        z = np.array(sun.matrix_world.to_3x3().col[2], dtype=np.float64)
        z = z / np.linalg.norm(z) if np.linalg.norm(z) > 0 else np.array([0.0, 0.0, 1.0])
        suns.append(Sun(tuple(z), tuple(float(c) * float(sun.data.energy) for c in sun.data.color),
                        float(sun.data.angle)))
    if suns:
        look.suns = tuple(suns)
    look.ignored = tuple(o.name for o in lamps[MAX_SUNS:])
    return look


def ocio_config_path() -> str:
    """The OCIO config Blender itself uses ($OCIO overrides the bundled one)."""
    env = os.environ.get("OCIO")
    if env and os.path.isfile(env):
        return env
    return os.path.join(bpy.utils.system_resource("DATAFILES", path="colormanagement"), "config.ocio")


def display_transform(scene: bpy.types.Scene) -> DisplayTransform:
    """The scene's colour management for PNG output."""
    v = scene.view_settings
    return DisplayTransform(
        config=ocio_config_path(),
        display=scene.display_settings.display_device,
        view=v.view_transform,
        look="" if v.look in ("", "None") else v.look,
        exposure=float(v.exposure),
        gamma=float(v.gamma),
    )
