# SPDX-License-Identifier: GPL-3.0-or-later
"""./sdf bake: success and every bad input, with exit codes and messages."""
from __future__ import annotations

import os
import subprocess
import textwrap

import numpy as np
import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

GOOD_SCENE = textwrap.dedent("""
    import bpy
    scene = bpy.context.scene
    s = bpy.data.objects.new("Ball", None)
    scene.collection.objects.link(s)
    s.sdf.kind = "PRIMITIVE"
    s.sdf.primitive = "SPHERE"
    cam = bpy.data.objects.new("Cam", bpy.data.cameras.new("Cam"))
    scene.collection.objects.link(cam)
    cam.location = (0, -6, 0)
    cam.rotation_euler = (1.5707963, 0, 0)
    scene.camera = cam
""")


def sdf(*args, cwd=ROOT):
    return subprocess.run([os.path.join(ROOT, "sdf"), *args], cwd=cwd, capture_output=True, text=True, timeout=300)


def errors(res) -> list[str]:
    """stderr lines that are ours (Mesa's EGL chatter filtered out)."""
    return [l for l in res.stderr.splitlines() if l.strip() and not l.startswith("EGL Error")]


@pytest.fixture
def scene_file(tmp_path):
    def make(text: str) -> str:
        p = tmp_path / "scene.py"
        p.write_text(text)
        return str(p)

    return make


def test_bake_writes_exr(scene_file, tmp_path):
    out = tmp_path / "ball.exr"
    res = sdf("bake", scene_file(GOOD_SCENE), "--out", str(out), "--width", "64", "--height", "48")
    assert res.returncode == 0, res.stderr
    assert out.is_file() and out.stat().st_size > 0
    assert "wrote" in res.stdout
    assert sorted(os.listdir(tmp_path)) == ["ball.exr", "scene.py"]


def test_no_camera(scene_file, tmp_path):
    text = GOOD_SCENE.replace("scene.camera = cam", "bpy.data.objects.remove(cam)")
    res = sdf("bake", scene_file(text), "--out", str(tmp_path / "x.exr"))
    assert res.returncode == 2
    assert errors(res) == ["sdf bake: scene 'Scene' has no camera: add one and make it the scene camera"]
    assert not (tmp_path / "x.exr").exists()


def test_missing_output_folder(scene_file, tmp_path):
    out = tmp_path / "missing" / "x.exr"
    res = sdf("bake", scene_file(GOOD_SCENE), "--out", str(out))
    assert res.returncode == 2
    (line,) = errors(res)
    assert line.startswith("sdf bake: cannot write") and "does not exist" in line


def test_unwritable_output_leaves_nothing(scene_file, tmp_path):
    """A path below a regular file cannot be written by anyone, root included."""
    blocker = tmp_path / "not a folder"
    blocker.write_text("a regular file")
    target = str(blocker / "x.exr")
    res = sdf("bake", scene_file(GOOD_SCENE), "--out", target)
    assert res.returncode == 2
    (line,) = errors(res)
    assert line.startswith(f"sdf bake: cannot write {target}") and "not a folder" in line, line
    assert sorted(os.listdir(tmp_path)) == ["not a folder", "scene.py"]
    assert blocker.read_text() == "a regular file"


def test_read_only_folder_is_refused(scene_file, tmp_path, monkeypatch):
    """A folder the user may not write to: simulated by the permission check
    the bake makes (root ignores permission bits)."""
    locked = tmp_path / "locked"
    locked.mkdir()
    res = sdf("bake", scene_file(GOOD_SCENE + "\nimport os\nos.access = lambda *a, **k: False\n"), "--out",
              str(locked / "x.exr"))
    assert res.returncode == 2
    (line,) = errors(res)
    assert line.startswith(f"sdf bake: cannot write {locked / 'x.exr'}"), line
    assert os.listdir(locked) == []


def test_missing_scene_script(tmp_path):
    res = sdf("bake", str(tmp_path / "nowhere.py"), "--out", str(tmp_path / "x.exr"))
    assert res.returncode == 2
    assert errors(res) == [f"sdf bake: scene script {tmp_path / 'nowhere.py'} does not exist"]
    res = sdf("bake", "--out", str(tmp_path / "x.exr"))
    assert res.returncode == 2
    assert errors(res) == ["sdf bake: missing scene script (sdf bake SCENE.py --out FILE ...)"]
    assert os.listdir(tmp_path) == []


def test_repeated_out_writes_every_file_from_one_render(scene_file, tmp_path):
    res = sdf("bake", scene_file(GOOD_SCENE), "--out", str(tmp_path / "a.exr"), "--out", str(tmp_path / "b.png"),
              "--out", str(tmp_path / "c.exr"), "--width", "48", "--height", "32")
    assert res.returncode == 0, res.stderr
    assert sorted(os.listdir(tmp_path)) == ["a.exr", "b.png", "c.exr", "scene.py"]
    import OpenImageIO as oiio

    def pixels(name):
        inp = oiio.ImageInput.open(str(tmp_path / name))
        px = inp.read_image(oiio.FLOAT)
        inp.close()
        return px

    a, c, b = pixels("a.exr"), pixels("c.exr"), pixels("b.png")
    np.testing.assert_array_equal(a, c)  # one render, written twice
    assert b.shape == (32, 48, 4) and a.shape[:2] == (32, 48)
    assert res.stdout.count("wrote") == 1 and all(n in res.stdout for n in ("a.exr", "b.png", "c.exr"))


def test_unknown_option(scene_file, tmp_path):
    res = sdf("bake", scene_file(GOOD_SCENE), "--out", str(tmp_path / "x.exr"), "--frobnicate", "3")
    assert res.returncode == 2
    (line,) = errors(res)
    assert line.startswith("sdf bake: unrecognized arguments: --frobnicate")
    assert not (tmp_path / "x.exr").exists()


def test_unsupported_format(scene_file, tmp_path):
    res = sdf("bake", scene_file(GOOD_SCENE), "--out", str(tmp_path / "x.jpg"))
    assert res.returncode == 2
    (line,) = errors(res)
    assert "unsupported output format '.jpg'" in line


def test_bad_number(scene_file, tmp_path):
    res = sdf("bake", scene_file(GOOD_SCENE), "--out", str(tmp_path / "x.exr"), "--width", "-3")
    assert res.returncode == 2
    (line,) = errors(res)
    assert "--width" in line and "positive whole number" in line


def test_script_error_shows_traceback(scene_file, tmp_path):
    res = sdf("bake", scene_file(GOOD_SCENE + "\nraise ValueError('broken scene 42')\n"), "--out", str(tmp_path / "x.exr"))
    assert res.returncode == 1
    assert "Traceback" in res.stderr and "ValueError: broken scene 42" in res.stderr
    assert not (tmp_path / "x.exr").exists()


def test_unknown_command():
    res = sdf("frobnicate")
    assert res.returncode == 2
    assert errors(res) == ["sdf: unknown command 'frobnicate' (bake, demo, build, test, bench or mutate)"]


def test_unknown_benchmark():
    """The benches live in tools/ (not shipped); the launcher still finds them."""
    res = sdf("bench", "frobnicate")
    assert res.returncode == 2
    ours = [l for l in errors(res) if not l.startswith("sdf: installing matplotlib")]  # a fresh venv's first bench
    assert ours == ["sdf bench: unknown benchmark 'frobnicate' (available: demo, viewport, algebraic, perf, normals)"]


def test_bad_polynomial_exits_2_naming_the_object(scene_file, tmp_path):
    text = GOOD_SCENE + textwrap.dedent("""
        a = bpy.data.objects.new("Wavy", None)
        scene.collection.objects.link(a)
        a.sdf.kind = "ALGEBRAIC"
        a.sdf.polynomial = "x^2 + sin(y) - 1"
    """)
    res = sdf("bake", scene_file(text), "--out", str(tmp_path / "x.exr"))
    assert res.returncode == 2
    (line,) = errors(res)
    assert line.startswith("sdf bake: object 'Wavy': polynomial: function 'sin'")
    assert not (tmp_path / "x.exr").exists()
