# SPDX-License-Identifier: GPL-3.0-or-later
"""Baking the scene camera's view to a file; shared by the operator, the
``blender -c sdf`` command and the ``./sdf`` launcher."""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable, Optional, Sequence

import bpy
import numpy as np

from ..core.bounds import beyond_reach
from ..core.codegen import generate_chosen
from ..core.frame import MAX_LAMPS, pack_frame
from ..core.image_meta import camera_matrices
from ..core.ir import Problem
from ..core.rebase import focus_on_content
from ..core.steps import run_to_end
from ..gpu.renderer import RenderResult, ShaderError, get_renderer
from ..output.image_io import OutputError, check_writable, write_image
from . import read_scene

Progress = Callable[[int, int], None]


class BakeError(RuntimeError):
    """A bake that cannot run; the message is one line naming the cause."""


@dataclass
class BakeResult:
    paths: list[str]
    width: int
    height: int
    seconds: float
    mean_steps: float
    problems: list[Problem] = field(default_factory=list)




@dataclass
class RenderJob:
    """What a render draws, read from the render depsgraph: the program and
    its values, and what the finished image is checked against."""
    program: object
    view: object
    trace: object
    lighting: object
    samples: int
    tile_size: int
    tree: object
    eye: np.ndarray
    budget: int
    metadata: dict
    scene_name: str
    problems: list


def render_scene(
    scene: bpy.types.Scene,
    width: Optional[int] = None,
    height: Optional[int] = None,
    samples: Optional[int] = None,
    progress: Optional[Progress] = None,
    depsgraph=None,
    object_index: Optional[bool] = None,
    view_layer: Optional[str] = None,
) -> tuple[RenderResult, list[Problem]]:
    """Render the scene camera's view; returns the images and the scene's
    problems. ``depsgraph``: the evaluated one to read (a render engine's);
    by default Blender's render depsgraph of the scene's view layer (the
    context's, for the context's scene), so a bake shows what F12 does.
    ``object_index`` adds Cycles' Object Index pass (by default where the
    view layer asks for it: Passes > Data > Object Index). ``view_layer``
    names the view layer to render, without a ``depsgraph``."""
    job = prepare_render(scene, width, height, samples, depsgraph, object_index, view_layer)
    try:
        result = get_renderer().render(job.program, job.view, job.trace, job.lighting, samples=job.samples,
                                       tile_size=job.tile_size, progress=progress)
    except ShaderError as exc:
        raise BakeError(str(exc).splitlines()[0]) from exc
    return finish_render(job, result)


def prepare_render(scene, width=None, height=None, samples=None, depsgraph=None, object_index=None,
                   view_layer=None) -> RenderJob:
    """Read the scene (as :func:`render_scene` says) into a RenderJob."""
    if scene.camera is None:
        raise BakeError(f"scene '{scene.name}' has no camera: add one and make it the scene camera")
    if depsgraph is None:
        from .engine import with_render_depsgraph

        # the view layer's own evaluation first, as before a render from the
        # UI: scripts that read matrix_world after a bake see it up to date
        read_scene.depsgraph_for(scene)
        layer = view_layer if view_layer is not None else read_scene.bake_view_layer(scene).name
        return with_render_depsgraph(scene, layer,
                                     lambda dg: prepare_render(scene, width, height, samples, dg, object_index))
    dg = depsgraph
    if object_index is None:
        object_index = bool(dg.view_layer.use_pass_object_index)
    camera_problem = read_scene.camera_problem(scene, dg)
    if camera_problem:
        raise BakeError(camera_problem)
    w, h = read_scene.render_size(scene, width, height)
    visible = read_scene.visibility(dg)
    tree = read_scene.read_tree(scene, dg, visible=visible)
    fatal = [p for p in tree.problems if p.fatal]
    if fatal:
        raise BakeError(f"object '{fatal[0].name}': {fatal[0].message}")
    # a bake's values are fixed while it renders: constants folded in (the
    # scene's and the camera's, budget's and lights'), or the data-driven
    # evaluator for large scenes (codegen.choose_variant)
    n_samples = samples or scene.sdf.samples
    view = read_scene.camera_view(scene, dg, w, h)
    view.focus = focus_on_content(view.cam_to_world, tree.roots)
    trace, lighting = read_scene.trace_settings(scene), read_scene.lighting(scene, dg, visible=visible)
    program = generate_chosen(tree, interactive=False, rays=w * h * n_samples, shadows=scene.sdf.shadows,
                              ao=scene.sdf.ambient_occlusion,
                              step_method=scene.sdf.step_method, cull=scene.sdf.culling,
                              normal_method=scene.sdf.normal_method, albedo_out=True, ids=object_index,
                              frame=pack_frame(view, trace, lighting), origin=view.origin, lamps=lighting.kinds())
    eye = np.array(scene.camera.evaluated_get(dg).matrix_world.translation, dtype=np.float64)
    metadata = {**camera_matrices(view.cam_to_world, view.projection), **stamp(scene, dg)}
    return RenderJob(program, view, trace, lighting, n_samples, scene.sdf.tile_size, tree, eye, scene.sdf.max_steps,
                     metadata, scene.name, tree.problems + light_problems(lighting))


def finish_render(job: RenderJob, result: RenderResult) -> tuple[RenderResult, list[Problem]]:
    """The finished image's passes and problems (roots out of reach, the step budget)."""
    if result.ids is not None:
        result.object_index = pass_indices(job.program.id_names)[result.ids]
    result.metadata = dict(job.metadata)
    return result, job.problems + _render_problems(job, result)


def stamp(scene, dg) -> dict[str, str]:
    """The header fields Blender's own EXRs carry (its render stamp): camera,
    scene, view layer, frame and software."""
    return {"Camera": scene.camera.name, "Scene": scene.name, "ViewLayer": dg.view_layer.name,
            "Frame": f"{scene.frame_current:03d}", "Software": f"SDF Render (Blender {bpy.app.version_string})"}


def pass_indices(id_names) -> np.ndarray:
    """Each pick id's object's Pass Index (Object Properties > Relations),
    as Cycles' Object Index pass holds it; 0 for id 0, a miss. A top-level
    leaf is its own object, an instance (collection instance, node-tree
    object) the object that places it."""
    # one pass over the objects: a lookup by name walks the collection (0.5 ms each at 10,000 objects)
    index = {obj.name: obj.pass_index for obj in bpy.data.objects} if id_names else {}
    out = np.zeros(len(id_names) + 1, dtype=np.float32)
    out[1:] = [index.get(name, 0) for name in id_names]
    return out


def light_problems(lighting) -> list[Problem]:
    """What the lamps and World ask for that is not drawn, and the lamps
    past the number a scene is lit by."""
    return list(lighting.problems) + [
        Problem(name, f"does not light the SDF scene: it takes the first {MAX_LAMPS} lamps in the Outliner's order")
        for name in lighting.ignored]


# Share of pixels that may use the whole step budget before a bake warns.
BUDGET_WARNING_FRACTION = 0.01


def _render_problems(job: RenderJob, result: RenderResult) -> list[Problem]:
    """What the finished image says about the settings: roots out of the
    camera's reach, and a step budget too small for the view."""
    out = beyond_reach(job.tree.roots, job.eye, job.trace.max_distance)
    budget = job.budget
    spent = float((result.steps >= budget).mean())
    if spent > BUDGET_WARNING_FRACTION:
        out.append(Problem(job.scene_name, f"{100 * spent:.0f} % of pixels used the whole step budget ({budget}); "
                                           "raise Step Budget if edges or grazing surfaces look cut"))
    return out


def exr_channels(result: RenderResult) -> dict[str, np.ndarray]:
    """The EXR's channels, in file order."""
    c, n = result.color, result.normal
    return {
        "R": c[..., 0], "G": c[..., 1], "B": c[..., 2], "A": c[..., 3],
        "Z": result.depth,
        "N.X": n[..., 0], "N.Y": n[..., 1], "N.Z": n[..., 2],
        "steps": result.steps,
        **({f"albedo.{c}": result.albedo[..., i] for i, c in enumerate("RGB")} if result.albedo is not None else {}),
        **({"id": result.object_index} if result.object_index is not None else {}),
    }


def bake(
    scene: bpy.types.Scene,
    filepath: str | Sequence[str],
    width: Optional[int] = None,
    height: Optional[int] = None,
    samples: Optional[int] = None,
    progress: Optional[Progress] = None,
    view_layer: Optional[str] = None,
    exr_depth: str = "float",
    exr_codec: str = "zip",
) -> BakeResult:
    """Render once and write ``filepath`` (.exr with all passes, or .png);
    a list of paths writes each from the same render; ``view_layer`` names
    the view layer to render (render_scene's by default); ``exr_depth`` and
    ``exr_codec`` as image_io.write_image takes them; ``progress(done,
    total)`` after each tile. :func:`bake_steps` run to its end."""
    return run_to_end(bake_steps(scene, filepath, width, height, samples, view_layer, exr_depth, exr_codec), progress)


def bake_steps(
    scene: bpy.types.Scene,
    filepath: str | Sequence[str],
    width: Optional[int] = None,
    height: Optional[int] = None,
    samples: Optional[int] = None,
    view_layer: Optional[str] = None,
    exr_depth: str = "float",
    exr_codec: str = "zip",
    private: bool = False,
):
    """:func:`bake` as a generator: reads the scene and checks the paths at
    the first ``next()``, yields (tiles done, tiles) after each tile and
    returns the BakeResult. Files are written only at its end, so closing it
    early (Esc in the modal bake) leaves nothing written. ``private`` as
    Renderer.render_tiles takes it."""
    paths = [bpy.path.abspath(p) for p in ([filepath] if isinstance(filepath, str) else filepath)]
    try:
        for path in paths:
            check_writable(path)
    except OutputError as exc:
        raise BakeError(str(exc)) from exc
    t0 = time.perf_counter()
    display = read_scene.display_transform(scene)
    job = prepare_render(scene, width, height, samples, view_layer=view_layer)
    try:
        result = yield from get_renderer().render_tiles(job.program, job.view, job.trace, job.lighting, job.samples,
                                                        job.tile_size, private=private)
    except ShaderError as exc:
        raise BakeError(str(exc).splitlines()[0]) from exc
    result, problems = finish_render(job, result)
    seconds = time.perf_counter() - t0
    channels = exr_channels(result)
    try:
        for path in paths:
            write_image(path, channels, display, exr_depth, exr_codec,
                        metadata={**result.metadata, "RenderTime": f"{seconds:.2f} s"})
    except OutputError as exc:
        raise BakeError(str(exc)) from exc
    h, w = result.depth.shape
    return BakeResult(paths, w, h, seconds, result.mean_steps(), problems)
