# SPDX-License-Identifier: GPL-3.0-or-later
"""Clicks in a real Blender window: what the suite cannot do with the bpy
wheel, which has none. Run in a Blender binary on an X display with
``xdotool`` (tools/blender_chroot.sh sets one up)::

    DISPLAY=:99 blender --factory-startup --python tools/window_checks.py

It builds the CSG showcase (its carved box as a node tree, as in
tools/ui_screenshot.py), looks through the camera, and moves the real
mouse with xdotool onto points it projects from the scene's own geometry,
then reads the selection Blender ended with:

- a click on the ring's tube selects the ring, and only it;
- Shift+click on the blob's lower sphere adds that primitive;
- a click on the carved box's rounded box selects the node-tree object and
  makes its Box node active;
- with the ground plane hidden, a click under the shapes, where no SDF
  surface is, deselects all (Blender's own click-select);
- dragging the Box node's Y arrow changes its half size's Y alone, and
  Ctrl+Z undoes it.

Each check prints PASS or FAIL; Blender exits 1 if any failed.
"""
from __future__ import annotations

import os
import runpy
import subprocess
import sys
import traceback

import bpy
from bpy_extras.view3d_utils import location_3d_to_region_2d
from mathutils import Vector

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "addon", "blender"))
sys.path.insert(0, os.path.join(ROOT, "tools"))
import standalone  # noqa: E402
import ui_screenshot  # noqa: E402

results: list[tuple[str, bool, str]] = []


def _view():
    win = bpy.context.window_manager.windows[0]
    area = next(a for a in win.screen.areas if a.type == "VIEW_3D")
    region = next(r for r in area.regions if r.type == "WINDOW")
    return win, area, region


def _screen_point(world: Vector) -> tuple[int, int]:
    """X screen pixel of a world point seen in the 3D view (X counts rows from the top)."""
    win, area, region = _view()
    p = location_3d_to_region_2d(region, area.spaces.active.region_3d, world)
    return int(win.x + region.x + p.x), int(win.height - (region.y + p.y) + win.y)


def _click(world: Vector, shift: bool = False) -> None:
    """Click (or Shift+click) the real mouse on a world point."""
    _press(*_screen_point(world), shift)


def _press(x: int, y: int, shift: bool = False) -> None:
    keys = ["keydown", "Shift_L", "sleep", "0.2"] if shift else []
    up = ["sleep", "0.2", "keyup", "Shift_L"] if shift else []
    subprocess.Popen(["xdotool", "mousemove", str(x), str(y), "sleep", "0.3", *keys, "click", "1", *up])


def _selected() -> set[str]:
    return {o.name for o in bpy.context.scene.objects if o.select_get()}


def _check(name: str, ok: bool, detail: str) -> None:
    results.append((name, ok, detail))
    print(f"window_checks: {'PASS' if ok else 'FAIL'} {name}: {detail}", flush=True)


def main() -> None:
    bpy.context.preferences.view.show_splash = False
    standalone.enable_from_source()
    runpy.run_path(os.path.join(ROOT, "scenes", "csg_showcase.py"), run_name="__main__")
    scene = bpy.context.scene
    scene.render.engine = "SDF_RENDER"
    carved = ui_screenshot._node_shape()
    objects = bpy.data.objects
    # world points from the evaluated placements (matrix_world is current once the window has drawn)
    ring_tube = lambda: objects["Ring"].matrix_world @ Vector((0.7, 0.0, 0.0))  # noqa: E731
    blob_low = lambda: objects["Blob.a Sphere"].matrix_world @ Vector((0.0, 0.0, -0.35))  # noqa: E731
    box_corner = lambda: carved.matrix_world @ Vector((-0.75, -0.75, 0.75))  # noqa: E731
    def setup():
        win, area, region = _view()
        area.spaces.active.region_3d.view_perspective = "CAMERA"
        # empties not drawn: Blender's own click-select cannot take a click near their wires, so each
        # selection below is the SDF pick's (and a click on nothing deselects all)
        area.spaces.active.overlay.show_extras = False
        with bpy.context.temp_override(window=win, area=area, region=region):
            bpy.ops.view3d.view_center_camera()
        for o in scene.objects:
            o.select_set(False)

    def ring():
        _click(ring_tube())

    def ring_seen():
        _check("click selects the ring", _selected() == {"Ring"}, f"selected {sorted(_selected())}")
        _click(blob_low(), shift=True)

    def blob_seen():
        _check("shift+click adds the blob's lower sphere", _selected() == {"Ring", "Blob.a Sphere"},
               f"selected {sorted(_selected())}")
        _click(box_corner())

    def carved_seen():
        active = carved.sdf.node_tree.nodes.active
        _check("click on a node-tree object selects it and its Box node",
               _selected() == {"Carved"} and active is not None and active.bl_idname == "SDFNodeBox",
               f"selected {sorted(_selected())}, active node {active.name if active else None}")
        # the frame's lower left shows the ground plane; hidden, nothing of the SDF scene is there
        objects["Ground"].hide_set(True)
        win, area, region = _view()
        _press(win.x + region.x + region.width // 5, win.height - (region.y + region.height // 8) + win.y)

    def sky_seen():
        _check("a click on no SDF surface selects as Blender does", _selected() == set(),
               f"selected {sorted(_selected())}")
        objects["Ground"].hide_set(False)
        for o in scene.objects:
            o.select_set(o is carved)
        bpy.context.view_layer.objects.active = carved  # its Box node is active: four arrows

    def drag_box():
        # the Box's Y half-size arrow: its head on the box's +Y face, pulled outwards by 60 pixels
        head = carved.matrix_world @ Vector((0.0, 0.9, 0.0))
        beyond = carved.matrix_world @ Vector((0.0, 1.4, 0.0))
        (hx, hy), (bx, by) = _screen_point(head), _screen_point(beyond)
        length = max(((bx - hx) ** 2 + (by - hy) ** 2) ** 0.5, 1.0)
        tx, ty = int(hx + 60 * (bx - hx) / length), int(hy + 60 * (by - hy) / length)
        moves = []
        for k in range(1, 7):
            moves += ["mousemove", str(hx + (tx - hx) * k // 6), str(hy + (ty - hy) * k // 6), "sleep", "0.05"]
        subprocess.Popen(["xdotool", "mousemove", str(hx), str(hy), "sleep", "0.3", "mousedown", "1",
                          "sleep", "0.2", *moves, "sleep", "0.2", "mouseup", "1"])

    def dragged():
        size = tuple(round(v, 4) for v in carved.sdf.node_tree.nodes["Box"].size)
        _check("dragging the Box node's Y arrow sets its half size's Y alone",
               size[1] > 0.95 and size[0] == size[2] == 0.9, f"size {size}")
        subprocess.Popen(["xdotool", "key", "ctrl+z"])  # the mouse is still over the 3D view

    def undone():
        # undo reloads the data: Python's references to it are gone, so look it up again
        size = tuple(round(v, 4) for v in bpy.data.objects["Carved"].sdf.node_tree.nodes["Box"].size)
        _check("Ctrl+Z undoes the drag", size == (0.9, 0.9, 0.9), f"size {size}")
        failed = [n for n, ok, _ in results if not ok]
        print(f"window_checks: {len(results) - len(failed)} of {len(results)} passed", flush=True)
        os._exit(1 if failed else 0)

    steps = [setup, ring, ring_seen, blob_seen, carved_seen, sky_seen, drag_box, dragged, undone]
    def run(step):
        try:
            step()
        except Exception:
            traceback.print_exc()
            print(f"window_checks: FAIL {step.__name__} raised", flush=True)
            os._exit(1)

    for i, step in enumerate(steps):
        bpy.app.timers.register(lambda s=step: run(s), first_interval=3.0 + 2.5 * i)


if __name__ == "__main__":
    main()
