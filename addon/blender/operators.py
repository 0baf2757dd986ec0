# SPDX-License-Identifier: GPL-3.0-or-later
"""Operators and menu entries."""
from __future__ import annotations

import bpy
from bpy.props import IntProperty, StringProperty

from .bake import BakeError, bake


class SDF_OT_bake(bpy.types.Operator):
    """Sphere-trace the scene camera's view of the SDF scene and save it as EXR (all passes) or PNG"""

    bl_idname = "sdf.bake"
    bl_label = "Bake SDF Frame"
    bl_options = {"REGISTER"}

    filepath: StringProperty(name="File Path", subtype="FILE_PATH",
                             description="Where to write the frame: .exr keeps colour, depth, normal and step "
                                         "passes as float; .png is 8-bit through the scene's colour management")
    filter_glob: StringProperty(default="*.exr;*.png", options={"HIDDEN"})
    samples: IntProperty(name="Samples", default=0, min=0, soft_max=64,
                         description="Anti-aliasing rays per pixel; 0 uses the scene's SDF setting")

    def invoke(self, context, event):
        if not self.filepath:
            self.filepath = bpy.path.ensure_ext(bpy.path.display_name_sanitize(context.scene.name) or "sdf", ".exr")
        context.window_manager.fileselect_add(self)
        return {"RUNNING_MODAL"}

    def execute(self, context):
        if not self.filepath:
            self.report({"ERROR"}, "Bake SDF Frame: choose an output file")
            return {"CANCELLED"}
        wm = context.window_manager
        started = [False]

        def progress(done: int, total: int) -> None:
            if not started[0]:
                wm.progress_begin(0, total)
                started[0] = True
            wm.progress_update(done)

        try:
            res = bake(context.scene, self.filepath, samples=self.samples or None, progress=progress)
        except BakeError as exc:
            self.report({"ERROR"}, f"Bake SDF Frame: {exc}")
            return {"CANCELLED"}
        finally:
            if started[0]:
                wm.progress_end()
        for p in res.problems:
            self.report({"WARNING"}, str(p))
        self.report({"INFO"}, f"Baked {res.paths[0]} ({res.width}x{res.height}, {res.seconds:.2f} s)")
        return {"FINISHED"}


def _render_menu(self, context):
    self.layout.separator()
    self.layout.operator(SDF_OT_bake.bl_idname, icon="RENDER_STILL")


_classes = (SDF_OT_bake,)


def register() -> None:
    for c in _classes:
        bpy.utils.register_class(c)
    bpy.types.TOPBAR_MT_render.append(_render_menu)


def unregister() -> None:
    bpy.types.TOPBAR_MT_render.remove(_render_menu)
    for c in reversed(_classes):
        bpy.utils.unregister_class(c)
