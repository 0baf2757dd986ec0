# SPDX-License-Identifier: GPL-3.0-or-later
"""Output layer: image files through OpenImageIO."""
