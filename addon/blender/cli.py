# SPDX-License-Identifier: GPL-3.0-or-later
"""The ``sdf`` command line: ``blender -b file.blend -c sdf bake --out FILE``
and ``... -c sdf mesh --out FILE.ply``.

Exit codes: 0 done; 2 bad input (one-line reason on stderr); 3 a frame of a
``--frames`` bake failed but others were written (or were already there).
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from typing import Optional, Sequence

import bpy

from ..core.frames import FrameRangeError, frame_path, parse_frames
from ..output.image_io import OutputError, check_writable
from .bake import BakeError, bake
from .meshing import MeshingError

USAGE = ("sdf bake --out FILE [--width W] [--height H] [--samples N] [--scene NAME] [--camera NAME] [--view-layer NAME] "
         "[--exr-depth float|half] [--exr-codec zip|piz|dwaa|none] [--frames RANGE [--overwrite]]\n       sdf mesh --out FILE.ply|.obj|.stl|.glb "
         "[--voxel H | --resolution N] [--adaptivity A] [--object NAME] [--bounds X0 Y0 Z0 X1 Y1 Z1] [--scene NAME]")


class UsageError(Exception):
    """Bad command-line input (exit code 2)."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line instead of argparse's usage dump
        raise UsageError(message)


def _positive(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive whole number, got {text!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"expected a positive whole number, got {text!r}")
    return v


def bake_parser(prog: str = "sdf bake") -> argparse.ArgumentParser:
    p = _Parser(prog=prog, add_help=False)
    p.add_argument("--out", required=True, action="append", help="output file, .exr (all passes) or .png; repeat to write several from one render")
    p.add_argument("--width", type=_positive)
    p.add_argument("--height", type=_positive)
    p.add_argument("--samples", type=_positive)
    p.add_argument("--scene", help="scene name (default: the active scene)")
    p.add_argument("--exr-depth", choices=("float", "half"), default="float",
                   help="EXR channels as 32-bit or 16-bit float (depth stays 32-bit); default float")
    p.add_argument("--exr-codec", choices=("zip", "piz", "dwaa", "none"), default="zip",
                   help="EXR compression; default zip (lossless; dwaa is lossy)")
    p.add_argument("--camera", help="camera object to render through (default: the scene's camera)")
    p.add_argument("--view-layer", help="view layer to render (default: the active one)")
    p.add_argument("--frames", help="bake these frames to numbered files: 1-250, 1-250,300,310-320x2; "
                                    "# in --out is the frame number (#### is zero-padded to 4)")
    p.add_argument("--overwrite", action="store_true", help="with --frames: bake frames whose files exist too")
    return p


def scene_named(name, command: str):
    """The scene ``--scene`` names (the active one without it), or None
    after saying there is none of that name."""
    if not name:
        return bpy.context.scene
    scene = bpy.data.scenes.get(name)
    if scene is None:
        print(f"sdf {command}: no scene named '{name}'", file=sys.stderr)
    return scene


def _positive_float(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}") from None
    if not v > 0.0 or v == float("inf"):
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}")
    return v


def _fraction(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number from 0 to 1, got {text!r}") from None
    if not 0.0 <= v <= 1.0:
        raise argparse.ArgumentTypeError(f"expected a number from 0 to 1, got {text!r}")
    return v


def mesh_parser(prog: str = "sdf mesh") -> argparse.ArgumentParser:
    p = _Parser(prog=prog, add_help=False)
    p.add_argument("--out", required=True, help="output mesh: .ply (with vertex colors), .obj, .stl or .glb")
    size = p.add_mutually_exclusive_group()
    size.add_argument("--voxel", type=_positive_float, help="grid spacing in scene units")
    size.add_argument("--resolution", type=_positive, help="cells along the longest side of the bounds (default 128)")
    p.add_argument("--adaptivity", type=_fraction, default=0.0,
                   help="0 to 1: fewer triangles on flat areas, the surface moving by up to half a voxel at 1 "
                        "(default 0)")
    p.add_argument("--object", help="mesh only this SDF root (its top object or node-tree object)")
    p.add_argument("--bounds", type=float, nargs=6, metavar=("X0", "Y0", "Z0", "X1", "Y1", "Z1"),
                   help="the box to mesh (default: around the shapes); needed for planes and custom GLSL")
    p.add_argument("--scene", help="scene name (default: the active scene)")
    return p


def run_mesh(args: argparse.Namespace) -> int:
    """Mesh with parsed options; returns the exit code (0, or 2 with a
    one-line reason and nothing written)."""
    from ..output.mesh_io import check_mesh_path, write_mesh
    from .meshing import mesh_scene

    scene = scene_named(args.scene, "mesh")
    if scene is None:
        return 2
    path = bpy.path.abspath(args.out)
    start = time.perf_counter()
    try:
        check_mesh_path(path)
        mesh = mesh_scene(scene, args.voxel, args.resolution, args.object,
                          progress=lambda stage: print(f"sdf mesh: {stage}", file=sys.stderr, flush=True),
                          bounds=args.bounds, adaptivity=args.adaptivity)
        if len(mesh.triangles) == 0:
            raise MeshingError(f"no surface at voxel size {mesh.stats['voxel']:g}: the shapes are thinner than a "
                               "voxel or empty; use a smaller --voxel or a larger --resolution")
        write_mesh(path, mesh.vertices, mesh.triangles, mesh.colors)
    except (MeshingError, OutputError) as exc:
        print(f"sdf mesh: {exc}", file=sys.stderr)
        return 2
    st = mesh.stats
    print(f"sdf mesh: wrote {path} ({len(mesh.vertices)} vertices, {len(mesh.triangles)} triangles, "
          f"grid {st['grid'][0]}x{st['grid'][1]}x{st['grid'][2]} at voxel {st['voxel']:g}, "
          + (f"merged from {st['triangles_before_adaptivity']} triangles, " if "triangles_before_adaptivity" in st
             else "") +
          f"{time.perf_counter() - start:.2f} s)")
    for line in mesh.warnings():
        print(f"sdf mesh: warning: {line}", file=sys.stderr)
    return 0


def parse_bake_args(argv: Sequence[str]) -> argparse.Namespace:
    """Parse bake options; raises UsageError with a one-line reason."""
    return bake_parser().parse_args(list(argv))


class TerminalProgress:
    """Tile progress on stderr for bakes that take more than a moment."""

    def __init__(self, delay: float = 0.5) -> None:
        self.start = time.perf_counter()
        self.delay = delay
        self.tty = sys.stderr.isatty()
        self.last_pct = -1

    def __call__(self, done: int, total: int) -> None:
        if total <= 1 or time.perf_counter() - self.start < self.delay and done < total:
            return
        pct = 100 * done // total
        if self.tty:
            sys.stderr.write(f"\rsdf bake: tile {done}/{total} ({pct}%)")
        elif pct // 10 != self.last_pct // 10 or done == total:
            sys.stderr.write(f"sdf bake: tile {done}/{total} ({pct}%)\n")
        self.last_pct = pct
        if done == total and self.tty:
            sys.stderr.write("\n")
        sys.stderr.flush()


def _camera_and_layer(scene, args: argparse.Namespace) -> Optional[str]:
    """Make ``--camera`` the scene's camera and check ``--view-layer``; the
    reason it cannot, or None."""
    if args.view_layer is not None and scene.view_layers.get(args.view_layer) is None:
        names = ", ".join(f"'{v.name}'" for v in scene.view_layers)
        return f"scene '{scene.name}' has no view layer '{args.view_layer}' (it has {names})"
    if args.camera is not None:
        cam = scene.objects.get(args.camera)
        if cam is None or cam.type != "CAMERA":
            names = ", ".join(sorted(f"'{o.name}'" for o in scene.objects if o.type == "CAMERA")) or "none"
            return f"scene '{scene.name}' has no camera object '{args.camera}' (its cameras: {names})"
        scene.camera = cam
    return None


def run_bake(args: argparse.Namespace) -> int:
    """Bake with parsed options; returns the exit code and prints the outcome."""
    scene = scene_named(args.scene, "bake")
    if scene is None:
        return 2
    problem = _camera_and_layer(scene, args)
    if problem:
        print(f"sdf bake: {problem}", file=sys.stderr)
        return 2
    if args.frames is not None:
        return run_frames(scene, args)
    if args.overwrite:
        print("sdf bake: --overwrite goes with --frames (a single frame is always written)", file=sys.stderr)
        return 2
    # a # in the path is the frame number, here the scene's current frame
    paths = [frame_path(p, scene.frame_current) if "#" in os.path.basename(p) else p for p in args.out]
    try:
        res = bake(scene, paths, args.width, args.height, args.samples, TerminalProgress(), args.view_layer,
                   args.exr_depth, args.exr_codec)
    except BakeError as exc:
        print(f"sdf bake: {exc}", file=sys.stderr)
        return 2
    for p in res.problems:
        print(f"sdf bake: warning: {p}", file=sys.stderr)
    print(f"sdf bake: wrote {', '.join(res.paths)} ({res.width}x{res.height}, {res.seconds:.2f} s, "
          f"{res.mean_steps:.1f} steps/pixel)")
    return 0


def run_frames(scene, args: argparse.Namespace) -> int:
    """``--frames``: each frame set on the scene (animation, drivers, the
    camera included) and baked to its numbered files, each written
    atomically. Frames whose files all exist are skipped unless
    ``--overwrite``. A frame that fails is reported and the others go on;
    an output that fails (a full disk) stops the bake. Ends with a summary."""
    try:
        frames = parse_frames(args.frames)
    except FrameRangeError as exc:
        print(f"sdf bake: {exc}", file=sys.stderr)
        return 2
    try:
        for p in args.out:  # the folder and format, before anything renders
            check_writable(frame_path(bpy.path.abspath(p), frames[0]))
    except OutputError as exc:
        print(f"sdf bake: {exc}", file=sys.stderr)
        return 2
    written = skipped = 0
    failed: list[int] = []
    reported: set[str] = set()  # each problem once, from the first frame that has it
    start = time.perf_counter()
    for i, f in enumerate(frames, start=1):
        paths = [frame_path(bpy.path.abspath(p), f) for p in args.out]
        where = f"frame {f} ({i}/{len(frames)})"
        if not args.overwrite and all(os.path.isfile(p) for p in paths):
            skipped += 1
            print(f"sdf bake: {where}: skipped, {paths[0]} exists (--overwrite bakes it again)", file=sys.stderr)
            continue
        scene.frame_set(f)
        if args.camera is not None:  # over the timeline's camera markers
            scene.camera = scene.objects[args.camera]
        try:
            res = bake(scene, paths, args.width, args.height, args.samples, view_layer=args.view_layer,
                       exr_depth=args.exr_depth, exr_codec=args.exr_codec)
        except BakeError as exc:
            print(f"sdf bake: {where}: {exc}", file=sys.stderr)
            failed.append(f)
            if isinstance(exc.__cause__, OutputError):
                print("sdf bake: stopped: the output cannot be written (no partial frame is left)", file=sys.stderr)
                break
            continue
        written += 1
        for p in res.problems:
            if str(p) not in reported:
                reported.add(str(p))
                print(f"sdf bake: {where}: warning: {p} (reported once)", file=sys.stderr)
        print(f"sdf bake: {where}: wrote {', '.join(res.paths)} ({res.seconds:.2f} s)", flush=True)
    left = len(frames) - written - skipped - len(failed)
    print(f"sdf bake: {written} written, {skipped} skipped, {len(failed)} failed"
          + (f" (frames {', '.join(map(str, failed))})" if failed else "")
          + (f", {left} not baked" if left else "") + f" in {time.perf_counter() - start:.1f} s")
    if not failed:
        return 0
    return 3 if written or skipped else 2


# OpenBLAS's thread count setters, by the symbol suffixes numpy's wheels use
_BLAS_SETTERS = ("openblas_set_num_threads", "openblas_set_num_threads64_", "scipy_openblas_set_num_threads64_",
                 "scipy_openblas_set_num_threads")


def quiet_numpy() -> list[str]:
    """Do at run time what ``./sdf`` does by environment before Blender
    starts, so a farm worker running ``blender -c sdf`` needs no variables
    set by hand: numpy's OpenBLAS on one thread (its idle threads spin
    beside the renderer) and no huge-page advice for numpy's arrays (the
    kernel's failed compaction). A variable the user set is left alone.
    Returns what it changed."""
    import ctypes

    import numpy as np

    done = []
    if "NUMPY_MADVISE_HUGEPAGE" not in os.environ:
        core = getattr(np, "_core", None) or np.core
        setter = getattr(core.multiarray, "_set_madvise_hugepage", None)
        if setter is not None:
            setter(False)
            done.append("hugepage")
    if "OPENBLAS_NUM_THREADS" not in os.environ and sys.platform.startswith("linux"):
        try:
            with open("/proc/self/maps", encoding="utf-8") as maps:
                libs = sorted({line.split()[-1] for line in maps if "openblas" in line.lower() and "/" in line})
        except OSError:
            libs = []
        for path in libs:
            lib = ctypes.CDLL(path)
            name = next((n for n in _BLAS_SETTERS if hasattr(lib, n)), None)
            if name is not None:
                getattr(lib, name)(ctypes.c_int(1))
                done.append(f"blas:{os.path.basename(path)}")
    return done


def main(argv: Sequence[str]) -> int:
    """Entry of ``blender -c sdf ...``."""
    argv = list(argv)
    quiet_numpy()
    if not argv or argv[0] in ("-h", "--help", "help"):
        print(f"usage: {USAGE}")
        return 0 if argv else 2
    if argv[0] == "mesh":
        try:
            margs = mesh_parser().parse_args(argv[1:])
        except UsageError as exc:
            print(f"sdf mesh: {exc}", file=sys.stderr)
            return 2
        return run_mesh(margs)
    if argv[0] != "bake":
        print(f"sdf: unknown command '{argv[0]}' (usage: {USAGE})", file=sys.stderr)
        return 2
    try:
        args = parse_bake_args(argv[1:])
    except UsageError as exc:
        print(f"sdf bake: {exc}", file=sys.stderr)
        return 2
    return run_bake(args)


_cli_handle = None


def register() -> None:
    global _cli_handle
    if hasattr(bpy.utils, "register_cli_command"):
        _cli_handle = bpy.utils.register_cli_command("sdf", main)


def unregister() -> None:
    global _cli_handle
    if _cli_handle is not None:
        bpy.utils.unregister_cli_command(_cli_handle)
        _cli_handle = None
