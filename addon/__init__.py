# SPDX-License-Identifier: GPL-3.0-or-later
"""SDF renderer package. Layers: core (pure Python), gpu, output, blender (glue).

Importing this package imports nothing from Blender, so the core can be used
and tested in plain Python.
"""
