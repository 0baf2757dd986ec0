# SPDX-License-Identifier: GPL-3.0-or-later
"""Extension preferences: per-machine defaults of the viewport overlay."""
from __future__ import annotations

import bpy
from bpy.props import IntProperty

# The extension's root package (bl_ext.<repo>.sdf_render), which Blender uses
# as the preferences' key.
ROOT_PACKAGE = __package__.rsplit(".addon.blender", 1)[0]

DEFAULT_PREVIEW_DIVISOR = 4
DEFAULT_VIEWPORT_SAMPLES = 16


class SDF_AP_preferences(bpy.types.AddonPreferences):
    bl_idname = ROOT_PACKAGE

    preview_divisor: IntProperty(
        name="Preview Resolution Divisor", default=DEFAULT_PREVIEW_DIVISOR, min=1, max=16,
        description="The first viewport pass after a change traces at 1/N of the viewport resolution "
                    "(and at most 640x360 rays), so the view stays interactive while you move things")
    viewport_samples: IntProperty(
        name="Viewport Samples", default=DEFAULT_VIEWPORT_SAMPLES, min=1, soft_max=256,
        description="Anti-aliasing samples a still viewport accumulates before it stops refining, "
                    "for scenes whose own Viewport Samples setting is 0")

    def draw(self, context):
        col = self.layout.column()
        col.use_property_split = True
        col.prop(self, "preview_divisor")
        col.prop(self, "viewport_samples")


def _prefs():
    addon = bpy.context.preferences.addons.get(ROOT_PACKAGE)
    return addon.preferences if addon is not None else None


def preview_divisor() -> int:
    p = _prefs()
    return p.preview_divisor if p is not None else DEFAULT_PREVIEW_DIVISOR


def viewport_samples() -> int:
    p = _prefs()
    return p.viewport_samples if p is not None else DEFAULT_VIEWPORT_SAMPLES


_classes = (SDF_AP_preferences,)


def register() -> None:
    for c in _classes:
        bpy.utils.register_class(c)


def unregister() -> None:
    for c in reversed(_classes):
        bpy.utils.unregister_class(c)
