# SPDX-License-Identifier: GPL-3.0-or-later
"""Register / unregister / register leaves nothing behind, and reloading a
saved .blend brings the overlay back (in a fresh process, so the rest of the
suite keeps its extension)."""
from __future__ import annotations

import os
import subprocess
import sys
import textwrap

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

SCRIPT = textwrap.dedent("""
    import importlib, sys
    ROOT = sys.argv[-2]
    sys.path.insert(0, ROOT)
    sys.path.insert(0, ROOT + "/tests")
    from addon.blender import standalone
    ext = standalone.enable_from_source()
    import bpy, numpy as np
    mod = lambda n: importlib.import_module(ext.__name__ + "." + n)
    overlay = mod("addon.blender.overlay")
    ui_classes = ("VIEW3D_MT_sdf_add", "VIEW3D_PT_sdf_tree", "OBJECT_PT_sdf", "SCENE_PT_sdf", "SDF_OT_add_primitive")

    def registered():
        return dict(
            handler=overlay.handle() is not None,
            load_post=any(getattr(f, "__name__", "") == "_on_load_post" for f in bpy.app.handlers.load_post),
            classes=[hasattr(bpy.types, c) for c in ui_classes],
            props=hasattr(bpy.types.Object, "sdf"),
            add_menu=any(getattr(f, "__name__", "") == "_add_menu" for f in bpy.types.VIEW3D_MT_add._dyn_ui_initialize()),
        )

    def removed(handle):  # Blender no longer has this draw handler: removing it again fails
        try:
            bpy.types.SpaceView3D.draw_handler_remove(handle, "WINDOW")
        except ValueError:
            return True
        return False

    def counts():
        return dict(
            load_post=sum(getattr(f, "__name__", "") == "_on_load_post" for f in bpy.app.handlers.load_post),
            add_menu=sum(getattr(f, "__name__", "") == "_add_menu" for f in bpy.types.VIEW3D_MT_add._dyn_ui_initialize()),
            render_menu=sum(getattr(f, "__name__", "") == "_render_menu"
                            for f in bpy.types.TOPBAR_MT_render._dyn_ui_initialize()),
            changes=sum(getattr(f, "__name__", "") in ("_on_change", "_on_update")
                        for name in ("depsgraph_update_post", "frame_change_post", "undo_post", "redo_post")
                        for f in getattr(bpy.app.handlers, name)),
            pick_keys=sum(i.idname == "sdf.select_pick" for km in bpy.context.window_manager.keyconfigs.addon.keymaps
                          for i in km.keymap_items),
        )

    assert registered() == dict(handler=True, load_post=True, classes=[True] * 5, props=True, add_menu=True), registered()
    assert counts() == dict(load_post=1, add_menu=1, render_menu=1, changes=4, pick_keys=2), counts()
    cli = mod("addon.blender.cli")
    assert cli._cli_handle is not None
    first_handle = overlay.handle()
    overlay.ensure_timer()
    bpy.ops.preferences.addon_disable(module=standalone.MODULE)
    gone = registered()
    assert gone == dict(handler=False, load_post=False, classes=[False] * 5, props=False, add_menu=False), gone
    assert removed(first_handle), "unregister left the draw handler with Blender"
    assert counts() == dict(load_post=0, add_menu=0, render_menu=0, changes=0, pick_keys=0), counts()
    assert not overlay.timer_running()
    assert cli._cli_handle is None
    bpy.ops.preferences.addon_enable(module=standalone.MODULE)
    overlay = mod("addon.blender.overlay")
    assert registered()["handler"] and registered()["load_post"]
    assert counts() == dict(load_post=1, add_menu=1, render_menu=1, changes=4, pick_keys=2), counts()
    assert overlay.handle() is not first_handle
    # a second enable/disable cycle leaves exactly one of each again
    second_handle = overlay.handle()
    bpy.ops.preferences.addon_disable(module=standalone.MODULE)
    bpy.ops.preferences.addon_enable(module=standalone.MODULE)
    overlay = mod("addon.blender.overlay")
    assert removed(second_handle) and counts() == dict(load_post=1, add_menu=1, render_menu=1, changes=4, pick_keys=2), counts()

    # a saved file with SDF objects comes back with a working overlay
    scene = bpy.context.scene
    ball = bpy.data.objects.new("Ball", None)
    scene.collection.objects.link(ball)
    ball.sdf.kind = "PRIMITIVE"
    ball.sdf.radius = 1.5
    path = sys.argv[-1]
    bpy.ops.wm.save_as_mainfile(filepath=path)
    bpy.data.objects.remove(ball)
    overlay.state_for(1)  # stale state from before the load
    bpy.ops.wm.open_mainfile(filepath=path)
    assert overlay.states() == {}, "load_post must reset viewport state"
    assert overlay.timer_running(), "load_post must re-arm the refinement timer"
    assert bpy.context.scene.objects["Ball"].sdf.radius == 1.5
    from viewport_util import overlay_frame, view3d, to_np
    space, region, rv3d = view3d()
    state = overlay.ViewState()
    color, depth = overlay_frame(overlay, bpy.context.scene, to_np(rv3d.view_matrix), to_np(rv3d.window_matrix), 96, 64,
                                 state, passes=2)
    assert not state.error and (depth < 1.0).any(), "the reloaded file draws no SDF"
    print("LIFECYCLE-OK")
""")


def test_register_cycle_and_reload(tmp_path):
    script = tmp_path / "cycle.py"
    script.write_text(SCRIPT)
    res = subprocess.run([sys.executable, str(script), ROOT, str(tmp_path / "saved.blend")], capture_output=True, text=True,
                         timeout=300, cwd=ROOT)
    assert "LIFECYCLE-OK" in res.stdout, res.stdout[-3000:] + res.stderr[-3000:]
