# SPDX-License-Identifier: GPL-3.0-or-later
"""Blender glue: properties, scene reading, operators, menus, CLI command.

Classes are registered from explicit tuples and unregistered in reverse.
"""
from __future__ import annotations

import bpy

from . import cli, engine, gizmos, nodes, operators, overlay, pick, prefs, props, proxy, ui
from ..gpu.renderer import free_renderer

_modules = (prefs, props, nodes, operators, ui, gizmos, overlay, proxy, engine)


def register() -> None:
    for m in _modules:
        m.register()
    cli.register()


def unregister() -> None:
    cli.unregister()
    for m in reversed(_modules):
        m.unregister()
    pick.free()
    free_renderer()
