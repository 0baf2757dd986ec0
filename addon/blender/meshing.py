# SPDX-License-Identifier: GPL-3.0-or-later
"""Convert to Mesh: the scene's field, as the generated program's map()
evaluates it on the GPU (the probe entry: no second implementation of the
scene), dual-contoured by core/mesher.py. Used by the Convert to Mesh
operator and ``sdf mesh``."""
from __future__ import annotations

import hashlib
from typing import Callable, Optional

import bpy
import numpy as np

from ..core import mesher, tree_data
from ..core.bounds import bound, enclose, thin_leaves
from ..core.codegen import choose_variant, generate
from ..core.ir import SceneTree, resolved_surfaces
from ..gpu.renderer import get_renderer
from . import read_scene

DEFAULT_RESOLUTION = 128
PROBE_CHUNK = 1 << 20  # points a probe draw evaluates (a 256 x 4,096 target)
MARGIN_VOXELS = 2  # grid nodes beyond the bounds, so the surface never touches the box


class MeshingError(ValueError):
    """Bad input for meshing: the message names the object or option."""


def _roots(scene, object_name: Optional[str]) -> SceneTree:
    dg = read_scene.depsgraph_for(scene)
    tree = read_scene.read_tree(scene, dg, for_render=True)
    fatal = [p for p in tree.problems if p.fatal]
    if fatal:
        raise MeshingError(f"object '{fatal[0].name}': {fatal[0].message}")
    roots = tree.roots
    if object_name is not None:
        roots = [r for r in roots if r.name == object_name]
        if not roots:
            raise MeshingError(f"object '{object_name}' is not an SDF root drawn in this scene (its top object "
                               "or a node-tree object)")
    if not roots:
        raise MeshingError("nothing to mesh: the scene has no SDF objects that render")
    return SceneTree(roots, tree.problems)


def scene_bounds(tree: SceneTree) -> tuple[np.ndarray, np.ndarray]:
    """A box around every root's bounding sphere; refuses an unbounded root."""
    spheres = []
    for r in tree.roots:
        b = bound(r)
        if b is None:
            raise MeshingError(f"object '{r.name}' is unbounded (a plane, custom GLSL, or a cut of one): "
                               "give the box to mesh (--bounds), or mesh another object with --object")
        spheres.append(b)
    center, radius = enclose(spheres)
    center = np.asarray(center, dtype=np.float64)
    return center - radius, center + radius


def _chunked(probe, program, origin, width: int):
    def field(points: np.ndarray) -> np.ndarray:
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        out = np.empty((len(pts), width))
        for s in range(0, len(pts), PROBE_CHUNK):
            out[s: s + PROBE_CHUNK] = probe(program, pts[s: s + PROBE_CHUNK], origin).reshape(-1, width)
        return out[:, 0] if width == 1 else out
    return field


def probe_field(tree: SceneTree, origin, points: float = 1e6) -> Callable[[np.ndarray], np.ndarray]:
    """The scene's map() at world points, evaluated by the GPU in chunks
    (float32 offsets from ``origin``, so precision follows the object). The
    program is the one the cost model picks for that many ``points``, as a
    bake picks it for its rays: the constant-folded one, or the data-driven
    evaluator for large scenes, whose compile does not grow with them."""
    variant = choose_variant(tree, interactive=False, rays=points, cull=True)
    try:
        program = generate(tree, entry="probe", values=variant, origin=origin, cull=variant == "data")
    except tree_data.DataError:
        program = generate(tree, entry="probe", values="constant", origin=origin)
    return _chunked(get_renderer().probe, program, origin, 1)


def probe_surfaces(tree: SceneTree, origin) -> Callable[[np.ndarray], np.ndarray]:
    """The scene's surface at world points as the render blends it: (N, 5)
    albedo (linear RGB), specular and roughness; one surface everywhere
    (the defaults, or the scene's one) needs no program."""
    surfaces = set(resolved_surfaces(tree))
    if len(surfaces) == 1:
        one = np.asarray(next(iter(surfaces)), dtype=np.float64)
        return lambda points: np.broadcast_to(one, (len(points), 5)).copy()
    program = generate(tree, entry="probe", values="constant", origin=origin, probe_surface=True)
    return _chunked(get_renderer().probe_surface, program, origin, 5)


def mesh_scene(scene, voxel: Optional[float] = None, resolution: Optional[int] = None,
               object_name: Optional[str] = None, progress: Optional[Callable[[str], None]] = None,
               bounds: Optional[tuple] = None, adaptivity: float = 0.0) -> mesher.Mesh:
    """The scene's SDF roots (or the one named) as a closed mesh: see
    mesh_scene_steps, run to its end, telling ``progress`` each stage."""
    return mesher.drive(mesh_scene_steps(scene, voxel, resolution, object_name, bounds,
                                         adaptivity=adaptivity), progress)


def fingerprint(tree: SceneTree) -> str:
    """A digest of everything the tree's field depends on: its program's
    structural key and its values (the live proxy re-meshes only when it
    changes)."""
    program = generate(tree, entry="probe", values="uniform")
    digest = hashlib.sha1(program.key.encode())
    digest.update(np.ascontiguousarray(program.values).tobytes())
    texels = program.texels_at((0.0, 0.0, 0.0))
    if texels is not None:
        digest.update(np.ascontiguousarray(texels).tobytes())
    return digest.hexdigest()


def mesh_scene_steps(scene, voxel: Optional[float] = None, resolution: Optional[int] = None,
                     object_name: Optional[str] = None, bounds: Optional[tuple] = None,
                     unless: Optional[str] = None, adaptivity: float = 0.0):
    """The scene's SDF roots (or the one named) as a closed mesh with the
    render's albedo at its vertices: ``voxel`` spacing, or ``resolution``
    cells along the bounds' longest side (DEFAULT_RESOLUTION when neither
    is given). ``bounds`` (x0, y0, z0, x1, y1, z1) gives the box to mesh,
    which cuts and closes what crosses it (unbounded roots need one).
    The mesh's ``thin`` lists the primitives thinner than a voxel, which the
    grid may lose. ``adaptivity`` (0 to 1) merges triangles on flat areas
    (mesher.mesh_grid). A generator (mesher.mesh_steps): the scene is read at its
    first step, the Mesh is its return value: None where the scene's
    fingerprint (in the mesh's stats) equals ``unless``."""
    if voxel is not None and resolution is not None:
        raise MeshingError("give a voxel size or a resolution, not both")
    if voxel is not None and not voxel > 0.0:
        raise MeshingError(f"the voxel size must be positive, got {voxel}")
    if resolution is not None and resolution < 2:
        raise MeshingError(f"the resolution must be at least 2 cells, got {resolution}")
    if not 0.0 <= adaptivity <= 1.0:
        raise MeshingError(f"the adaptivity must lie between 0 and 1, got {adaptivity:g}")
    tree = _roots(scene, object_name)
    key = fingerprint(tree) if unless is not None else None
    if key is not None and key == unless:
        return None
    if bounds is not None:
        lo, hi = np.asarray(bounds[:3], dtype=np.float64), np.asarray(bounds[3:], dtype=np.float64)
        if not np.all(np.isfinite(lo)) or not np.all(np.isfinite(hi)) or not np.all(hi > lo):
            raise MeshingError(f"the bounds {tuple(float(x) for x in bounds)} are not a box: give x0 y0 z0 x1 y1 z1 "
                               "with each upper value above its lower one")
    else:
        lo, hi = scene_bounds(tree)
    if voxel is None:
        voxel = float((hi - lo).max()) / (resolution or DEFAULT_RESOLUTION)
    if bounds is None:
        lo, hi = lo - MARGIN_VOXELS * voxel, hi + MARGIN_VOXELS * voxel
    try:
        mesher.check_grid(lo, hi, voxel)  # before any compile
        origin = 0.5 * (lo + hi)
        shape = mesher.grid_shape(lo, hi, voxel)
        # about the nodes of the bricks near the surface: a tenth of the grid at 128 a side
        points = max(float(np.prod(shape, dtype=np.float64)) * 0.1, 1e5)
        steps = mesher.mesh_steps(probe_field(tree, origin, points), lo, hi, voxel, adaptivity=adaptivity)
        mesh = yield from steps
    except mesher.MeshError as exc:
        raise MeshingError(f"voxel size {voxel:g}: {exc}") from exc
    if len(mesh.vertices):
        yield "coloring the vertices"
        surface = probe_surfaces(tree, origin)(mesh.vertices)
        mesh.colors, mesh.shading = surface[:, :3], surface[:, 3:]
    mesh.thin = thin_leaves(tree.roots, voxel)
    mesh.stats["fingerprint"] = key
    return mesh


COLOR_ATTRIBUTE = "SDF Color"
SPECULAR_ATTRIBUTE = "SDF Specular"
ROUGHNESS_ATTRIBUTE = "SDF Roughness"
MATERIAL = "SDF Mesh Surface"
SHARP_ANGLE = np.radians(30.0)  # smooth shading keeps edges sharper than this sharp


def root_name(obj) -> Optional[str]:
    """The SDF root an object belongs to (its top SDF ancestor, or itself
    when it draws a node tree), or None for an object outside SDF trees."""
    if obj is None or obj.sdf.kind == "NONE":
        return None
    while read_scene.is_node(obj) and read_scene.node_parent(obj) is not None:
        obj = read_scene.node_parent(obj)
    return obj.name


def _surface_material():
    """A Principled material that shows the mesh's color, specular and
    roughness attributes in EEVEE and Cycles (IOR 1.5: the renderer's F0 of
    0.04 at specular 0.5)."""
    mat = bpy.data.materials.get(MATERIAL)
    if mat is not None:
        return mat
    mat = bpy.data.materials.new(MATERIAL)
    if mat.node_tree is None:  # 4.5: a material has nodes once asked (5.0 always has them)
        mat.use_nodes = True
    nodes, links = mat.node_tree.nodes, mat.node_tree.links
    bsdf = next(n for n in nodes if n.type == "BSDF_PRINCIPLED")
    bsdf.inputs["IOR"].default_value = 1.5
    color = nodes.new("ShaderNodeVertexColor")
    color.layer_name = COLOR_ATTRIBUTE
    color.location = (bsdf.location.x - 300.0, bsdf.location.y)
    links.new(color.outputs["Color"], bsdf.inputs["Base Color"])
    for i, (attribute, socket) in enumerate(((SPECULAR_ATTRIBUTE, "Specular IOR Level"),
                                             (ROUGHNESS_ATTRIBUTE, "Roughness"))):
        node = nodes.new("ShaderNodeAttribute")
        node.attribute_type = "GEOMETRY"
        node.attribute_name = attribute
        node.location = (bsdf.location.x - 300.0, bsdf.location.y - 180.0 * (i + 1))
        links.new(node.outputs["Fac"], bsdf.inputs[socket])
    return mat


def mesh_object(mesh: mesher.Mesh, name: str, collection, smooth: bool = True):
    """A new object holding ``mesh`` (world coordinates, so at the identity)
    as mesh_data makes it, linked into ``collection``."""
    obj = bpy.data.objects.new(name, mesh_data(mesh, name, smooth))
    collection.objects.link(obj)
    return obj


def mesh_data(mesh: mesher.Mesh, name: str, smooth: bool = True):
    """A new Blender mesh of ``mesh``: its colors as the point color
    attribute SDF Color, its specular and roughness as the point attributes
    SDF Specular and SDF Roughness, shown by one material. ``smooth`` shades
    it smooth except across edges sharper than SHARP_ANGLE."""
    me = bpy.data.meshes.new(name)
    v, t = mesh.vertices, mesh.triangles
    me.vertices.add(len(v))
    me.vertices.foreach_set("co", v.astype(np.float32).ravel())
    me.loops.add(3 * len(t))
    me.loops.foreach_set("vertex_index", t.astype(np.int32).ravel())
    me.polygons.add(len(t))
    me.polygons.foreach_set("loop_start", np.arange(0, 3 * len(t), 3, dtype=np.int32))
    me.update(calc_edges=True)
    if smooth:
        me.set_sharp_from_angle(angle=SHARP_ANGLE)
    else:
        me.polygons.foreach_set("use_smooth", np.zeros(len(t), dtype=bool))
    if mesh.colors is not None:
        attr = me.color_attributes.new(COLOR_ATTRIBUTE, "FLOAT_COLOR", "POINT")
        rgba = np.ones((len(v), 4), dtype=np.float32)
        rgba[:, :3] = mesh.colors
        attr.data.foreach_set("color", rgba.ravel())
        if mesh.shading is not None:
            for i, attribute in enumerate((SPECULAR_ATTRIBUTE, ROUGHNESS_ATTRIBUTE)):
                me.attributes.new(attribute, "FLOAT", "POINT").data.foreach_set(
                    "value", mesh.shading[:, i].astype(np.float32))
        me.materials.append(_surface_material())
    return me
