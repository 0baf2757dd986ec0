# SPDX-License-Identifier: GPL-3.0-or-later
"""Click-to-select: the SDF object under a 3D view's pixel.

The renderer traces that one pixel (a 1 x 1 view through it,
core/frame.pick_projection) with a program that also writes the pick id of
the surface it hits (codegen ``ids``): the top-level leaf or instance whose
weight dominates there, the one whose color the pixel shows. A leaf of an
object tree selects its own object; a collection instance or node-tree
object, the object that places it.
"""
from __future__ import annotations

import dataclasses
from typing import Optional

import bpy
import numpy as np

from ..core.codegen import generate_chosen
from ..core.frame import View, pick_projection
from ..core.ir import Instance, Operation, SceneTree, transformed
from ..core.rebase import focus_point
from ..gpu.renderer import get_renderer
from . import overlay, read_scene

# The pick programs of each scene's last viewport read, by (session_uid, what they
# draw: "" the scene, else a node-tree object's name): (read, program).
_programs: dict[tuple, tuple] = {}


def _program(scene, prep, part: str, tree: SceneTree):
    cached = _programs.get((scene.session_uid, part))
    if cached is None or cached[0] is not prep:
        settings = scene.sdf
        program = generate_chosen(tree, interactive=True, shared_start=False, albedo_out=True, ids=True,
                                  step_method=settings.step_method, cull=settings.culling,
                                  normal_method=settings.normal_method, lamps=frozenset())
        cached = _programs[(scene.session_uid, part)] = (prep, program)
    return cached[1]


def pick(scene: bpy.types.Scene, view_matrix, projection_matrix, width: int, height: int,
         x: int, y: int) -> Optional[str]:
    """The name of the object whose SDF surface the pixel ``(x, y)`` (from
    the region's bottom left) shows, or None where it shows none."""
    dg = read_scene.depsgraph_for(scene)
    prep = overlay.prepare(scene, dg)
    if prep.full is None:
        return None
    return _trace(scene, prep, _program(scene, prep, "", prep.tree), view_matrix, projection_matrix, width,
                  height, x, y)


def _instance(nodes, name: str) -> Optional[Instance]:
    for n in nodes:
        if isinstance(n, Instance) and n.name == name:
            return n
        if isinstance(n, Operation):
            found = _instance(n.children, name)
            if found is not None:
                return found
    return None


def pick_node(scene: bpy.types.Scene, obj, view_matrix, projection_matrix, width: int, height: int,
              x: int, y: int) -> Optional[str]:
    """For a node-tree object, the name of the node of its tree whose part
    the pixel shows: a shape node, or the Group or modifier node holding
    it (the node the object's own tree shows); None elsewhere."""
    tree = obj.sdf.node_tree if obj.sdf.kind == "NODES" else None
    if tree is None:
        return None
    dg = read_scene.depsgraph_for(scene)
    prep = overlay.prepare(scene, dg)
    inst = _instance(prep.tree.roots, obj.name)
    if inst is None or inst.modifier is not None:
        return None
    # the tree's own nodes as parts: its roots placed by the object, groups and modifiers kept whole
    own = SceneTree([transformed(r, inst.matrix) for r in inst.assembly.roots])
    name = _trace(scene, prep, _program(scene, prep, obj.name, own), view_matrix, projection_matrix, width,
                  height, x, y)
    prefix = f"{tree.name} > "
    return name[len(prefix):] if name is not None and name.startswith(prefix) else None


def _trace(scene, prep, program, view_matrix, projection_matrix, width: int, height: int,
           x: int, y: int) -> Optional[str]:
    vm = np.array([list(r) for r in view_matrix], dtype=np.float64)
    pm = np.array([list(r) for r in projection_matrix], dtype=np.float64)
    c2w = np.linalg.inv(vm)
    view = View(c2w, pick_projection(pm, width, height, x, y), 1, 1, focus_point(c2w, prep.center))
    lighting = dataclasses.replace(prep.light, lamps=())  # the read's World; no lamps: the id needs no light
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
    if obj is None or view_layer.objects.get(obj.name) != obj or obj.hide_select \
            or not obj.visible_get(view_layer=view_layer):
        return False
    if extend:
        obj.select_set(not obj.select_get(view_layer=view_layer), view_layer=view_layer)
        if obj.select_get(view_layer=view_layer):
            view_layer.objects.active = obj
        return True
    for other in view_layer.objects:
        if other != obj and other.select_get(view_layer=view_layer):
            other.select_set(False, view_layer=view_layer)
    obj.select_set(True, view_layer=view_layer)
    view_layer.objects.active = obj
    return True


def select_node(tree, name: str) -> bool:
    """Make the node ``name`` of ``tree`` the selected, active one (as a
    click in the node editor does)."""
    node = tree.nodes.get(name)
    if node is None:
        return False
    for other in tree.nodes:
        other.select = other == node
    tree.nodes.active = node
    return True


def free() -> None:
    _programs.clear()
