# SPDX-License-Identifier: GPL-3.0-or-later
"""Frame ranges and numbered output paths for animation bakes.

A range is what Blender's own ``-f`` takes and a farm's job types write:
comma-separated items, each a frame (``300``), a span (``1-250``) or a span
with a step (``310-320x2``: 310, 312, ... 320). Output paths number frames
with Blender's ``#`` convention: a run of ``#`` is the frame, zero-padded to
the run's length; a path without ``#`` gets ``####`` before its extension.
"""
from __future__ import annotations

import os
import re

# The most frames one range may name: a typo such as 1-10000000 is refused
# rather than baked for a month.
MAX_FRAMES = 1_000_000

_ITEM = re.compile(r"^\s*(-?\d+)\s*(?:-\s*(-?\d+)\s*(?:x\s*(\d+)\s*)?)?$")


class FrameRangeError(ValueError):
    """A malformed or empty frame range; the message quotes the bad part."""


def parse_frames(text: str) -> list[int]:
    """The frames a range names, in the order given, each once."""
    if not text or not text.strip():
        raise FrameRangeError("the frame range is empty: give frames such as 1-250 or 1-250,300,310-320x2")
    out: list[int] = []
    seen: set[int] = set()
    for item in text.split(","):
        m = _ITEM.match(item)
        if m is None:
            raise FrameRangeError(f"cannot read {item.strip()!r} in frame range {text!r}: use N, A-B or A-BxSTEP")
        first = int(m.group(1))
        last = int(m.group(2)) if m.group(2) is not None else first
        step = int(m.group(3)) if m.group(3) is not None else 1
        if step < 1:
            raise FrameRangeError(f"step {step} in {item.strip()!r}: a step is a whole number of at least 1")
        if last < first:
            raise FrameRangeError(f"{item.strip()!r} in frame range {text!r} ends before it starts")
        if (last - first) // step + 1 + len(out) > MAX_FRAMES:
            raise FrameRangeError(f"frame range {text!r} names more than {MAX_FRAMES:,} frames")
        for f in range(first, last + 1, step):
            if f not in seen:
                seen.add(f)
                out.append(f)
    return out


_HASHES = re.compile(r"#+")


def frame_path(pattern: str, frame: int) -> str:
    """``pattern`` with its last run of ``#`` in the file name replaced by
    the frame, zero-padded to the run's length (``####`` before the
    extension where there is none). Negative frames keep their sign."""
    folder, name = os.path.split(pattern)
    runs = list(_HASHES.finditer(name))
    if not runs:
        stem, ext = os.path.splitext(name)
        name, runs = f"{stem}####{ext}", None
        runs = list(_HASHES.finditer(name))
    run = runs[-1]
    width = run.end() - run.start()
    number = f"-{abs(frame):0{width}d}" if frame < 0 else f"{frame:0{width}d}"
    return os.path.join(folder, name[:run.start()] + number + name[run.end():])
