# SPDX-License-Identifier: GPL-3.0-or-later
"""The ``sdf`` command line: ``blender -b file.blend -c sdf bake --out FILE``.

Exit codes: 0 done, 2 bad input (one-line reason on stderr).
"""
from __future__ import annotations

import argparse
import sys
import time
from typing import Sequence

import bpy

from .bake import BakeError, bake

USAGE = "sdf bake --out FILE [--width W] [--height H] [--samples N] [--scene NAME]"


class UsageError(Exception):
    """Bad command-line input (exit code 2)."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line instead of argparse's usage dump
        raise UsageError(message)


def _positive(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive whole number, got {text!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"expected a positive whole number, got {text!r}")
    return v


def bake_parser(prog: str = "sdf bake") -> argparse.ArgumentParser:
    p = _Parser(prog=prog, add_help=False)
    p.add_argument("--out", required=True, action="append", help="output file, .exr (all passes) or .png; repeat to write several from one render")
    p.add_argument("--width", type=_positive)
    p.add_argument("--height", type=_positive)
    p.add_argument("--samples", type=_positive)
    p.add_argument("--scene", help="scene name (default: the active scene)")
    return p


def parse_bake_args(argv: Sequence[str]) -> argparse.Namespace:
    """Parse bake options; raises UsageError with a one-line reason."""
    return bake_parser().parse_args(list(argv))


class TerminalProgress:
    """Tile progress on stderr for bakes that take more than a moment."""

    def __init__(self, delay: float = 0.5) -> None:
        self.start = time.perf_counter()
        self.delay = delay
        self.tty = sys.stderr.isatty()
        self.last_pct = -1

    def __call__(self, done: int, total: int) -> None:
        if total <= 1 or time.perf_counter() - self.start < self.delay and done < total:
            return
        pct = 100 * done // total
        if self.tty:
            sys.stderr.write(f"\rsdf bake: tile {done}/{total} ({pct}%)")
        elif pct // 10 != self.last_pct // 10 or done == total:
            sys.stderr.write(f"sdf bake: tile {done}/{total} ({pct}%)\n")
        self.last_pct = pct
        if done == total and self.tty:
            sys.stderr.write("\n")
        sys.stderr.flush()


def run_bake(args: argparse.Namespace) -> int:
    """Bake with parsed options; returns the exit code and prints the outcome."""
    scene = bpy.context.scene
    if args.scene:
        scene = bpy.data.scenes.get(args.scene)
        if scene is None:
            print(f"sdf bake: no scene named '{args.scene}'", file=sys.stderr)
            return 2
    try:
        res = bake(scene, args.out, args.width, args.height, args.samples, TerminalProgress())
    except BakeError as exc:
        print(f"sdf bake: {exc}", file=sys.stderr)
        return 2
    for p in res.problems:
        print(f"sdf bake: warning: {p}", file=sys.stderr)
    print(f"sdf bake: wrote {', '.join(res.paths)} ({res.width}x{res.height}, {res.seconds:.2f} s, "
          f"{res.mean_steps:.1f} steps/pixel)")
    return 0


def main(argv: Sequence[str]) -> int:
    """Entry of ``blender -c sdf ...``."""
    argv = list(argv)
    if not argv or argv[0] in ("-h", "--help", "help"):
        print(f"usage: {USAGE}")
        return 0 if argv else 2
    if argv[0] != "bake":
        print(f"sdf: unknown command '{argv[0]}' (usage: {USAGE})", file=sys.stderr)
        return 2
    try:
        args = parse_bake_args(argv[1:])
    except UsageError as exc:
        print(f"sdf bake: {exc}", file=sys.stderr)
        return 2
    return run_bake(args)


_cli_handle = None


def register() -> None:
    global _cli_handle
    if hasattr(bpy.utils, "register_cli_command"):
        _cli_handle = bpy.utils.register_cli_command("sdf", main)


def unregister() -> None:
    global _cli_handle
    if _cli_handle is not None:
        bpy.utils.unregister_cli_command(_cli_handle)
        _cli_handle = None
