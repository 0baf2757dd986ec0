# SPDX-License-Identifier: GPL-3.0-or-later
"""./sdf examples: each demo scene saved as a .blend that bakes, through the
installed extension's ``blender -c sdf bake`` entry, to the same pixels as
its scene script does through ``./sdf bake``."""
from __future__ import annotations

import os
import subprocess
import sys

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PY = sys.executable

BAKE_BLEND = """
import importlib, sys
sys.path.insert(0, sys.argv[1] + "/addon/blender")
import standalone
standalone.enable_from_source()
import bpy
bpy.ops.wm.open_mainfile(filepath=sys.argv[2])
cli = importlib.import_module(standalone.MODULE + ".addon.blender.cli")
sys.stdout.flush()
standalone.os._exit(cli.main(["bake", "--out", sys.argv[3], "--width", "96", "--height", "72", "--samples", "2"]))
"""


def _run(*args, **kw):
    return subprocess.run(list(args), cwd=ROOT, capture_output=True, text=True, timeout=300, **kw)


def _pixels(path):
    import OpenImageIO as oiio
    buf = oiio.ImageBuf(path)
    return {c: buf.get_pixels(oiio.FLOAT)[..., i] for i, c in enumerate(buf.spec().channelnames)}


def test_example_blends_bake_as_their_scene_scripts(tmp_path):
    names = ["custom_glsl"]  # a Text, a lamp and colours
    res = _run(os.path.join(ROOT, "sdf"), "examples", "--out", str(tmp_path), *names)
    assert res.returncode == 0, res.stderr
    assert sorted(os.listdir(tmp_path)) == sorted(n + ".blend" for n in names)  # no temporary file left
    for name in names:
        blend, from_blend, from_script = (str(tmp_path / f) for f in (name + ".blend", name + "_b.exr", name + "_s.exr"))
        assert os.stat(blend).st_mode & 0o777 == 0o666 & ~_umask()
        res = _run(PY, "-c", BAKE_BLEND, ROOT, blend, from_blend)
        assert res.returncode == 0, res.stderr[-2000:]
        res = _run(os.path.join(ROOT, "sdf"), "bake", os.path.join(ROOT, "scenes", name + ".py"), "--out",
                   from_script, "--width", "96", "--height", "72", "--samples", "2")
        assert res.returncode == 0, res.stderr[-2000:]
        a, b = _pixels(from_blend), _pixels(from_script)
        assert set(a) == set(b) and {"R", "G", "B", "Z"} <= set(a)
        assert (a["Z"] < 1e9).mean() > 0.3 and a["R"].std() > 0.01, name  # surfaces, not an empty frame
        for channel in a:
            np.testing.assert_array_equal(a[channel], b[channel], err_msg=f"{name} {channel}")


def test_an_unknown_example_is_refused_with_the_names_there_are(tmp_path):
    res = _run(os.path.join(ROOT, "sdf"), "examples", "--out", str(tmp_path), "no_such_scene")
    assert res.returncode == 2
    assert "no scene no_such_scene" in res.stderr and "csg_showcase" in res.stderr
    assert os.listdir(tmp_path) == []


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask
