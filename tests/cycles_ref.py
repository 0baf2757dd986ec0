# SPDX-License-Identifier: GPL-3.0-or-later
"""Cycles as the reference for light and materials: the mesh twin of an
SDF test scene (the same camera, lamps and World, meshes for its spheres
and planes with Principled materials of the same albedo, specular and
roughness) rendered by Cycles on the CPU with direct light only, read back
as float radiance."""
from __future__ import annotations

import os
import tempfile

import bmesh
import bpy
import numpy as np
import OpenImageIO as oiio
from mathutils import Matrix

# A ball's tessellation: its silhouette lies within R (1 - cos(pi / 128))
# = 3e-4 R of the sphere, its interpolated normals closer still (a finer
# one took 3.4 s to build at 256 x 128 and changed no figure of the tests).
SPHERE_SEGMENTS = (128, 64)


def _material(name, albedo, specular, roughness):
    mat = bpy.data.materials.new(name)
    if mat.node_tree is None:  # 4.x: nodes only when asked for
        mat.use_nodes = True
    bsdf = next(n for n in mat.node_tree.nodes if n.type == "BSDF_PRINCIPLED")
    bsdf.inputs["Base Color"].default_value = (*albedo, 1.0)
    bsdf.inputs["IOR"].default_value = 1.5
    bsdf.inputs["Specular IOR Level"].default_value = specular
    bsdf.inputs["Roughness"].default_value = roughness
    return mat


def _mesh(name, kind, matrix):
    me = bpy.data.meshes.new(name)
    bm = bmesh.new()
    if kind == "SPHERE":
        bmesh.ops.create_uvsphere(bm, u_segments=SPHERE_SEGMENTS[0], v_segments=SPHERE_SEGMENTS[1], radius=1.0)
        for f in bm.faces:
            f.smooth = True
    else:  # a plane: a large square (the SDF's is infinite; the views see less of it)
        s = 200.0
        verts = [bm.verts.new(v) for v in ((-s, -s, 0.0), (s, -s, 0.0), (s, s, 0.0), (-s, s, 0.0))]
        bm.faces.new(verts)
    bm.to_mesh(me)
    bm.free()
    ob = bpy.data.objects.new(name, me)
    ob.matrix_basis = Matrix([list(r) for r in np.asarray(matrix, dtype=np.float64)])  # no parent: its placement
    return ob


class Twin:
    """The mesh twin of ``scene``: ``shapes`` are (kind, 4x4 matrix of the
    unit sphere or plane, albedo, specular, roughness); it shares the
    scene's camera, lamps (hidden from the camera, as the SDF renderer
    draws none) and World."""

    def __init__(self, scene, shapes, samples: int = 256, seed: int = 1):
        self.scene = scene
        twin = self.twin = bpy.data.scenes.new(f"{scene.name} (Cycles)")
        twin.render.engine = "CYCLES"
        c = twin.cycles
        c.device = "CPU"
        c.samples = samples
        c.use_adaptive_sampling = False
        c.use_denoising = False
        c.seed = seed
        c.max_bounces = c.diffuse_bounces = c.glossy_bounces = c.transmission_bounces = 0
        c.transparent_max_bounces = 0
        c.sample_clamp_direct = c.sample_clamp_indirect = 0.0
        c.light_sampling_threshold = 0.0
        # a box filter of one pixel, as the SDF renderer's samples spread over the pixel
        c.pixel_filter_type = "BOX"
        c.filter_width = 1.0
        twin.render.resolution_x, twin.render.resolution_y = scene.render.resolution_x, scene.render.resolution_y
        twin.render.resolution_percentage = 100
        twin.render.film_transparent = scene.render.film_transparent
        twin.world = scene.world
        twin.camera = scene.camera
        twin.collection.objects.link(scene.camera)
        self.lamps = [o for o in scene.objects if o.type == "LIGHT" and not o.hide_render]
        for lamp in self.lamps:
            twin.collection.objects.link(lamp)
            lamp.visible_camera = False
        self.made = []
        for i, (kind, matrix, albedo, specular, roughness) in enumerate(shapes):
            ob = _mesh(f"twin {i}", kind, matrix)
            ob.data.materials.append(_material(f"twin {i}", albedo, specular, roughness))
            twin.collection.objects.link(ob)
            self.made.append(ob)

    def render(self) -> np.ndarray:
        """Cycles' float RGBA, rows top to bottom."""
        ims = self.twin.render.image_settings
        if hasattr(ims, "media_type"):  # 5.0
            ims.media_type = "IMAGE"
        ims.file_format = "OPEN_EXR"
        ims.color_depth = "32"
        with tempfile.TemporaryDirectory() as tmp:
            path = os.path.join(tmp, "cycles.exr")
            with bpy.context.temp_override(scene=self.twin):
                bpy.ops.render.render(scene=self.twin.name)
            bpy.data.images["Render Result"].save_render(path, scene=self.twin)
            inp = oiio.ImageInput.open(path)
            spec = inp.spec()
            px = np.asarray(inp.read_image(0, 0, 0, spec.nchannels, oiio.FLOAT)).reshape(
                spec.height, spec.width, spec.nchannels)
            inp.close()
        return px.astype(np.float64)

    def remove(self) -> None:
        meshes = [o.data for o in self.made]
        materials = [m for me in meshes for m in me.materials]
        bpy.data.batch_remove(self.made)
        bpy.data.batch_remove(meshes + materials)
        for lamp in self.lamps:
            lamp.visible_camera = True
        bpy.data.scenes.remove(self.twin)


def edges(image: np.ndarray, jump: float = 0.15) -> np.ndarray:
    """Pixels next to a sharp change (a shadow's or silhouette's edge):
    where a neighbour differs by more than ``jump`` of the larger value,
    grown by one pixel."""
    y = image[..., :3].mean(axis=-1)
    pad = np.pad(y, 1, mode="edge")
    h, w = y.shape
    out = np.zeros((h, w), bool)
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            n = pad[1 + dy:1 + dy + h, 1 + dx:1 + dx + w]
            out |= np.abs(n - y) > jump * np.maximum(np.maximum(n, y), 1e-6)
    grown = np.pad(out, 1)
    return np.any([grown[1 + dy:1 + dy + h, 1 + dx:1 + dx + w] for dy in (-1, 0, 1) for dx in (-1, 0, 1)], axis=0)
