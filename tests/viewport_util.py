# SPDX-License-Identifier: GPL-3.0-or-later
"""Driving the viewport overlay headless: the startup file's 3D view, an
offscreen target, draw_view3d for meshes and the overlay's draw_view."""
from __future__ import annotations

import bpy
import gpu
import numpy as np
from mathutils import Matrix


def view3d():
    """(space, region, rv3d) of the Layout screen's 3D view."""
    screen = bpy.data.screens["Layout"]
    area = next(a for a in screen.areas if a.type == "VIEW_3D")
    region = next(r for r in area.regions if r.type == "WINDOW")
    space = area.spaces.active
    return space, region, space.region_3d


def to_np(m) -> np.ndarray:
    return np.array([list(r) for r in m], dtype=np.float64)


def read_target(width: int, height: int) -> tuple[np.ndarray, np.ndarray]:
    """Colour (H, W, 4) and window depth (H, W) of the bound framebuffer, rows top to bottom."""
    fb = gpu.state.active_framebuffer_get()
    c = np.array(fb.read_color(0, 0, width, height, 4, 0, "FLOAT").to_list(), dtype=np.float64).reshape(height, width, 4)
    d = np.array(fb.read_depth(0, 0, width, height).to_list(), dtype=np.float64).reshape(height, width)
    return c[::-1], d[::-1]


def overlay_frame(overlay, scene, vm, pm, width, height, state, passes=1, meshes=False, space=None, region=None,
                  budget=float("inf"), sdf=True):
    """Run ``passes`` overlay draws into an offscreen (over the mesh scene if
    ``meshes``; ``sdf=False`` draws only the meshes) and read the last one
    back. With the default unlimited budget every draw completes one pass."""
    off = gpu.types.GPUOffScreen(width, height)
    if meshes:  # draw_view3d needs the scene's depsgraph to exist (it crashes otherwise)
        with bpy.context.temp_override(scene=scene, view_layer=scene.view_layers[0]):
            bpy.context.evaluated_depsgraph_get()
    try:
        for _ in range(passes):
            if meshes:
                off.draw_view3d(scene, scene.view_layers[0], space, region, Matrix(vm.tolist()), Matrix(pm.tolist()))
            with off.bind():
                if not meshes:
                    fb = gpu.state.active_framebuffer_get()
                    fb.clear(color=(0.0, 0.0, 0.0, 0.0), depth=1.0)
                if sdf:
                    overlay.draw_view(scene, vm, pm, width, height, state, budget=budget)
                color, depth = read_target(width, height)
    finally:
        off.free()
    return color, depth


def window_to_planar(depth: np.ndarray, pm: np.ndarray) -> np.ndarray:
    """Planar camera depth from window depth in [0, 1] (OpenGL convention)."""
    ndc = 2.0 * depth - 1.0
    if abs(pm[3, 3]) < 0.5:  # perspective
        return pm[2, 3] / (ndc + pm[2, 2])
    return (ndc - pm[2, 3]) / -pm[2, 2]


def matrix_rays(vm: np.ndarray, pm: np.ndarray, width: int, height: int):
    """Pixel-centre rays (rows top to bottom) by unprojecting the inverse
    view-projection matrix, independently of the add-on's camera code."""
    inv = np.linalg.inv(pm @ vm)
    xs = (np.arange(width) + 0.5) / width * 2 - 1
    ys = 1 - (np.arange(height) + 0.5) / height * 2
    X, Y = np.meshgrid(xs, ys)
    def unproject(z):
        h = np.stack([X, Y, np.full_like(X, z), np.ones_like(X)], -1) @ inv.T
        return h[..., :3] / h[..., 3:]
    a, b = unproject(-1.0), unproject(1.0)
    d = b - a
    return a, d / np.linalg.norm(d, axis=-1, keepdims=True)


def planar_from_view(vm: np.ndarray, points: np.ndarray) -> np.ndarray:
    return -(points @ vm[:3, :3].T + vm[:3, 3])[..., 2]
