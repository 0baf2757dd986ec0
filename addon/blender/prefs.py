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
DEFAULT_REDRAW_BUDGET_MS = 40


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

    redraw_budget_ms: IntProperty(
        name="Refinement Budget (ms)", default=DEFAULT_REDRAW_BUDGET_MS, min=5, soft_max=500,
        description="Milliseconds of tracing a still viewport may spend per redraw while it refines; a "
                    "full-quality pass is spread over several redraws when it takes longer, so Blender stays "
                    "responsive on slow GPUs and heavy scenes")

    def draw(self, context):
        col = self.layout.column()
        col.use_property_split = True
        col.prop(self, "preview_divisor")
        col.prop(self, "viewport_samples")
        col.prop(self, "redraw_budget_ms")


def _prefs():
    addon = bpy.context.preferences.addons.get(ROOT_PACKAGE)
    return addon.preferences if addon is not None else None


def preview_divisor() -> int:
    p = _prefs()
    return p.preview_divisor if p is not None else DEFAULT_PREVIEW_DIVISOR


def viewport_samples() -> int:
    p = _prefs()
    return p.viewport_samples if p is not None else DEFAULT_VIEWPORT_SAMPLES


def redraw_budget() -> float:
    """Seconds of refinement work per viewport redraw."""
    p = _prefs()
    return (p.redraw_budget_ms if p is not None else DEFAULT_REDRAW_BUDGET_MS) / 1000.0


_classes = (SDF_AP_preferences,)


def register() -> None:
    for c in _classes:
        bpy.utils.register_class(c)


def unregister() -> None:
    for c in reversed(_classes):
        bpy.utils.unregister_class(c)
