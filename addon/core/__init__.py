# SPDX-License-Identifier: GPL-3.0-or-later
"""Pure-Python core: the SDF tree, GLSL generation and numeric helpers (no bpy)."""
