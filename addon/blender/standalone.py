# SPDX-License-Identifier: GPL-3.0-or-later
"""Driver behind the ``./sdf`` launcher: runs under the bpy wheel's Python,
outside any extension. It starts an empty factory scene, enables the
extension straight from this source tree, runs a scene script and bakes it
through the extension's own ``sdf`` command.

Run as a script: ``python addon/blender/standalone.py bake SCENE.py --out FILE``.
Exit codes: 0 done, 1 the scene script raised, 2 bad input, 3 some frames of a
--frames bake failed.
"""
from __future__ import annotations

import atexit
import hashlib
import importlib
import importlib.util
import os
import runpy
import shutil
import sys
import tempfile
import traceback

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
EXTENSION_ID = "sdf_render"
DEV_REPO = "sdf_dev"
MODULE = f"bl_ext.{DEV_REPO}.{EXTENSION_ID}"


def _dev_repo() -> str:
    """The extension repository this tree is enabled from: a folder holding
    only a link to the tree. Its path stays the same from run to run (the
    user's cache folder), so the bytecode cache the launcher keeps
    (PYTHONPYCACHEPREFIX) serves the extension's modules instead of
    compiling them every run."""
    cache = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    tag = hashlib.sha1(ROOT.encode()).hexdigest()[:12]
    repo = os.path.join(cache, "sdf_render", f"dev-repo-{tag}")
    link = os.path.join(repo, EXTENSION_ID)
    if os.path.realpath(link) != os.path.realpath(ROOT):
        try:
            os.makedirs(repo, exist_ok=True)
            tmp = f"{link}.{os.getpid()}"
            os.symlink(ROOT, tmp)
            os.replace(tmp, link)  # atomic: a bake starting beside this one sees the old link or the new
        except OSError:  # a read-only home: a throw-away repository, compiled afresh
            repo = tempfile.mkdtemp(prefix="sdf-ext-")
            atexit.register(shutil.rmtree, repo, True)
            os.symlink(ROOT, os.path.join(repo, EXTENSION_ID))
    return repo


def enable_from_source(reset: bool = True):
    """Start from the factory startup file with no objects, register this
    tree as an extension of a development repository, enable it and make the
    GPU module usable. Returns the extension's package. (The bpy module
    starts with factory preferences and never reads the user's, so reloading
    the factory startup file is enough; read_factory_settings would also
    re-register every add-on, 0.08 s of each bake.)"""
    import bpy

    if reset:
        bpy.ops.wm.read_homefile(use_empty=True, use_factory_startup=True)
    repos = bpy.context.preferences.extensions.repos
    old = repos.get(DEV_REPO)
    if old is not None:
        repos.remove(old)
    repos.new(name=DEV_REPO, module=DEV_REPO, custom_directory=_dev_repo(), source="USER")
    bpy.ops.preferences.addon_enable(module=MODULE)
    mod = importlib.import_module(MODULE)
    importlib.import_module(MODULE + ".addon.gpu.context").ensure_gpu()
    return mod


def _usage() -> int:
    print("usage: sdf bake SCENE.py --out FILE [--width W] [--height H] [--samples N] [--frames RANGE [--overwrite]]",
          file=sys.stderr)
    return 2


def _scene_command(command: str, argv: list[str], parse, run) -> int:
    """``sdf COMMAND SCENE.py OPTIONS``: the options parsed (``parse(cli,
    options)``) before the scene script runs, then ``run(cli, args)``."""
    if not argv or argv[0].startswith("-"):
        print(f"sdf {command}: missing scene script (sdf {command} SCENE.py --out FILE ...)", file=sys.stderr)
        return 2
    script, options = argv[0], argv[1:]
    if not os.path.isfile(script):
        print(f"sdf {command}: scene script {script} does not exist", file=sys.stderr)
        return 2
    enable_from_source()
    cli = importlib.import_module(MODULE + ".addon.blender.cli")
    try:
        args = parse(cli, options)
    except cli.UsageError as exc:
        print(f"sdf {command}: {exc}", file=sys.stderr)
        return 2
    if _run_scene(script):
        return 1
    return run(cli, args)


def bake_main(argv: list[str]) -> int:
    return _scene_command("bake", argv, lambda cli, o: cli.parse_bake_args(o), lambda cli, a: cli.run_bake(a))


def mesh_main(argv: list[str]) -> int:
    return _scene_command("mesh", argv, lambda cli, o: cli.mesh_parser().parse_args(o), lambda cli, a: cli.run_mesh(a))


def _run_scene(script: str) -> int:
    """Run a scene script into the empty scene; 1 (with traceback) if it raises."""
    try:
        runpy.run_path(os.path.abspath(script), run_name="__main__")
    except SystemExit as exc:
        if exc.code not in (None, 0):
            traceback.print_exc()
            return 1
    except BaseException:
        traceback.print_exc()
        return 1
    return 0


def _tool(name: str):
    """A dev tool from tools/ (benches: not shipped with the extension)."""
    spec = importlib.util.spec_from_file_location(name, os.path.join(ROOT, "tools", f"{name}.py"))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def main(argv: list[str]) -> int:
    if not argv:
        return _usage()
    if argv[0] == "bake":
        return bake_main(argv[1:])
    if argv[0] == "mesh":
        return mesh_main(argv[1:])
    if argv[0] == "build":
        return _tool("build").main(argv[1:])
    if argv[0] == "bench":
        return _tool("bench").main(argv[1:])
    if argv[0] == "examples":
        return _tool("examples").main(argv[1:])
    if argv[0] == "bench-perf-worker":
        return _tool("bench_perf").worker(argv[1:])
    if argv[0] == "bench-one":
        return _tool("bench").bench_one(argv[1], int(argv[2]), int(argv[3]), int(argv[4]))
    print(f"sdf: unknown command '{argv[0]}'", file=sys.stderr)
    return _usage()


if __name__ == "__main__":
    code = main(sys.argv[1:])
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)  # skip Blender's slow, noisy teardown; files are already closed
