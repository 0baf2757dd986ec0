# SPDX-License-Identifier: GPL-3.0-or-later
"""The ./sdf launcher's setup failures: one clear message naming the
apt-get line, never a traceback."""
from __future__ import annotations

import os
import shutil
import stat
import subprocess

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
REQS_LINE = next(l for l in open(os.path.join(ROOT, "sdf")) if l.startswith("REQS=")).split("=", 1)[1].strip().strip('"')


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
