# SPDX-License-Identifier: GPL-3.0-or-later
"""Progressive rendering schedule (Balint & Valasek 2018, section 6): the
first pass after any change is cheap, later passes add one jittered sample
each until the target is reached; then nothing more is traced.

Pure logic: which pass comes next for one viewport, when to reset, and the
sizes of the preview and full-quality targets.
"""
from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass
from typing import Iterable, Optional

PREVIEW = "PREVIEW"
SAMPLE = "SAMPLE"

# The largest full-quality target: larger viewports (8K) render at this many
# pixels and are upscaled, so memory and per-pass time stay bounded.
MAX_INTERNAL_PIXELS = 3840 * 2160
# The preview pass never traces more rays than this, whatever the divisor.
MAX_PREVIEW_PIXELS = 640 * 360


@dataclass(frozen=True)
class Pass:
    """One unit of progressive work: the cheap preview, or ``count`` samples
    from ``index`` on at full quality. Index 0, the unjittered pixel-centre
    ray, is a pass of its own; later passes add mirrored pairs."""

    kind: str
    index: int = 0
    count: int = 1


def scaled_size(width: int, height: int, max_pixels: int, divisor: int = 1) -> tuple[int, int]:
    """A target size for a viewport: divided by ``divisor`` and shrunk to at
    most ``max_pixels``, keeping the aspect ratio, never below 1x1."""
    w, h = max(1, width), max(1, height)
    f = 1.0 / max(divisor, 1)
    if w * h * f * f > max_pixels:
        f = math.sqrt(max_pixels / (w * h))
    return max(1, int(round(w * f))), max(1, int(round(h * f)))


def fingerprint(parts: Iterable[bytes | str]) -> str:
    """A stable digest of everything a pass depends on."""
    h = hashlib.sha1()
    for p in parts:
        h.update(p if isinstance(p, bytes) else p.encode())
        h.update(b"\0")
    return h.hexdigest()


class Schedule:
    """Pass sequence of one viewport: PREVIEW, the centre sample, then
    mirrored pairs of samples up to the target."""

    def __init__(self, target_samples: int = 16) -> None:
        self.target_samples = max(1, target_samples)
        self.key: Optional[str] = None
        self.preview_done = False
        self.samples_done = 0
        self.last_pass_seconds = 0.0
        self.resets = 0

    def update(self, key: str, target_samples: int) -> bool:
        """Start over when anything the image depends on changed. Returns
        True on a reset. Raising the target keeps the samples done."""
        target_samples = max(1, target_samples)
        if key != self.key:
            self.key = key
            self.preview_done = False
            self.samples_done = 0
            self.target_samples = target_samples
            self.resets += 1
            return True
        self.target_samples = target_samples
        return False

    def finish(self) -> None:
        """Mark the work done (nothing to trace, e.g. an empty scene)."""
        self.preview_done = True
        self.samples_done = self.target_samples

    def next_pass(self) -> Optional[Pass]:
        if not self.preview_done:
            return Pass(PREVIEW)
        if self.samples_done < self.target_samples:
            n = 1 if self.samples_done == 0 else min(2, self.target_samples - self.samples_done)
            return Pass(SAMPLE, self.samples_done, n)
        return None

    def complete(self, p: Pass, seconds: float) -> None:
        self.last_pass_seconds = seconds
        if p.kind == PREVIEW:
            self.preview_done = True
        else:
            self.samples_done = p.index + p.count

    @property
    def converged(self) -> bool:
        return self.next_pass() is None

    @property
    def showing_preview(self) -> bool:
        return self.samples_done == 0
