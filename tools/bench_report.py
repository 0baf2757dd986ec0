# SPDX-License-Identifier: GPL-3.0-or-later
"""The header every ``./sdf bench`` report in bench/ starts with: when, on
which commit, machine and GL renderer it was measured, and the command that
reproduces it."""
from __future__ import annotations

import os
import platform
import subprocess
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _commit() -> str:
    def git(*args: str) -> str:
        return subprocess.run(["git", "-C", ROOT, *args], capture_output=True, text=True).stdout.strip()
    commit = git("rev-parse", "--short", "HEAD") or "unknown"
    dirty = git("status", "--porcelain", "--untracked-files=no", "--", "addon", "glsl", "tools")
    return commit + (" with uncommitted changes" if dirty else "")


def _cpu() -> str:
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def header(title: str, command: str, renderer: str) -> list[str]:
    """Markdown lines: the title, then date, commit, machine, renderer, command."""
    try:
        import bpy
        blender = "bpy " + bpy.app.version_string
    except ImportError:
        blender = "no bpy"
    return [f"# {title}", "",
            f"Measured {time.strftime('%Y-%m-%d %H:%M')} on commit {_commit()}; {_cpu()}, "
            f"{os.cpu_count()} cores; GL renderer {renderer}; {blender}. Reproduce: `{command}`.", ""]


def write(name: str, lines: list[str]) -> str:
    """Write bench/NAME.md and return its path."""
    out = os.path.join(ROOT, "bench")
    os.makedirs(out, exist_ok=True)
    path = os.path.join(out, name + ".md")
    with open(path, "w", encoding="utf-8") as f:
        f.write("\n".join(lines) + "\n")
    return path
