# SPDX-License-Identifier: GPL-3.0-or-later
"""Output layer: image files through OpenImageIO (or Blender's image API where it is absent)."""
