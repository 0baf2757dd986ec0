# SPDX-License-Identifier: GPL-3.0-or-later
"""The viewport overlay: a SpaceView3D draw handler, the timer that keeps
progressive refinement going, and per-viewport state.

The handler is a thin shell over :func:`draw_view`, which takes view and
projection matrices, a size and whatever framebuffer is bound, so tests drive
exactly the code the viewport runs.
"""
from __future__ import annotations

import dataclasses
import time
import traceback
from dataclasses import dataclass, field
from typing import Optional

import bpy
import gpu
import numpy as np

from ..core.codegen import generate, generate_chosen
from ..core.codegen import Program
from ..core.frame import Lighting, View
from ..core import tree_data
from ..core.ir import Instance, Operation, Primitive, SceneTree
from ..core.rebase import content_centre, focus_point
from ..core.progressive import PREVIEW, MAX_INTERNAL_PIXELS, MAX_PREVIEW_PIXELS, Schedule, fingerprint, scaled_size
from ..gpu.progressive import ProgressiveTarget
from ..gpu.renderer import ShaderError, get_renderer
from . import prefs, read_scene
from .bake import light_problems

# bl_idname of the SDF render engine (engine.py), whose Rendered views draw themselves.
ENGINE_ID = "SDF_RENDER"
# Step budget of the cheap first pass after a change.
PREVIEW_MAX_STEPS = 96
# A viewport not drawn for this long no longer keeps the timer alive.
STALE_SECONDS = 2.0
TIMER_INTERVAL = 0.02
# How often a still viewport looks for edits of the user-GLSL Texts it draws.
TEXT_POLL_INTERVAL = 0.25
# A compile waits this long after the header first says so, so the header is
# drawn before the compile blocks Blender.
COMPILE_NOTICE_SECONDS = 0.05


@dataclass
class ViewState:
    """Progressive state of one viewport (one 3D view region)."""

    schedule: Schedule = field(default_factory=Schedule)
    target: ProgressiveTarget = field(default_factory=ProgressiveTarget)
    error: str = ""
    problems: list = field(default_factory=list)
    last_draw: float = 0.0
    passes_drawn: int = 0
    compiling: str = ""  # the key of the program whose compile the header announces, while it waits
    compiling_since: float = 0.0

    @property
    def work_remaining(self) -> bool:
        return not self.error and not self.schedule.converged

    def free(self) -> None:
        self.target.free()


_states: dict[int, ViewState] = {}
_handle = None


@dataclass
class Prepared:
    """What a redraw needs from the scene, read and generated once per
    change: the tree, the key light, the programs and their fingerprint."""

    key: tuple
    tree: SceneTree
    light: Lighting
    full: Optional[Program]
    preview: Optional[Program]
    digest: str
    error: str = ""
    center: Optional[np.ndarray] = None  # the content's center, what views are re-based near (core/rebase.py)
    inputs: tuple = ()  # the algebraic objects' custom numbers when read
    custom: tuple = ()  # the user-GLSL objects' names
    texts: tuple = ()  # and their Texts when read (read_scene.custom_texts)
    leaves: Optional[dict] = None  # primitive objects outside instances: name -> (leaf, SDF parent's name, object)


# Bumped by every depsgraph update, frame change, undo, redo and file load:
# a redraw that sees the same generation (and settings) reuses what it read.
_generation = 0
_prepared: dict[int, Prepared] = {}
reads = 0  # scene reads (read_tree calls) by the overlay; tests watch it
patches = 0  # edits applied to the last read instead (see _patched); tests watch it
# The objects the depsgraph updated since the last read; None once anything
# else changed too (another ID, a frame, undo, a load): read afresh then.
_edits: Optional[set] = set()


def _changed(*_args) -> None:
    global _generation, _edits
    _generation += 1
    _edits = None


def _on_depsgraph(_scene, depsgraph) -> None:
    global _generation, _edits
    _generation += 1
    if _edits is None:
        return
    for update in depsgraph.updates:
        if not isinstance(update.id, bpy.types.Object):
            _edits = None
            return
        _edits.add(update.id.original.name)


def _leaves(tree: SceneTree, scene) -> dict:
    """The tree's primitives that are objects of their own (outside
    instances and node trees), by name, with their SDF parent's name and
    the object. An object also drawn through an instance (a member of a
    collection both shown and instanced) is left out: its copies would keep
    the old values."""
    out: dict = {}
    instanced: set = set()
    seen: set = set()

    def members(nodes) -> None:
        for n in nodes:
            if isinstance(n, Instance):
                if id(n.assembly) not in seen:
                    seen.add(id(n.assembly))
                    members(n.assembly.roots)
            elif isinstance(n, Operation):
                members(n.children)
            else:
                instanced.add(n.name)

    def walk(nodes) -> None:
        for n in nodes:
            if isinstance(n, Primitive):
                out[n.name] = n if n.name not in out else None  # a name twice: not patched
            elif isinstance(n, Operation):
                walk(n.children)
            elif isinstance(n, Instance):
                members([n])

    walk(tree.roots)
    for name in instanced:
        if name in out:
            out[name] = None
    found = {}
    # one pass over the objects: a lookup by name walks the collection (5.6 s for 10,000 objects)
    for obj in scene.objects:
        leaf = out.get(obj.name)
        if leaf is not None:
            parent = read_scene.node_parent(obj)
            found[obj.name] = (leaf, parent.name if parent is not None else None, obj)
    return found


def _patched(cached: Prepared, scene, dg, key: tuple, edits: set) -> Optional[Prepared]:
    """The last read with the edited objects' values and placements patched
    in (a drag or a value edit of primitives at 10,000 objects: no scene
    read, no encoding, no program generated; the data evaluator's words
    rewritten and its groups' boxes grown, core/tree_data.patch_leaf), or
    None where the edit is structural or anything else changed: read
    afresh."""
    global patches
    full = cached.full
    if full is None or full.variant != "data" or cached.preview is None or cached.preview.variant != "data" \
            or cached.preview.scene_data is not full.scene_data:
        return None
    if cached.leaves is None:
        cached.leaves = _leaves(cached.tree, scene)
    layer = dg.view_layer
    edited = []
    for name in edits:
        entry = cached.leaves.get(name)
        if entry is None:
            obj = scene.objects.get(name)
            if obj is not None and obj.type == "CAMERA":
                continue  # views are drawn from the region's matrices, not the tree
            return None
        leaf, parent, obj = entry
        try:
            if obj.name != name:
                return None
        except ReferenceError:  # removed since the read
            return None
        s = obj.sdf
        own = read_scene.own_surface(obj)
        now_parent = read_scene.node_parent(obj)
        if (s.kind != "PRIMITIVE" or s.primitive != leaf.shape
                or (now_parent.name if now_parent is not None else None) != parent
                or (own["color"], own["specular"], own["roughness"]) != (leaf.color, leaf.specular, leaf.roughness)
                or not obj.visible_get(view_layer=layer)):
            return None
        problems: list = []
        new = read_scene._primitive(obj, np.array(obj.evaluated_get(dg).matrix_world, dtype=np.float64), problems)
        if new is None or problems:
            return None  # a problem to report: the full read says it
        edited.append((leaf, new))
    data = full.scene_data
    for leaf, new in edited:
        for name in ("matrix", "radius", "size", "rounding", "minor_radius", "height"):
            setattr(leaf, name, getattr(new, name))
        if not tree_data.patch_leaf(data, leaf):
            return None
    values = data.at((0.0, 0.0, 0.0))
    full = dataclasses.replace(full, values=values)  # a new program object: the renderer uploads the new words
    preview = dataclasses.replace(cached.preview, values=values)
    patches += 1
    digest = fingerprint([full.key, values.tobytes(), repr(cached.light)])
    out = dataclasses.replace(cached, key=key, full=full, preview=preview, digest=digest)
    _prepared[scene.session_uid] = out
    return out


def _algebraic_inputs(tree) -> tuple:
    """The custom properties algebraic objects read: assigning one from a
    script fires no depsgraph update, so redraws compare them."""
    out = []
    for leaf in tree.primitives() if tree is not None else ():
        if not hasattr(leaf, "polynomial"):
            continue
        obj = bpy.data.objects.get(leaf.name)
        if obj is None and " > " in leaf.name:  # a node's: the names are its tree's custom properties
            obj = bpy.data.node_groups.get(leaf.name.split(" > ")[0])
        out.append((leaf.name, tuple(sorted(read_scene.custom_numbers(obj).items())) if obj else None))
    return tuple(out)


def prepare(scene: bpy.types.Scene, dg) -> Prepared:
    """The scene's tree, light and programs for the viewport, cached per
    change (depsgraph update, frame, undo, load) and per structural setting."""
    global reads
    settings = scene.sdf
    key = (_generation, dg.as_pointer(), settings.show_in_viewport, settings.shadows, settings.ambient_occlusion,
           settings.step_method,
           settings.preview_step_method, settings.culling, settings.normal_method)
    global _edits
    cached = _prepared.get(scene.session_uid)
    if (cached is not None and cached.key == key and _algebraic_inputs(cached.tree) == cached.inputs
            and read_scene.custom_texts(cached.custom) == cached.texts):
        return cached
    if cached is not None and _edits and cached.key[1:] == key[1:] and not cached.error:
        edits, _edits = _edits, set()
        patched = _patched(cached, scene, dg, key, edits)
        if patched is not None:
            return patched
    _edits = set()
    reads += 1
    custom = tuple(o.name for o in scene.objects if o.sdf.kind == "CUSTOM")
    texts = read_scene.custom_texts(custom)
    visible = read_scene.visibility(dg)
    tree = read_scene.read_tree(scene, dg, visible=visible)
    light = read_scene.lighting(scene, dg, visible=visible)
    light.transparent = True
    full = preview = None
    error, digest = "", ""
    if settings.show_in_viewport and tree.roots:
        options = dict(step_method=settings.step_method, cull=settings.culling, normal_method=settings.normal_method,
                       lamps=light.kinds())
        try:
            full = generate_chosen(tree, interactive=True, shadows=settings.shadows, ao=settings.ambient_occlusion,
                                   **options)
            # the schedule: the preview pass may step with its own method
            if settings.preview_step_method != "SAME":
                options["step_method"] = settings.preview_step_method
            # (the data evaluator culls, as generate_chosen has it, so both draw one encoded tree)
            options["cull"] = options["cull"] or full.variant == "data"
            preview = generate(tree, shadows=False, values=full.variant, first_apart=full.first_apart, **options)
            digest = fingerprint([full.key, full.values.tobytes(), repr(light)])
        except ValueError as exc:  # values the generator refuses: shown in the panel, nothing drawn
            full = preview = None
            error = f"SDF viewport: {exc}"
    out = Prepared(key, tree, light, full, preview, digest, error, content_centre(tree.roots), _algebraic_inputs(tree),
                   custom, texts)
    _prepared[scene.session_uid] = out
    return out


def problems_of(name: str) -> list[str]:
    """What the last viewport read found wrong with one object, and with the
    nodes of the tree it draws, named (no new read)."""
    out = []
    for prep in _prepared.values():
        for p in prep.tree.problems:
            if p.name == name:
                out.append(p.message)
            elif p.name.startswith(name + " > "):
                out.append(f"{p.name[len(name) + 3:]}: {p.message}")
    return out


def state_for(key: int) -> ViewState:
    st = _states.get(key)
    if st is None:
        st = _states[key] = ViewState()
    return st




def compiling() -> bool:
    """Whether some viewport waits to compile a shader (the header says so)."""
    return any(s.compiling for s in _states.values())


def _announce_compile(state: ViewState, key: str) -> bool:
    """True while a new shader's compile should wait: the first draw that
    needs it announces it (the header redraws with "Compiling"), and the
    draw after COMPILE_NOTICE_SECONDS compiles."""
    now = time.monotonic()
    if state.compiling != key:
        state.compiling, state.compiling_since = key, now
        _redraw_headers()
        bpy.app.timers.register(tag_redraw, first_interval=COMPILE_NOTICE_SECONDS)
        return True
    return now - state.compiling_since < COMPILE_NOTICE_SECONDS


def _redraw_headers() -> None:
    wm = bpy.context.window_manager
    for window in (wm.windows if wm else ()):
        for area in window.screen.areas:
            if area.type == "VIEW_3D":
                for region in area.regions:
                    if region.type in ("HEADER", "TOOL_HEADER", "UI"):
                        region.tag_redraw()


def draw_view(scene: bpy.types.Scene, view_matrix, projection_matrix, width: int, height: int,
              state: ViewState, srgb_target: bool = False, budget: Optional[float] = None,
              announce_compiles: bool = False) -> ViewState:
    """Advance this viewport's progressive render by at most one pass and
    composite the result over the bound framebuffer with depth testing.

    ``view_matrix`` is world -> camera (RegionView3D.view_matrix),
    ``projection_matrix`` camera -> clip (RegionView3D.window_matrix).
    ``srgb_target``: the bound framebuffer encodes sRGB itself, as the
    viewport's overlay buffer does; plain 8-bit targets get encoded color.
    ``budget``: seconds of full-quality tracing this call may spend (default:
    the preference); a longer pass continues on the next call.
    ``announce_compiles``: a pass that needs a new shader first waits one
    short redraw while the 3D view's header says it compiles (real regions).
    Errors end up in ``state.error``; nothing is drawn then.
    """
    state.last_draw = time.monotonic()
    dg = read_scene.depsgraph_for(scene)
    prep = prepare(scene, dg)
    state.problems = prep.tree.problems + light_problems(prep.light)
    if prep.error:
        state.error = prep.error
        return state
    if prep.full is None:
        state.error = ""
        state.schedule.update("nothing to draw", 1)
        state.schedule.finish()
        return state
    settings = scene.sdf
    full, preview, light = prep.full, prep.preview, prep.light
    vm = np.array([list(r) for r in view_matrix], dtype=np.float64)
    pm = np.array([list(r) for r in projection_matrix], dtype=np.float64)
    size = scaled_size(width, height, MAX_INTERNAL_PIXELS)
    psize = scaled_size(width, height, MAX_PREVIEW_PIXELS, prefs.preview_divisor())
    trace = read_scene.trace_settings(scene)
    key = fingerprint([prep.digest, vm.tobytes(), pm.tobytes(), repr((width, height, psize)), repr(trace)])
    if state.schedule.update(key, settings.viewport_samples or prefs.viewport_samples()):
        state.target.cancel()
    renderer = get_renderer()
    c2w = np.linalg.inv(vm)
    focus = focus_point(c2w, prep.center)
    viewport = gpu.state.viewport_get()
    try:
        state.target.ensure(size, psize)
        p = state.schedule.next_pass()
        program = None if p is None else (preview if p.kind == PREVIEW else full)
        if program is not None and announce_compiles and not renderer.is_compiled(program):
            if _announce_compile(state, program.key):
                p = None  # this draw shows what there is; the compile comes next
        if p is not None:
            if state.compiling:
                state.compiling = ""
                _redraw_headers()
            if p.kind == PREVIEW:
                ptrace = dataclasses.replace(trace, max_steps=min(trace.max_steps, PREVIEW_MAX_STEPS))
                seconds = state.target.run(renderer, p, preview, View(c2w, pm, *psize, focus), ptrace, light)
            else:
                seconds = state.target.run(renderer, p, full, View(c2w, pm, *size, focus), trace, light,
                                           budget=prefs.redraw_budget() if budget is None else budget)
            if seconds is not None:
                state.schedule.complete(p, seconds)
                state.passes_drawn += 1
        gpu.state.viewport_set(*viewport)
        state.target.composite(renderer, state.schedule.samples_done, (width, height), srgb_target)
        state.error = ""
    except ShaderError as exc:
        state.error = str(exc)
    finally:
        gpu.state.viewport_set(*viewport)
    return state


def draw_guarded(scene, rv3d, region, state: ViewState, srgb_target: bool) -> None:
    """:func:`draw_view` for a real region, as its draw code calls it: an
    error is reported once and kept in the state, never raised per frame."""
    try:
        draw_view(scene, rv3d.view_matrix, rv3d.window_matrix, region.width, region.height, state,
                  srgb_target=srgb_target, announce_compiles=True)
    except Exception as exc:  # never a traceback per frame: report once, keep the viewport alive
        if not state.error:
            traceback.print_exc()
        state.error = f"SDF viewport: {exc}"
    if state.work_remaining or any(p.custom for p in _prepared.values()):
        ensure_timer()


def drawn_by_engine(context) -> bool:
    """Whether this 3D view shows Rendered shading with the SDF engine,
    which then draws the SDF scene itself (engine.draw_rendered_view)."""
    space = context.space_data
    shading = getattr(space, "shading", None)
    return (shading is not None and shading.type == "RENDERED"
            and context.scene.render.engine == ENGINE_ID)


def _draw_callback() -> None:
    ctx = bpy.context
    region, rv3d = ctx.region, ctx.region_data
    if region is None or rv3d is None or drawn_by_engine(ctx):
        return
    draw_guarded(ctx.scene, rv3d, region, state_for(region.as_pointer()), srgb_target=True)


def _active_states() -> list[ViewState]:
    now = time.monotonic()
    for key in [k for k, s in _states.items() if now - s.last_draw > STALE_SECONDS and s.work_remaining]:
        _states.pop(key).free()
    return list(_states.values())


def texts_edited() -> bool:
    """Whether a Text some viewport draws from changed since it was read."""
    return any(p.custom and read_scene.custom_texts(p.custom) != p.texts for p in _prepared.values())


def _timer() -> Optional[float]:
    """Ask for redraws while some shown viewport has work; stop otherwise.
    While a scene draws user GLSL it keeps watching the Texts (slowly):
    editing one redraws, which compiles the new text once."""
    if any(s.work_remaining for s in _active_states()):
        tag_redraw()
        return TIMER_INTERVAL
    if any(p.custom for p in _prepared.values()):
        if texts_edited():
            tag_redraw()
        return TEXT_POLL_INTERVAL
    return None


def ensure_timer() -> None:
    if not bpy.app.timers.is_registered(_timer):
        bpy.app.timers.register(_timer, first_interval=TIMER_INTERVAL)


def timer_running() -> bool:
    return bpy.app.timers.is_registered(_timer)


def reset_states() -> None:
    for s in _states.values():
        s.free()
    _states.clear()
    _prepared.clear()


def states() -> dict[int, ViewState]:
    return _states


def tag_redraw(*_args) -> None:
    """Property update callback: redraw 3D views so the overlay sees the change."""
    wm = bpy.context.window_manager
    for window in (wm.windows if wm else ()):
        for area in window.screen.areas:
            if area.type == "VIEW_3D":
                area.tag_redraw()


@bpy.app.handlers.persistent
def _on_load_post(*_args) -> None:
    _changed()
    reset_states()
    ensure_timer()


@bpy.app.handlers.persistent
def _on_change(*_args) -> None:
    _changed()


@bpy.app.handlers.persistent
def _on_update(scene, depsgraph) -> None:
    _on_depsgraph(scene, depsgraph)


# handlers after which a redraw reads the scene again (a depsgraph update
# that only moved or edited primitives is patched into the last read)
_CHANGE_HANDLERS = ("frame_change_post", "undo_post", "redo_post")


def register() -> None:
    global _handle
    _handle = bpy.types.SpaceView3D.draw_handler_add(_draw_callback, (), "WINDOW", "POST_VIEW")
    bpy.app.handlers.load_post.append(_on_load_post)
    for name in _CHANGE_HANDLERS:
        getattr(bpy.app.handlers, name).append(_on_change)
    bpy.app.handlers.depsgraph_update_post.append(_on_update)


def unregister() -> None:
    global _handle
    for name in _CHANGE_HANDLERS:
        handlers = getattr(bpy.app.handlers, name)
        if _on_change in handlers:
            handlers.remove(_on_change)
    if _on_update in bpy.app.handlers.depsgraph_update_post:
        bpy.app.handlers.depsgraph_update_post.remove(_on_update)
    if _on_load_post in bpy.app.handlers.load_post:
        bpy.app.handlers.load_post.remove(_on_load_post)
    if bpy.app.timers.is_registered(_timer):
        bpy.app.timers.unregister(_timer)
    if _handle is not None:
        bpy.types.SpaceView3D.draw_handler_remove(_handle, "WINDOW")
        _handle = None
    reset_states()


def handle():
    """The registered draw handler (None when unregistered)."""
    return _handle
