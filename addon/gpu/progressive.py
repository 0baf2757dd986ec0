# SPDX-License-Identifier: GPL-3.0-or-later
"""GPU side of progressive viewport rendering: per-viewport float targets,
one pass at a time, and the depth-tested composite over Blender's drawing.

The schedule (what to draw next) is ``core.progressive.Schedule``; this
module only executes passes with the shared :class:`Renderer`.
"""
from __future__ import annotations

import time
from typing import Optional

import gpu

from ..core.codegen import Program
from ..core.frame import Lighting, TraceSettings, View
from ..core.progressive import PREVIEW, Pass
from .renderer import Renderer, tiles

# Tile edge of full-quality viewport passes: small enough that one tile is a
# short stall even on a software renderer.
VIEWPORT_TILE = 128


class _Buffers:
    """Trace outputs (colour, geometry, stats + depth) of one size."""

    def __init__(self, width: int, height: int) -> None:
        self.size = (width, height)
        self.textures = [gpu.types.GPUTexture((width, height), format="RGBA32F") for _ in range(3)]
        self.depth = gpu.types.GPUTexture((width, height), format="DEPTH32F_STENCIL8")
        self.framebuffer = gpu.types.GPUFrameBuffer(color_slots=self.textures, depth_slot=self.depth)

    @property
    def color(self) -> gpu.types.GPUTexture:
        return self.textures[0]

    @property
    def stats(self) -> gpu.types.GPUTexture:
        return self.textures[2]


class ProgressiveTarget:
    """Float targets of one viewport.

    ``preview`` holds the cheap first pass; ``first`` the pixel-centre sample
    (its stats carry the window depth used for compositing, and where the
    later samples may start); ``scratch`` each later sample; ``accum`` the
    running sum of all samples' colour; ``blocks`` the centre sample's block
    starts.
    """

    def __init__(self) -> None:
        self.size: Optional[tuple[int, int]] = None
        self.preview_size: Optional[tuple[int, int]] = None
        self.preview: Optional[_Buffers] = None
        self.first: Optional[_Buffers] = None
        self.scratch: Optional[_Buffers] = None
        self.accum: Optional[gpu.types.GPUTexture] = None
        self.blocks: Optional[gpu.types.GPUTexture] = None  # the first pass's block starts (shared-start programs)
        self.accum_fb = None
        self._pending: Optional[tuple[Pass, list, float]] = None  # pass, tiles left, seconds so far
        self._tile_seconds = 0.0  # running estimate of one tile's cost, to size draws to the budget

    def ensure(self, size: tuple[int, int], preview_size: tuple[int, int]) -> None:
        if size != self.size:
            self.first = _Buffers(*size)
            self.scratch = None
            self.accum = gpu.types.GPUTexture(size, format="RGBA32F")
            self.blocks = gpu.types.GPUTexture(Renderer.block_target_size(*size), format="RGBA32F")
            self.accum_fb = gpu.types.GPUFrameBuffer(color_slots=(self.accum,))
            self.size = size
        if preview_size != self.preview_size:
            self.preview = _Buffers(*preview_size)
            self.preview_size = preview_size

    def cancel(self) -> None:
        """Drop a partly drawn pass (its inputs changed)."""
        self._pending = None

    def run(self, renderer: Renderer, p: Pass, program: Program, view: View, trace: TraceSettings,
            lighting: Lighting, budget: float = float("inf")) -> Optional[float]:
        """Work on one pass for about ``budget`` seconds (at least one tile).
        Returns the pass's total time (GPU finished) once it is complete, or
        None while tiles remain for later redraws. The preview always
        completes at once."""
        t0 = time.perf_counter()
        if p.kind == PREVIEW:
            renderer.trace_into(program, view, trace, lighting, self.preview.framebuffer)
            _sync(self.preview.framebuffer)
            return time.perf_counter() - t0
        if p.index == 0:
            buffers = self.first
        else:
            if self.scratch is None:
                self.scratch = _Buffers(*self.size)
            buffers = self.scratch
        if self._pending is None or self._pending[0] != p:
            # one sample per draw: (sample index, tile) work items, sample by sample
            items = [(p.index + k, t) for k in range(p.count) for t in tiles(view.width, view.height, VIEWPORT_TILE)]
            self._pending = (p, items, 0.0)
        _, left, spent = self._pending
        while left:
            # as many tiles of the current row as the remaining budget affords, as one draw
            elapsed = time.perf_counter() - t0
            n = 1
            if budget == float("inf"):
                n = len(left) + 1
            elif self._tile_seconds > 0.0:
                n = max(1, int((budget - elapsed) / self._tile_seconds))
            sample, first = left.pop(0)
            run = [first]
            while left and len(run) < n and left[0][0] == sample and left[0][1][1] == first[1]:
                run.append(left.pop(0)[1])
            x, y = first[0], first[1]
            rect = (x, y, run[-1][0] + run[-1][2] - x, first[3])
            t1 = time.perf_counter()
            # the centre sample starts from its block's ray and keeps each
            # pixel's clear start; the later samples start there
            renderer.trace_into(program, view, trace, lighting, buffers.framebuffer, samples=1,
                                sample_base=sample, only=[rect],
                                starts=self.blocks if sample == 0 else self.first.stats,
                                pixel_starts=1 if sample == 0 else 2)
            _sync(buffers.framebuffer)
            if not left or left[0][0] != sample:
                self._accumulate(renderer, buffers, first_sample=sample == 0)
            per_tile = (time.perf_counter() - t1) / len(run)
            self._tile_seconds = per_tile if self._tile_seconds == 0.0 else 0.5 * (self._tile_seconds + per_tile)
            if time.perf_counter() - t0 >= budget:
                break
        if left:
            self._pending = (p, left, spent + time.perf_counter() - t0)
            return None
        self._pending = None
        return spent + time.perf_counter() - t0

    def _accumulate(self, renderer: Renderer, buffers: "_Buffers", first_sample: bool) -> None:
        """Add a finished sample's colour into the running sum."""
        renderer.accumulate(self.accum_fb, self.size, buffers.color, 1.0, clear=first_sample)
        _sync(self.accum_fb)

    def composite(self, renderer: Renderer, samples_done: int, target_size: tuple[int, int],
                  srgb_target: bool) -> None:
        """Draw the current result over the bound framebuffer, depth-tested
        against what Blender drew there. ``srgb_target``: the framebuffer
        encodes sRGB itself (Blender's viewport overlay buffer)."""
        if samples_done > 0:
            color, depth, weight = self.accum, self.first.stats, 1.0 / samples_done
        else:
            color, depth, weight = self.preview.color, self.preview.stats, 1.0
        gpu.state.depth_test_set("LESS_EQUAL")
        gpu.state.depth_mask_set(True)
        gpu.state.blend_set("ALPHA_PREMULT")
        renderer.draw_utility("composite", color_tex=color, depth_tex=depth,
                              target_size=(float(target_size[0]), float(target_size[1])), weight=weight,
                              srgb_target=1.0 if srgb_target else 0.0)
        gpu.state.blend_set("NONE")
        gpu.state.depth_mask_set(False)
        gpu.state.depth_test_set("NONE")

    def free(self) -> None:
        self._pending = None
        self.preview = self.first = self.scratch = None
        self.accum = self.accum_fb = None
        self.size = self.preview_size = None


def _sync(framebuffer) -> None:
    """Wait for the GPU to finish (a one-pixel read-back), so pass times are real."""
    with framebuffer.bind():
        framebuffer.read_color(0, 0, 1, 1, 4, 0, "FLOAT")
