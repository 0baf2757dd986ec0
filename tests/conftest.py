# SPDX-License-Identifier: GPL-3.0-or-later
"""Shared fixtures: the extension enabled from this source tree (through the
same path as ./sdf), and throw-away scenes built with the public API."""
from __future__ import annotations

import importlib
import math
import os
import sys

import numpy as np
import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))


@pytest.fixture(scope="session")
def ext():
    """The enabled extension package (bl_ext.sdf_dev.sdf_render)."""
    from addon.blender import standalone

    return standalone.enable_from_source()


@pytest.fixture(scope="session")
def ext_mod(ext):
    """Import a submodule of the enabled extension: ext_mod('addon.gpu.renderer')."""
    def get(name: str):
        return importlib.import_module(f"{ext.__name__}.{name}")

    return get


class SceneBuilder:
    """Builds a scene through the public API (objects + obj.sdf)."""

    def __init__(self, name: str):
        import bpy

        self.bpy = bpy
        self.scene = bpy.data.scenes.new(name)
        self.objects = []

    def empty(self, name, kind, location=(0, 0, 0), rotation=(0, 0, 0), scale=(1, 1, 1), parent=None, **props):
        obj = self.bpy.data.objects.new(name, None)
        self.scene.collection.objects.link(obj)
        obj.location, obj.rotation_euler, obj.scale = location, rotation, scale
        obj.parent = parent
        obj.sdf.kind = kind
        for k, v in props.items():
            setattr(obj.sdf, k, v)
        self.objects.append(obj)
        return obj

    def camera(self, location, rotation, lens=50.0, ortho_scale=None, width=320, height=240, **data):
        cam = self.bpy.data.objects.new(f"{self.scene.name}.cam", self.bpy.data.cameras.new(f"{self.scene.name}.cam"))
        self.scene.collection.objects.link(cam)
        cam.location, cam.rotation_euler = location, rotation
        cam.data.lens = lens
        if ortho_scale is not None:
            cam.data.type = "ORTHO"
            cam.data.ortho_scale = ortho_scale
        for k, v in data.items():
            setattr(cam.data, k, v)
        self.scene.camera = cam
        self.scene.render.resolution_x, self.scene.render.resolution_y = width, height
        self.scene.render.resolution_percentage = 100
        self.objects.append(cam)
        return cam

    def update(self):
        """Bring matrix_world of every object up to date (parenting, constraints)."""
        layer = self.scene.view_layers[0]
        with self.bpy.context.temp_override(scene=self.scene, view_layer=layer):
            layer.update()

    def remove(self):
        # one batch: removing 10,000 objects one by one takes half a minute
        datas = [o.data for o in self.objects if o.data is not None]
        self.bpy.data.batch_remove(self.objects)
        self.bpy.data.batch_remove([d for d in datas if d.users == 0])
        self.bpy.data.scenes.remove(self.scene)


@pytest.fixture
def builder(ext, request):
    b = SceneBuilder(f"test_{request.node.name}"[:60])
    yield b
    b.remove()


def look_at(location, target):
    """Euler XYZ rotation (radians) of a camera at ``location`` looking at ``target``."""
    d = np.asarray(target, float) - np.asarray(location, float)
    d /= np.linalg.norm(d)
    pitch = math.atan2(math.hypot(d[0], d[1]), -d[2])
    yaw = math.atan2(d[1], d[0]) - math.pi / 2
    return (pitch, 0.0, yaw)
