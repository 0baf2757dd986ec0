# SPDX-License-Identifier: GPL-3.0-or-later
"""Click-to-select: the SDF object under a 3D view's pixel.

The renderer traces that one pixel (a 1 x 1 view through it,
core/frame.pick_projection) with a program that also writes the pick id of
the surface it hits (codegen ``ids``): the top-level leaf or instance whose
weight dominates there, the one whose colour the pixel shows. A leaf of an
object tree selects its own object; a collection instance or node-tree
object, the object that places it.
"""
from __future__ import annotations

from typing import Optional

import bpy
import numpy as np

from ..core.codegen import generate_chosen
from ..core.frame import View, pick_projection
from ..core.rebase import focus_point
from ..gpu.renderer import get_renderer
from . import overlay, read_scene

# The pick program of each scene's last viewport read (by session_uid): (read, program).
_programs: dict[int, tuple] = {}


def pick(scene: bpy.types.Scene, view_matrix, projection_matrix, width: int, height: int,
         x: int, y: int) -> Optional[str]:
    """The name of the object whose SDF surface the pixel ``(x, y)`` (from
    the region's bottom left) shows, or None where it shows none."""
    dg = read_scene.depsgraph_for(scene)
    prep = overlay.prepare(scene, dg)
    if prep.full is None:
        return None
    cached = _programs.get(scene.session_uid)
    if cached is None or cached[0] is not prep:
        settings = scene.sdf
        program = generate_chosen(prep.tree, interactive=True, shared_start=False, albedo_out=True, ids=True,
                                  step_method=settings.step_method, cull=settings.culling,
                                  normal_method=settings.normal_method, lamps=frozenset())
        cached = _programs[scene.session_uid] = (prep, program)
    program = cached[1]
    vm = np.array([list(r) for r in view_matrix], dtype=np.float64)
    pm = np.array([list(r) for r in projection_matrix], dtype=np.float64)
    c2w = np.linalg.inv(vm)
    view = View(c2w, pick_projection(pm, width, height, x, y), 1, 1, focus_point(c2w, prep.centre))
    lighting = read_scene.lighting(scene, dg)
    lighting.lamps = ()
    result = get_renderer().render(program, view, read_scene.trace_settings(scene), lighting)
    pick_id = int(result.ids[0, 0])
    if pick_id <= 0 or pick_id > len(program.id_names):
        return None
    return program.id_names[pick_id - 1]


def select_object(view_layer, obj, extend: bool = False) -> bool:
    """Select ``obj`` as a click in the 3D view does: alone and active, or
    with ``extend`` toggled into the selection (active when selected).
    False where it cannot be selected (not in the view layer, hidden or
    unselectable)."""
    if obj is None or view_layer.objects.get(obj.name) is not obj or obj.hide_select \
            or not obj.visible_get(view_layer=view_layer):
        return False
    if extend:
        obj.select_set(not obj.select_get(view_layer=view_layer), view_layer=view_layer)
        if obj.select_get(view_layer=view_layer):
            view_layer.objects.active = obj
        return True
    for other in view_layer.objects:
        if other is not obj and other.select_get(view_layer=view_layer):
            other.select_set(False, view_layer=view_layer)
    obj.select_set(True, view_layer=view_layer)
    view_layer.objects.active = obj
    return True


def free() -> None:
    _programs.clear()
