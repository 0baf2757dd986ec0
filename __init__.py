# SPDX-License-Identifier: GPL-3.0-or-later
"""SDF Render: sphere-traced signed distance function scenes in Blender.

Extension entry point; everything lives in ``addon/``.
"""
from .addon.blender import register, unregister

__all__ = ("register", "unregister")
