# SPDX-License-Identifier: GPL-3.0-or-later
"""Gizmos in the 3D view: drag the active SDF object's blend radius or
radius, as Blender's own light gizmos drag a lamp's size.

An operation shows an arrow along its X axis whose length is its Blend
(world units, so the arrow ignores the object's scale); a sphere, torus,
cylinder or capsule one whose length is its Radius (local units: the arrow
scales with the object, and ends on the surface of an unrotated sphere).
Dragging edits the property itself, so it is undoable and animatable like
a drag in the panel.
"""
from __future__ import annotations

from typing import Optional

import bpy
from mathutils import Matrix

RADIUS_SHAPES = ("SPHERE", "TORUS", "CYLINDER", "CAPSULE")


def gizmo_target(obj) -> Optional[tuple[str, Matrix]]:
    """The property of ``obj.sdf`` the gizmo drags and the gizmo's matrix
    (its arrow along the matrix's X axis), or None where it has none."""
    if obj is None:
        return None
    s = obj.sdf
    world = obj.matrix_world
    if s.kind == "OPERATION":
        loc, rot, _ = world.decompose()
        return "blend", Matrix.LocRotScale(loc, rot, None) @ Matrix.Rotation(1.5707963267948966, 4, "Y")
    if s.kind == "PRIMITIVE" and s.primitive in RADIUS_SHAPES:
        return "radius", world.copy() @ Matrix.Rotation(1.5707963267948966, 4, "Y")
    return None


class SDF_GGT_values(bpy.types.GizmoGroup):
    bl_idname = "SDF_GGT_values"
    bl_label = "SDF Blend and Radius"
    bl_space_type = "VIEW_3D"
    bl_region_type = "WINDOW"
    bl_options = {"3D", "PERSISTENT"}

    @classmethod
    def poll(cls, context) -> bool:
        obj = context.object
        return context.mode == "OBJECT" and gizmo_target(obj) is not None and not obj.hide_viewport

    def setup(self, context) -> None:
        gz = self.gizmos.new("GIZMO_GT_arrow_3d")
        gz.draw_style = "BOX"
        gz.color = (0.39, 0.78, 0.86)
        gz.alpha = 0.6
        gz.color_highlight = (0.6, 0.9, 1.0)
        gz.alpha_highlight = 1.0
        self.arrow = gz
        self.refresh(context)

    def refresh(self, context) -> None:
        obj = context.object
        target = gizmo_target(obj)
        if target is None:
            return
        prop, matrix = target
        self.arrow.target_set_prop("offset", obj.sdf, prop)
        self.arrow.matrix_basis = matrix


_classes = (SDF_GGT_values,)


def register() -> None:
    for c in _classes:
        bpy.utils.register_class(c)


def unregister() -> None:
    for c in reversed(_classes):
        bpy.utils.unregister_class(c)
