# SPDX-License-Identifier: GPL-3.0-or-later
"""The Flamenco job type (farm/flamenco/sdf_bake.js), compiled with
stand-ins for Flamenco's globals (tests/flamenco_standins.js) under two
JavaScript engines: goja, the one Flamenco Manager embeds
(tests/flamenco_goja, a Go program), and Node.js
(tests/flamenco_harness.js). The tasks cover the frame range exactly once,
and every command line is a bake the extension's CLI accepts."""
from __future__ import annotations

import fcntl
import hashlib
import json
import os
import shutil
import subprocess

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
JOB_TYPE = os.path.join(ROOT, "farm", "flamenco", "sdf_bake.js")
STANDINS = os.path.join(ROOT, "tests", "flamenco_standins.js")
NODE = shutil.which("node") or shutil.which("nodejs")
GO = shutil.which("go")
ENGINES = ("goja", "node")


@pytest.fixture(scope="session")
def goja_harness():
    """The goja harness, built once for its sources (Go fetches goja from the
    module proxy the first time) and kept in the user's cache under their
    digest, so other test workers, the second Blender version's run and
    later runs reuse it; one worker builds while the others wait on a lock,
    and the build goes to a temporary name first, so no worker runs a
    half-written binary."""
    assert GO, "Go builds the goja harness of the Flamenco tests: install it (apt-get install golang)"
    src = os.path.join(ROOT, "tests", "flamenco_goja")
    digest = hashlib.sha256()
    for name in sorted(os.listdir(src)):
        with open(os.path.join(src, name), "rb") as f:
            digest.update(name.encode() + b"\0" + f.read())
    cache = os.path.join(os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache"), "sdf_render")
    exe = os.path.join(cache, f"flamenco_goja-{digest.hexdigest()[:16]}")
    if os.path.isfile(exe):
        return exe
    os.makedirs(cache, exist_ok=True)
    # one build: a second worker waits for the first's (both at once took twice the CPU, 27 s each)
    with open(f"{exe}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not os.path.isfile(exe):
            tmp = f"{exe}.{os.getpid()}.tmp"
            # without inlining (-l) a cold build takes a fifth less CPU (20 s against 25 s here); the harness runs in ms
            res = subprocess.run([GO, "build", "-buildvcs=false", "-gcflags=all=-l", "-o", tmp, "."], cwd=src,
                                 capture_output=True, text=True, timeout=600)
            assert res.returncode == 0, res.stderr[-3000:]
            os.replace(tmp, exe)
    return exe


@pytest.fixture(params=ENGINES)
def compile_job(request):
    """compile_job(**settings): the job the job type compiles, as JSON, under each engine."""
    if request.param == "goja":
        command = [request.getfixturevalue("goja_harness"), STANDINS, JOB_TYPE]
    else:
        assert NODE, "Node.js runs the Flamenco job type's tests: install it (apt-get install nodejs)"
        command = [NODE, os.path.join(ROOT, "tests", "flamenco_harness.js"), JOB_TYPE]

    def run(**settings) -> dict:
        base = {"frames": "1-250", "chunk_size": 10, "render_output_root": "/farm/renders/shot010",
                "file_name": "shot010_####.exr", "samples": 0, "scene": "Scene", "blendfile": "/farm/shot010.blend"}
        res = subprocess.run([*command, json.dumps({**base, **settings})], capture_output=True, text=True, timeout=60)
        assert res.returncode == 0, res.stderr
        return json.loads(res.stdout)
    return run


def test_a_ten_thousand_frame_job_becomes_a_thousand_tasks_that_cover_it_once(ext_mod, compile_job):
    frames = ext_mod("addon.core.frames")
    cli = ext_mod("addon.blender.cli")
    job = compile_job(frames="1-10000", chunk_size=10, samples=16)
    assert job["error"] is None and job["label"] == "SDF Bake"
    assert {"frames", "chunk_size", "render_output_root", "file_name", "blendfile"} <= set(job["settings"])
    tasks = job["tasks"]
    assert len(tasks) == 1000
    covered = []
    for task in tasks:
        (cmd,) = task["commands"]
        p = cmd["params"]
        assert task["type"] == "blender" and cmd["type"] == "blender-render"
        assert p["exe"] == "{blender}" and p["exeArgs"] == "{blenderArgs}" and p["blendfile"] == "/farm/shot010.blend"
        args = p["args"]
        assert args[:3] == ["-c", "sdf", "bake"]
        parsed = cli.parse_bake_args(args[3:])  # what `blender -c sdf` hands the extension's command
        assert parsed.out == ["/farm/renders/shot010/shot010_####.exr"] and parsed.samples == 16
        assert parsed.scene == "Scene" and not parsed.overwrite
        chunk = frames.parse_frames(parsed.frames)
        assert len(chunk) == 10 and task["name"] == f"sdf-bake-{parsed.frames}"
        covered += chunk
    assert covered == list(range(1, 10001))


def test_irregular_ranges_chunk_as_flamenco_does_and_the_bake_reads_every_chunk(ext_mod, compile_job):
    frames = ext_mod("addon.core.frames")
    job = compile_job(frames="1-10,20-25,40", chunk_size=4)
    chunks = [t["commands"][0]["params"]["args"][6] for t in job["tasks"]]
    assert chunks == ["1-4", "5-8", "9,10,20,21", "22-25", "40"]
    assert [f for c in chunks for f in frames.parse_frames(c)] == list(range(1, 11)) + list(range(20, 26)) + [40]
    # the scene's own samples unless the job sets some
    assert "--samples" not in job["tasks"][0]["commands"][0]["params"]["args"]


@pytest.mark.parametrize("settings, message", [
    (dict(file_name="shot.exr"), "needs a run of #"),
    (dict(file_name="shot_####.jpg"), "must end in .exr or .png"),
    (dict(chunk_size=-3), "chunk_size must be at least 1"),
    (dict(chunk_size=0), "chunk_size must be at least 1"),
])
def test_bad_settings_are_refused_with_a_reason(settings, message, compile_job):
    job = compile_job(**settings)
    assert job["tasks"] == [] and message in job["error"]


def test_both_engines_compile_the_same_job(goja_harness):
    """goja and Node.js give the same tasks, byte for byte, on a job with an
    irregular range, a scene and samples."""
    settings = json.dumps({"frames": "1-10,20-25,40,3", "chunk_size": 3, "render_output_root": "/farm/out/",
                           "file_name": "a/b_##.png", "samples": 4, "scene": "Shot 1", "blendfile": "/farm/x.blend"})
    outs = [subprocess.run(cmd + [settings], capture_output=True, text=True, timeout=60).stdout
            for cmd in ([goja_harness, STANDINS, JOB_TYPE], [NODE, os.path.join(ROOT, "tests", "flamenco_harness.js"),
                                                             JOB_TYPE])]
    assert json.loads(outs[0])["tasks"] and outs[0] == outs[1]
