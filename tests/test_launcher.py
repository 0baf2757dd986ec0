# SPDX-License-Identifier: GPL-3.0-or-later
"""The ./sdf launcher's setup failures: one clear message naming the
apt-get line, never a traceback."""
from __future__ import annotations

import os
import shutil
import stat
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
_LAUNCHER_LINES = open(os.path.join(ROOT, "sdf")).read().splitlines()
# the requirements of the default venv: REQS with the first of BPY_VERSIONS
_DEFAULT_BPY = next(l for l in _LAUNCHER_LINES if l.startswith("BPY_VERSIONS=")).split("=", 1)[1].strip('"').split()[0]
REQS_LINE = next(l for l in _LAUNCHER_LINES if l.startswith("REQS=")).split("=", 1)[1].strip().strip('"').replace(
    "$BPY_VERSION", _DEFAULT_BPY)


def _copy_launcher(tmp_path):
    shutil.copy(os.path.join(ROOT, "sdf"), tmp_path / "sdf")
    return str(tmp_path / "sdf")


def _run(launcher, env_path, *args):
    env = {"PATH": env_path, "HOME": os.environ.get("HOME", "/root")}
    return subprocess.run(["/bin/sh", launcher, *args], capture_output=True, text=True, env=env, timeout=60)


def test_missing_python311(tmp_path):
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    for tool in ("dirname", "cat", "sed", "grep", "head"):
        os.symlink(shutil.which(tool), bin_dir / tool)
    res = _run(_copy_launcher(tmp_path), str(bin_dir), "test")
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "Python 3.11 is required" in lines[0] and "apt-get install" in lines[0]
    assert "Traceback" not in res.stderr


def test_missing_gl_libraries(tmp_path):
    """A venv whose bpy import fails the way a machine without libGL does."""
    launcher = _copy_launcher(tmp_path)
    venv_bin = tmp_path / ".venv" / "bin"
    venv_bin.mkdir(parents=True)
    fake = venv_bin / "python"
    fake.write_text("#!/bin/sh\necho 'ImportError: libEGL.so.1: cannot open shared object file: No such file or directory' >&2\nexit 1\n")
    fake.chmod(stat.S_IRWXU)
    (tmp_path / ".venv" / ".sdf-reqs").write_text(REQS_LINE + "\n")
    res = _run(launcher, os.environ["PATH"], "bake", "x.py", "--out", "x.exr")
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1, res.stderr
    assert "libEGL.so.1" in lines[0] and "apt-get install" in lines[0] and "libegl1" in lines[0]


def _env_echo_venv(tmp_path):
    """A venv whose python prints the two variables the launcher sets."""
    venv_bin = tmp_path / ".venv" / "bin"
    venv_bin.mkdir(parents=True)
    fake = venv_bin / "python"
    fake.write_text('#!/bin/sh\necho "blas=$OPENBLAS_NUM_THREADS hugepage=$NUMPY_MADVISE_HUGEPAGE"\n')
    fake.chmod(stat.S_IRWXU)
    for marker in (".sdf-reqs", ".sdf-gl-ok"):
        (tmp_path / ".venv" / marker).write_text(REQS_LINE + "\n")


def test_the_launcher_keeps_blas_threads_and_huge_pages_off_unless_set(tmp_path):
    """numpy's spinning BLAS threads and failed huge-page requests cost a
    1080p bake 0.6 s here (README "Speed"); a user's own values are kept."""
    launcher = _copy_launcher(tmp_path)
    _env_echo_venv(tmp_path)
    res = _run(launcher, os.environ["PATH"], "bake", "x.py", "--out", "x.exr")
    assert res.returncode == 0 and res.stdout.strip() == "blas=1 hugepage=0", res.stdout + res.stderr
    env = {"PATH": os.environ["PATH"], "HOME": os.environ.get("HOME", "/root"), "OPENBLAS_NUM_THREADS": "4",
           "NUMPY_MADVISE_HUGEPAGE": "1"}
    res = subprocess.run(["/bin/sh", launcher, "bake", "x.py"], capture_output=True, text=True, env=env, timeout=60)
    assert res.stdout.strip() == "blas=4 hugepage=1", res.stdout + res.stderr


def test_all_versions_runs_the_suite_once_per_tested_blender(tmp_path):
    """./sdf test --all-versions: the suite under each of BPY_VERSIONS, each
    in its own venv (the default one in .venv), and a failure in any fails
    the whole run; tests/core (no Blender) runs under the first only."""
    launcher = _copy_launcher(tmp_path)
    versions = next(l for l in _LAUNCHER_LINES if l.startswith("BPY_VERSIONS=")).split("=", 1)[1].strip('"').split()
    assert len(versions) >= 2 and versions[0].startswith("5.") and any(v.startswith("4.5.") for v in versions)
    for i, v in enumerate(versions):
        venv = tmp_path / (".venv" if i == 0 else f".venv-bpy-{v}")
        (venv / "bin").mkdir(parents=True)
        fake = venv / "bin" / "python"
        code = 1 if v == versions[-1] else 0
        fake.write_text(f'#!/bin/sh\necho "suite with bpy {v}: $*"\nexit {code}\n')
        fake.chmod(stat.S_IRWXU)
        reqs = REQS_LINE.replace(f"bpy=={versions[0]}", f"bpy=={v}")
        for marker in (".sdf-reqs", ".sdf-gl-ok"):
            (venv / marker).write_text(reqs + "\n")
    res = _run(launcher, os.environ["PATH"], "test", "--all-versions", "-k", "x")
    ran = [l for l in res.stdout.splitlines() if l.startswith("suite with bpy")]
    assert [l.split(":")[0] for l in ran] == [f"suite with bpy {v}" for v in versions], res.stdout + res.stderr
    assert all(l.endswith("-k x") for l in ran)  # the arguments reach pytest each time
    core = f"--ignore={tmp_path}/tests/core"
    assert core not in ran[0] and all(core in l for l in ran[1:]), res.stdout
    assert all(f"{tmp_path}/tests " in l for l in ran), res.stdout  # every version runs the Blender tests
    assert res.returncode == 1 and f"the suite failed against bpy {versions[-1]}" in res.stderr


QUIET_NUMPY = """
import ctypes, importlib, sys
sys.path.insert(0, sys.argv[1] + "/addon/blender")
import standalone
standalone.enable_from_source()
cli = importlib.import_module(standalone.MODULE + ".addon.blender.cli")
import numpy as np
np.dot(np.ones((300, 300)), np.ones((300, 300)))  # OpenBLAS's threads started
cli.main(["--help"])  # the entry of blender -c sdf
libs = sorted({l.split()[-1] for l in open("/proc/self/maps") if "openblas" in l.lower() and "/" in l})
lib = ctypes.CDLL(libs[0])
get = next(getattr(lib, n) for n in ("openblas_get_num_threads", "openblas_get_num_threads64_") if hasattr(lib, n))
print("threads", get(), "hugepage", np.core.multiarray._set_madvise_hugepage(False))
"""


def test_the_cli_command_quiets_numpy_as_the_launcher_does():
    """blender -c sdf runs in a Blender that started without the launcher's
    environment: its entry puts numpy's OpenBLAS on one thread and turns off
    huge-page advice itself, unless the user set either variable."""
    base = {k: v for k, v in os.environ.items() if k not in ("OPENBLAS_NUM_THREADS", "NUMPY_MADVISE_HUGEPAGE")}
    runs = {}
    for label, extra in (("unset", {}), ("user's", {"OPENBLAS_NUM_THREADS": "2", "NUMPY_MADVISE_HUGEPAGE": "1"})):
        res = subprocess.run([sys.executable, "-c", QUIET_NUMPY, ROOT], env={**base, **extra}, capture_output=True,
                             text=True, timeout=120)
        assert res.returncode == 0, res.stderr[-2000:]
        runs[label] = [l for l in res.stdout.splitlines() if l.startswith("threads")][-1]
    assert os.cpu_count() >= 2  # else OpenBLAS starts on one thread and the first case proves nothing
    assert runs["unset"] == "threads 1 hugepage False"
    assert runs["user's"] == "threads 2 hugepage True"
