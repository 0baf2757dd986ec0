# SPDX-License-Identifier: GPL-3.0-or-later
"""``./sdf examples [--out DIR] [NAME ...]``: the demo scenes of scenes/ as
.blend files to open in Blender (default dist/examples/). Each file is made
from its scene script by the code of this tree, so the files stay current:
run it again after a change. Each is written to a temporary name and renamed
into place, so a failed save leaves no partial file."""
from __future__ import annotations

import argparse
import os
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SCENES = os.path.join(ROOT, "scenes")


def scene_names() -> list[str]:
    return sorted(f[:-3] for f in os.listdir(SCENES) if f.endswith(".py") and not f.startswith("_"))


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="sdf examples", description=__doc__.split("\n\n")[0])
    parser.add_argument("names", nargs="*", metavar="NAME", help="scenes to write (default: all of scenes/)")
    parser.add_argument("--out", default=os.path.join(ROOT, "dist", "examples"), help="folder for the .blend files")
    args = parser.parse_args(argv)
    unknown = [n for n in args.names if n not in scene_names()]
    if unknown:
        print(f"sdf examples: no scene {', '.join(unknown)} in scenes/ (there are: {', '.join(scene_names())})",
              file=sys.stderr)
        return 2
    try:
        os.makedirs(args.out, exist_ok=True)
    except OSError as exc:
        print(f"sdf examples: cannot write to {args.out}: {exc.strerror}", file=sys.stderr)
        return 2
    sys.path.insert(0, os.path.join(ROOT, "addon", "blender"))
    import standalone  # noqa: E402
    import bpy  # noqa: E402

    failed = []
    for name in args.names or scene_names():
        standalone.enable_from_source()
        if standalone._run_scene(os.path.join(SCENES, name + ".py")):
            failed.append(name)
            continue
        final = os.path.join(args.out, name + ".blend")
        tmp = os.path.join(args.out, f".{name}.tmp.blend")
        try:
            bpy.ops.wm.save_as_mainfile(filepath=tmp, compress=True, check_existing=False)
            os.replace(tmp, final)
        except (RuntimeError, OSError) as exc:
            failed.append(name)
            print(f"sdf examples: {name}: {exc}", file=sys.stderr)
            continue
        finally:
            if os.path.exists(tmp):
                os.remove(tmp)
        print(f"sdf examples: wrote {final}", flush=True)
    if failed:
        print(f"sdf examples: failed: {', '.join(failed)}", file=sys.stderr)
        return 1
    return 0
