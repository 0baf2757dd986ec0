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
