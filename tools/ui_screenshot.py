# SPDX-License-Identifier: GPL-3.0-or-later
"""The README's pictures of Blender's own window: the CSG showcase drawn by
the SDF overlay in a 3D view, with an SDF node editor under it showing the
tree of one of its shapes.

It needs a Blender binary with a window (the bpy wheel has none) and an X
display; ``xwd`` (x11-apps) takes the picture, since Blender's own
``screen.screenshot`` reads a black front buffer under Xvfb. Run from the
tree's root::

    Xvfb :99 -screen 0 1920x1080x24 &
    DISPLAY=:99 blender --factory-startup --python tools/ui_screenshot.py -- --out docs/ui.png

It enables the extension from this tree, builds the scene, lays the window
out, waits ``--seconds`` for the overlay to gather samples, writes the PNG
(to a temporary name, renamed into place) and quits. The docs'
``ui.png`` came from Debian trixie's Blender 4.3.2 (Python 3.13) on Xvfb and
llvmpipe: docs/dev/compatibility.md says how that Blender was set up.
"""
from __future__ import annotations

import argparse
import math
import os
import subprocess
import sys

import bpy
import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "addon", "blender"))
import standalone  # noqa: E402


def _args() -> argparse.Namespace:
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    p = argparse.ArgumentParser(prog="ui_screenshot.py")
    p.add_argument("--out", default=os.path.join(ROOT, "docs", "ui.png"), help="the PNG to write")
    p.add_argument("--seconds", type=float, default=40.0, help="how long the overlay gathers samples first")
    return p.parse_args(argv)


def _node_shape() -> bpy.types.Object:
    """The showcase's carved box, rebuilt as a node tree: a rounded box minus a sphere."""
    for name in ("Carved.a Box", "Carved.b Sphere", "Carved"):
        bpy.data.objects.remove(bpy.data.objects[name])
    tree = bpy.data.node_groups.new("Carved Box", "SDFNodeTree")
    out = tree.nodes.new("SDFNodeOutput")
    cut = tree.nodes.new("SDFNodeDifference")
    box = tree.nodes.new("SDFNodeBox")
    ball = tree.nodes.new("SDFNodeSphere")
    move = tree.nodes.new("SDFNodeTransform")
    box.size, box.rounding, ball.radius, move.translation = (0.9, 0.9, 0.9), 0.1, 1.15, (0.2, -0.2, 0.25)
    out.location, cut.location = (310, 0), (70, 0)
    box.location, ball.location, move.location = (-170, -90), (-650, -20), (-420, 0)
    tree.links.new(ball.outputs[0], move.inputs[0])
    for first, second in ((move, box), (box, move)):  # the box must come first (top) in the multi-input socket
        tree.links.new(first.outputs[0], cut.inputs[0])
        tree.links.new(second.outputs[0], cut.inputs[0])
        if cut.inputs[0].links[0].from_node == box:
            break
        for link in list(cut.inputs[0].links):
            tree.links.remove(link)
    tree.links.new(cut.outputs[0], out.inputs[0])
    for node in tree.nodes:
        node.select, node.width = False, 170
    obj = bpy.data.objects.new("Carved", None)
    bpy.context.scene.collection.objects.link(obj)
    obj.location = (-2.2, 0.5, 1.0)
    obj.sdf.kind, obj.sdf.node_tree = "NODES", tree
    return obj


def _layout(shape: bpy.types.Object) -> None:
    win = bpy.context.window_manager.windows[0]
    screen = win.screen
    view = next(a for a in screen.areas if a.type == "VIEW_3D")
    before = set(screen.areas[:])
    with bpy.context.temp_override(window=win, screen=screen, area=view,
                                   region=next(r for r in view.regions if r.type == "WINDOW")):
        bpy.ops.screen.area_split(direction="HORIZONTAL", factor=0.45)
    new = next(a for a in screen.areas if a not in before)
    lower = min((view, new), key=lambda a: a.y)
    upper = view if lower is new else new
    lower.ui_type = "SDFNodeTree"
    lower.spaces.active.node_tree = shape.sdf.node_tree
    lower.spaces.active.show_region_ui = False
    upper.ui_type = "VIEW_3D"
    space = upper.spaces.active
    space.shading.type = "SOLID"
    space.region_3d.view_perspective = "CAMERA"
    for obj in bpy.context.scene.objects:
        obj.select_set(obj is shape)
    bpy.context.view_layer.objects.active = shape


def _properties_tab() -> None:
    """The Render tab, where the engine's panels are."""
    for area in bpy.context.window_manager.windows[0].screen.areas:
        if area.type == "PROPERTIES":
            area.spaces.active.context = "RENDER"


def _frame_views() -> None:
    win = bpy.context.window_manager.windows[0]
    for area in win.screen.areas:
        region = next(r for r in area.regions if r.type == "WINDOW")
        with bpy.context.temp_override(window=win, screen=win.screen, area=area, region=region):
            if area.type == "NODE_EDITOR":
                bpy.ops.node.view_all()
            elif area.type == "VIEW_3D":
                bpy.ops.view3d.view_center_camera()


def _xwd_pixels(raw: bytes) -> np.ndarray:
    """RGB rows, top first, of an ``xwd`` dump of a 24-bit TrueColor screen
    (the X Window Dump header: 25 big-endian 32-bit fields, the window name,
    then 12 bytes per colormap entry)."""
    head = np.frombuffer(raw[:100], dtype=">u4")
    size, width, height, byte_order, bpp, stride, ncolors = (int(head[i]) for i in (0, 4, 5, 7, 11, 12, 19))
    if bpp != 32:
        raise RuntimeError(f"xwd gave {bpp} bits per pixel; the tool reads 32 (a 24-bit Xvfb screen)")
    data = np.frombuffer(raw[size + 12 * ncolors:], dtype=np.uint8)[:height * stride].reshape(height, stride)
    px = data[:, :width * 4].reshape(height, width, 4)
    return px[..., [2, 1, 0]] if byte_order == 0 else px[..., [1, 2, 3]]


def _capture(path: str) -> None:
    dump = subprocess.run(["xwd", "-root", "-silent"], capture_output=True, check=True).stdout
    rgb = _xwd_pixels(dump)
    h, w = rgb.shape[:2]
    img = bpy.data.images.new("sdf_ui_screenshot", w, h, alpha=False)
    rgba = np.ones((h, w, 4), dtype=np.float32)
    rgba[..., :3] = rgb[::-1] / 255.0
    img.pixels.foreach_set(rgba.ravel())
    img.file_format = "PNG"
    tmp = os.path.join(os.path.dirname(os.path.abspath(path)), "." + os.path.basename(path) + ".tmp.png")
    img.filepath_raw = tmp
    img.save()
    os.replace(tmp, path)
    print(f"ui_screenshot: wrote {path} ({w}x{h})", flush=True)


def main() -> None:
    args = _args()
    bpy.context.preferences.view.show_splash = False
    standalone.enable_from_source()
    import runpy
    runpy.run_path(os.path.join(ROOT, "scenes", "csg_showcase.py"), run_name="__main__")
    scene = bpy.context.scene
    scene.render.engine = "SDF_RENDER"
    scene.sdf.show_in_viewport = True
    shape = _node_shape()

    def layout():
        _layout(shape)
        return None

    def frame():
        _properties_tab()
        _frame_views()
        return None

    def finish():
        try:
            _capture(args.out)
        finally:
            bpy.ops.wm.quit_blender()
        return None

    bpy.app.timers.register(layout, first_interval=1.0)
    bpy.app.timers.register(frame, first_interval=3.0)
    bpy.app.timers.register(frame, first_interval=5.0)  # again, once the split areas have their sizes
    bpy.app.timers.register(finish, first_interval=3.0 + args.seconds)


if __name__ == "__main__":
    main()
