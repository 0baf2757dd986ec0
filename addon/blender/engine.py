# SPDX-License-Identifier: GPL-3.0-or-later
"""The SDF render engine: F12, Render Animation and the compositor.

A final render goes through the bake's :func:`bake.render_scene` (the one
renderer) and hands its images to Blender as render passes; Blender then
writes the files its output settings ask for. The viewport's Rendered
shading draws through the overlay's progressive :func:`overlay.draw_view`.
"""
from __future__ import annotations

from typing import Iterator

import bpy
import numpy as np

from ..gpu.renderer import RenderResult
from . import overlay
from .bake import BakeError, render_scene

ENGINE_ID = overlay.ENGINE_ID
STEPS_PASS = "SDF Steps"
ALBEDO_PASS = "DiffCol"  # Blender's name for the diffuse color pass (Cycles, EEVEE)
# Blender's name for the Object Index pass, which Cycles writes as "Object Index" from 5.0 on
INDEX_PASS = "Object Index" if bpy.app.version >= (5, 0, 0) else "IndexOB"


class _Cancelled(Exception):
    """The user pressed Esc during a render."""


class _Capture:
    """A function to run on the render depsgraph of the next render, in
    place of writing a render result (bakes: see with_render_depsgraph)."""

    def __init__(self, fn) -> None:
        self.fn = fn
        self.ran = False
        self.result = None
        self.error: BaseException | None = None


_capture: _Capture | None = None


def with_render_depsgraph(scene, layer: str, fn):
    """``fn(depsgraph)`` on the depsgraph Blender evaluates for a final
    render of ``scene``'s view layer ``layer``: only a render engine gets
    one, and only it shows what renders (collections disabled in renders
    drop out, those disabled in viewports stay). Runs Blender's render
    pipeline with this engine for that layer, without compositing or the
    sequencer and without writing anything, restoring the scene's settings
    after; returns what ``fn`` returned, raising what it raised."""
    global _capture
    if scene.camera is None:
        raise BakeError(f"scene '{scene.name}' has no camera: add one and make it the scene camera")
    r = scene.render
    saved = (r.engine, r.use_compositing, r.use_sequencer)
    job = _Capture(fn)
    _capture = job
    try:
        r.engine, r.use_compositing, r.use_sequencer = ENGINE_ID, False, False
        bpy.ops.render.render(scene=scene.name, layer=layer)
    finally:
        _capture = None
        r.engine, r.use_compositing, r.use_sequencer = saved
    if job.error is not None:
        raise job.error
    if not job.ran:
        raise BakeError(f"Blender did not render view layer '{layer}' of scene '{scene.name}' "
                        "(is it enabled for rendering?)")
    return job.result


def render_passes(view_layer) -> Iterator[tuple[str, int, str, str]]:
    """(name, channels, channel ids, type) of each pass this view layer asks for."""
    yield "Combined", 4, "RGBA", "COLOR"
    if view_layer.use_pass_z:
        yield "Depth", 1, "Z", "VALUE"
    if view_layer.use_pass_normal:
        yield "Normal", 3, "XYZ", "VECTOR"
    if view_layer.use_pass_diffuse_color:
        yield ALBEDO_PASS, 3, "RGB", "COLOR"
    if view_layer.use_pass_object_index:
        yield INDEX_PASS, 1, "X", "VALUE"
    if view_layer.sdf.use_pass_steps:
        yield STEPS_PASS, 1, "X", "VALUE"


def pass_pixels(result: RenderResult, name: str) -> np.ndarray:
    """A pass's pixels as Blender's render result holds them: rows bottom to
    top, channels interleaved, flat."""
    image = {
        "Combined": result.color,
        "Depth": result.depth,
        "Normal": result.normal,
        ALBEDO_PASS: result.albedo,
        STEPS_PASS: result.steps,
        INDEX_PASS: result.object_index,
    }[name]
    return np.ascontiguousarray(image[::-1], dtype=np.float32).ravel()


def draw_rendered_view(context) -> overlay.ViewState:
    """Draw a Rendered-shading 3D view: the overlay's progressive path, into
    the viewport's display-referred buffer (the overlay stands aside for
    these views, see :func:`overlay.drawn_by_engine`)."""
    region, rv3d = context.region, context.region_data
    state = overlay.state_for(region.as_pointer())
    overlay.draw_guarded(context.scene, rv3d, region, state, srgb_target=False)
    return state


class SDFRenderEngine(bpy.types.RenderEngine):
    bl_idname = ENGINE_ID
    bl_label = "SDF"
    bl_use_preview = False
    bl_use_postprocess = True
    bl_use_gpu_context = True

    def update_render_passes(self, scene=None, renderlayer=None):
        for name, channels, ids, kind in render_passes(renderlayer):
            self.register_pass(scene, renderlayer, name, channels, ids, kind)

    def render(self, depsgraph):
        if self.is_preview:
            return
        job = _capture
        if job is not None:
            job.ran = True
            try:
                job.result = job.fn(depsgraph)
            except BaseException as exc:  # handed to the caller of with_render_depsgraph
                job.error = exc
            return
        scene = depsgraph.scene
        width, height = self.resolution_x, self.resolution_y

        def progress(done: int, total: int) -> None:
            self.update_progress(done / total)
            if self.test_break():
                raise _Cancelled

        self.update_stats("", f"SDF: tracing {width} x {height}, {scene.sdf.samples} samples")
        try:
            if scene.render.use_border:
                raise BakeError("Render Region is not supported: turn it off (Output Properties > Format) "
                                "to render the whole frame")
            result, problems = render_scene(scene, width, height, progress=progress, depsgraph=depsgraph)
        except _Cancelled:
            return
        except BakeError as exc:
            # a frame that cannot render stops Render Animation there, with the reason
            self.report({"ERROR"}, f"SDF: frame {scene.frame_current}: {exc}")
            return
        for p in problems:
            self.report({"WARNING"}, f"SDF: {p}")
        layer = depsgraph.view_layer
        out = self.begin_result(0, 0, width, height, layer=layer.name)
        try:
            passes = out.layers[0].passes
            for name, *_ in render_passes(layer):
                target = passes.get(name)
                if target is not None:
                    target.rect.foreach_set(pass_pixels(result, name))
        finally:
            self.end_result(out)

    def view_update(self, context, depsgraph):
        overlay.tag_redraw()

    def view_draw(self, context, depsgraph):
        if draw_rendered_view(context).work_remaining:
            self.tag_redraw()


# Blender's own panels that apply to any engine (output, format, color
# management, camera and light data) also show for this one.
_SKIP_CONTEXTS = {"material", "texture", "world", "particle", "physics"}


def _shared_panels() -> list:
    out = []
    for panel in bpy.types.Panel.__subclasses__():
        engines = getattr(panel, "COMPAT_ENGINES", None)
        if (engines is not None and "BLENDER_RENDER" in engines and "freestyle" not in panel.__name__.lower()
                and getattr(panel, "bl_context", "") not in _SKIP_CONTEXTS):
            out.append(panel)
    return out


class VIEWLAYER_PT_sdf_passes(bpy.types.Panel):
    bl_label = "Passes"
    bl_space_type = "PROPERTIES"
    bl_region_type = "WINDOW"
    bl_context = "view_layer"
    COMPAT_ENGINES = {ENGINE_ID}

    @classmethod
    def poll(cls, context):
        return context.engine in cls.COMPAT_ENGINES

    def draw(self, context):
        layer = context.view_layer
        col = self.layout.column(heading="Data")
        col.use_property_split = True
        col.prop(layer, "use_pass_z")
        col.prop(layer, "use_pass_normal")
        col.prop(layer, "use_pass_diffuse_color", text="Albedo")
        col.prop(layer.sdf, "use_pass_steps")


_classes = (SDFRenderEngine, VIEWLAYER_PT_sdf_passes)


def register() -> None:
    for c in _classes:
        bpy.utils.register_class(c)
    for panel in _shared_panels():
        panel.COMPAT_ENGINES.add(ENGINE_ID)


def unregister() -> None:
    for panel in _shared_panels():
        panel.COMPAT_ENGINES.discard(ENGINE_ID)
    for c in reversed(_classes):
        bpy.utils.unregister_class(c)
