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
    assert errors(res) == ["sdf: unknown command 'frobnicate' (bake, mesh, demo, build, examples, test, bench or mutate)"]


def test_unknown_benchmark():
    """The benches live in tools/ (not shipped); the launcher still finds them."""
    res = sdf("bench", "frobnicate")
    assert res.returncode == 2
    # and nothing installed for a bench that does not exist
    assert errors(res) == ["sdf bench: unknown benchmark 'frobnicate' (available: demo, viewport, algebraic, perf, normals, mesh, mesh-figure, exr, uniform)"]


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


ANIMATED = GOOD_SCENE + textwrap.dedent("""
    # the camera flies in: 6 units from the ball at frame 1, 3 at frame 3
    for f, y in ((1, -6.0), (3, -3.0)):
        cam.location = (0, y, 0)
        cam.keyframe_insert("location", frame=f)
    scene.render.resolution_x, scene.render.resolution_y = 32, 24
""")


def _ball_depth(distance: float) -> float:
    """Planar depth where the ray through pixel (16, 12) of a 32x24 image
    (50 mm lens, 36 mm sensor, horizontal fit) from ``distance`` in front of
    the unit ball at the origin meets it: |o + s d|^2 = 1 with d's forward
    component 1, so s is the planar depth."""
    tan_x = 18.0 / 50.0
    dx = ((16 + 0.5) / 32 * 2 - 1) * tan_x
    dz = ((24 - 12 - 0.5) / 24 * 2 - 1) * tan_x * 24 / 32
    d = np.array([dx, 1.0, dz])
    o = np.array([0.0, -distance, 0.0])
    a, b, c = d @ d, 2 * o @ d, o @ o - 1.0
    return float((-b - np.sqrt(b * b - 4 * a * c)) / (2 * a))


def _centre_depth(path) -> float:
    import OpenImageIO as oiio
    img = oiio.ImageInput.open(str(path))
    names = list(img.spec().channelnames)
    z = img.read_image(oiio.FLOAT)[..., names.index("Z")]
    img.close()
    return float(z[12, 16])


def test_frame_ranges_bake_numbered_files_resume_and_summarise(scene_file, tmp_path):
    """--frames: every frame's own animated camera, #### numbering, files of
    the user's mode; a second run skips what exists, --overwrite bakes
    again; a malformed range is refused before anything is written."""
    script = scene_file(ANIMATED)
    out = tmp_path / "frames" / "ball_####.exr"
    out.parent.mkdir()
    res = sdf("bake", script, "--out", str(out), "--frames", "1-3")
    assert res.returncode == 0, res.stderr
    names = sorted(os.listdir(out.parent))
    assert names == ["ball_0001.exr", "ball_0002.exr", "ball_0003.exr"]
    # the camera 6, 4.5 and 3 units from the ball (Bezier keys ease in and
    # out symmetrically, so frame 2 is halfway): planar depth of the pixel's hit
    expected = [_ball_depth(d) for d in (6.0, 4.5, 3.0)]
    np.testing.assert_allclose([_centre_depth(out.parent / n) for n in names], expected, rtol=1e-5)
    assert res.stdout.splitlines()[-1].startswith("sdf bake: 3 written, 0 skipped, 0 failed")
    assert all(os.stat(out.parent / n).st_mode & 0o777 == 0o666 & ~_umask() for n in names)
    res = sdf("bake", script, "--out", str(out), "--frames", "2-4")
    assert res.returncode == 0 and res.stdout.splitlines()[-1].startswith("sdf bake: 1 written, 2 skipped, 0 failed")
    assert "frame 2 (1/3): skipped" in res.stderr and os.path.isfile(out.parent / "ball_0004.exr")
    before = os.stat(out.parent / "ball_0002.exr").st_mtime_ns
    res = sdf("bake", script, "--out", str(out), "--frames", "2", "--overwrite")
    assert res.returncode == 0 and os.stat(out.parent / "ball_0002.exr").st_mtime_ns != before
    for bad, why in (("3-1", "ends before it starts"), ("", "empty"), ("1-x", "cannot read")):
        res = sdf("bake", script, "--out", str(tmp_path / "other_####.exr"), "--frames", bad)
        assert res.returncode == 2 and why in res.stderr, (bad, res.stderr)
    assert not list(tmp_path.glob("other_*"))


def test_a_frame_range_reports_each_problem_once(scene_file, tmp_path):
    """What is not supported (a square spot, drawn round) is a warning once
    in a frame range's log, from the first frame that has it, not once a
    frame."""
    script = scene_file(ANIMATED + textwrap.dedent("""
        spot = bpy.data.objects.new("Square spot", bpy.data.lights.new("Square spot", "SPOT"))
        scene.collection.objects.link(spot)
        spot.location = (0, -4, 2)
        spot.data.use_square = True
    """))
    res = sdf("bake", script, "--out", str(tmp_path / "f_####.png"), "--frames", "1-3")
    assert res.returncode == 0, res.stderr
    warnings = [l for l in errors(res) if "warning" in l]
    assert len(warnings) == 1 and "Square spot: a square spot" in warnings[0] and "frame 1 (1/3)" in warnings[0], warnings
    assert len(list(tmp_path.glob("f_*.png"))) == 3


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def test_a_frame_that_fails_is_reported_and_the_others_are_written(scene_file, tmp_path):
    """The camera goes missing at frame 2 (a frame-change handler in the
    scene): that frame fails clearly, frames 1 and 3 are written, and the
    exit code is 3."""
    script = scene_file(ANIMATED + textwrap.dedent("""
        def lose_camera(scene, *_):
            scene.camera = None if scene.frame_current == 2 else bpy.data.objects["Cam"]
        bpy.app.handlers.frame_change_pre.append(lose_camera)
    """))
    res = sdf("bake", script, "--out", str(tmp_path / "b_##.exr"), "--frames", "1-3")
    assert res.returncode == 3, res.stderr
    assert "sdf bake: frame 2 (2/3): scene 'Scene' has no camera" in res.stderr
    assert sorted(p.name for p in tmp_path.glob("b_*.exr")) == ["b_01.exr", "b_03.exr"]
    assert res.stdout.splitlines()[-1].startswith("sdf bake: 2 written, 0 skipped, 1 failed (frames 2)")


def test_a_camera_disabled_partway_fails_that_frame(scene_file, tmp_path):
    """Disable in Renders keyed on at frame 2 and off again at 3: frame 2
    fails naming the camera, 1 and 3 are written."""
    script = scene_file(ANIMATED + textwrap.dedent("""
        for f, hidden in ((1, False), (2, True), (3, False)):
            cam.hide_render = hidden
            cam.keyframe_insert("hide_render", frame=f)
    """))
    res = sdf("bake", script, "--out", str(tmp_path / "c_#.exr"), "--frames", "1-3")
    assert res.returncode == 3, res.stderr
    assert "sdf bake: frame 2 (2/3): camera 'Cam' is disabled in renders" in res.stderr
    assert sorted(p.name for p in tmp_path.glob("c_*")) == ["c_1.exr", "c_3.exr"]


def test_a_full_disk_stops_the_bake_and_leaves_no_partial_frame(scene_file, tmp_path):
    """A file-size limit (RLIMIT_FSIZE: writes past it fail as on a full
    disk) that frame 3's EXR exceeds: frames 1 and 2 are written, frame 3
    fails with the write's reason, the bake stops there, and neither frame
    3 nor a temporary file is left."""
    import resource

    script = scene_file(ANIMATED.replace("(3, -3.0)", "(3, -1.6)"))
    sizes = []
    for limit in (None, 0):
        out = tmp_path / ("free" if limit is None else "full")
        out.mkdir()
        if limit == 0:  # between frame 2's size and frame 3's
            limit = (sizes[1] + sizes[2]) // 2

        def cap(limit=limit):
            if limit:
                resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

        res = subprocess.run([os.path.join(ROOT, "sdf"), "bake", script, "--out", str(out / "b_####.exr"),
                              "--frames", "1-4"], cwd=ROOT, capture_output=True, text=True, timeout=300,
                             preexec_fn=cap)
        if not sizes:
            assert res.returncode == 0, res.stderr
            sizes = [os.path.getsize(out / f"b_000{f}.exr") for f in (1, 2, 3, 4)]
            assert sizes[0] < sizes[1] < sizes[2], sizes  # the ball fills more of each frame
            continue
        assert res.returncode == 3, res.stderr
        assert "sdf bake: frame 3 (3/4): cannot write" in res.stderr and "stopped" in res.stderr
        assert sorted(os.listdir(out)) == ["b_0001.exr", "b_0002.exr"]
        assert res.stdout.splitlines()[-1].startswith("sdf bake: 2 written, 0 skipped, 1 failed (frames 3), 1 not baked")


def test_a_killed_bake_leaves_only_whole_frames_and_resumes(scene_file, tmp_path):
    """kill -9 while frames render: every file under a frame's own name is
    a whole EXR (each is written to a temporary name and renamed), and the
    next run bakes only what is missing."""
    import signal
    import time as _time

    import OpenImageIO as oiio

    script = scene_file(ANIMATED.replace("32, 24", "480, 360") + "\nscene.sdf.samples = 16\n")
    out = tmp_path / "b_####.exr"
    proc = subprocess.Popen([os.path.join(ROOT, "sdf"), "bake", script, "--out", str(out), "--frames", "1-6"],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True)
    deadline = _time.monotonic() + 120
    while not (tmp_path / "b_0001.exr").exists() and _time.monotonic() < deadline:
        _time.sleep(0.05)
    _time.sleep(0.2)  # into the next frame's render or write
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    done = sorted(p.name for p in tmp_path.glob("b_*.exr"))
    assert "b_0001.exr" in done and len(done) < 6, done
    for name in done:
        img = oiio.ImageInput.open(str(tmp_path / name))
        assert img is not None and img.read_image(oiio.FLOAT).shape == (360, 480, 12), name
        img.close()
    res = sdf("bake", script, "--out", str(out), "--frames", "1-6")
    assert res.returncode == 0, res.stderr
    assert res.stdout.splitlines()[-1].startswith(f"sdf bake: {6 - len(done)} written, {len(done)} skipped, 0 failed")
    assert sorted(p.name for p in tmp_path.glob("b_*.exr")) == [f"b_000{f}.exr" for f in range(1, 7)]


def _read_all(path):
    import OpenImageIO as oiio

    inp = oiio.ImageInput.open(str(path))
    spec = inp.spec()
    pixels = np.asarray(inp.read_image(oiio.FLOAT)).reshape(spec.height, spec.width, spec.nchannels)
    inp.close()
    return list(spec.channelnames), pixels


def test_without_openimageio_the_bake_writes_through_blender_and_says_so_once(scene_file, tmp_path):
    """OpenImageIO made unimportable (a module of that name that raises
    ImportError, first on the path): a two-frame bake still writes EXR and
    PNG, through Blender's image API, and says so once. The EXR holds RGBA
    only, equal to the OpenImageIO path's; the PNG, colour-managed by
    Blender (AgX, Punchy look) rather than by OpenImageIO, agrees with it."""
    blocker = tmp_path / "blocker"
    blocker.mkdir()
    (blocker / "OpenImageIO.py").write_text("raise ImportError('OpenImageIO blocked by the test')\n")
    script = scene_file(GOOD_SCENE + textwrap.dedent("""
        scene.render.resolution_x, scene.render.resolution_y = 48, 32
        scene.view_settings.view_transform = "AgX"
        scene.view_settings.look = "AgX - Punchy"
        scene.view_settings.exposure = 0.5
        s.sdf.color = (0.9, 0.4, 0.1)
    """))
    outs = {}
    for name, env in (("oiio", {}), ("blender", {"PYTHONPATH": str(blocker)})):
        folder = tmp_path / name
        folder.mkdir()
        res = subprocess.run([os.path.join(ROOT, "sdf"), "bake", script, "--out", str(folder / "f_#.exr"),
                              "--out", str(folder / "f_#.png"), "--frames", "1-2"], cwd=ROOT,
                             capture_output=True, text=True, timeout=300, env={**os.environ, **env})
        assert res.returncode == 0, res.stderr
        notes = [l for l in res.stderr.splitlines() if "OpenImageIO is not installed" in l]
        assert len(notes) == (1 if name == "blender" else 0), res.stderr
        assert sorted(os.listdir(folder)) == ["f_1.exr", "f_1.png", "f_2.exr", "f_2.png"]
        for f in os.listdir(folder):
            assert (os.stat(folder / f).st_mode & 0o777) == 0o666 & ~_umask(), f
        outs[name] = {f: _read_all(folder / f) for f in ("f_1.exr", "f_1.png")}
    names, exr = outs["blender"]["f_1.exr"]
    assert names == ["R", "G", "B", "A"]
    ref_names, ref_exr = outs["oiio"]["f_1.exr"]
    ref_rgba = ref_exr[..., [ref_names.index(c) for c in "RGBA"]]
    assert (ref_rgba[..., 3] > 0.999).mean() > 0.1
    assert np.array_equal(exr, ref_rgba)
    png, ref_png = outs["blender"]["f_1.png"][1], outs["oiio"]["f_1.png"][1]
    assert png.shape == ref_png.shape == (32, 48, 4)
    assert np.abs(png - ref_png).max() <= 1.0 / 255  # measured: identical; one 8-bit step for rounding


def test_a_frame_missing_one_of_its_files_is_baked_again_whole(scene_file, tmp_path):
    """A multi-output range resumed after one file of a frame was lost:
    that frame is baked again (both files, from one render), the frames
    whose files all exist are skipped and left as they were."""
    script = scene_file(ANIMATED)
    exr, png = tmp_path / "a_####.exr", tmp_path / "b_####.png"
    res = sdf("bake", script, "--out", str(exr), "--out", str(png), "--frames", "1-3", "--width", "32", "--height", "24")
    assert res.returncode == 0, res.stderr
    kept = {n: os.stat(tmp_path / n).st_mtime_ns for n in ("a_0001.exr", "b_0001.png", "a_0003.exr", "b_0003.png")}
    redone = os.stat(tmp_path / "a_0002.exr").st_mtime_ns
    os.remove(tmp_path / "b_0002.png")
    res = sdf("bake", script, "--out", str(exr), "--out", str(png), "--frames", "1-3", "--width", "32", "--height", "24")
    assert res.returncode == 0, res.stderr
    assert res.stdout.splitlines()[-1].startswith("sdf bake: 1 written, 2 skipped, 0 failed")
    assert sorted(os.listdir(tmp_path)) == ["a_0001.exr", "a_0002.exr", "a_0003.exr", "b_0001.png", "b_0002.png",
                                            "b_0003.png", "scene.py"]
    assert {n: os.stat(tmp_path / n).st_mtime_ns for n in kept} == kept
    assert os.stat(tmp_path / "a_0002.exr").st_mtime_ns != redone  # the frame's other file comes from the new render
