# SPDX-License-Identifier: GPL-3.0-or-later
"""The one renderer: compiles generated programs (cached by structural key),
owns the offscreen targets and uniform buffers, and draws tiles.

The viewport, the bake and the tests all go through :class:`Renderer`.
"""
from __future__ import annotations

import dataclasses
import hashlib
from dataclasses import dataclass, field
from typing import Callable, Optional

import bpy  # noqa: F401  (makes the gpu module importable under the bpy wheel)
import gpu
import numpy as np
from gpu_extras.batch import batch_for_shader

from ..core import user_glsl
from ..core.codegen import Program, read_glsl, with_private_values
from ..core.frame import FRAME_LAYOUT, Lighting, TraceSettings, View, fixed_frame_mask, pack_frame
from ..core.steps import run_to_end
from .compile_log import captured_output
from .context import ensure_gpu
from .readback import buffer_to_array

MISS_DEPTH = 1e10
_FULLSCREEN = ((-1.0, -1.0), (3.0, -1.0), (-1.0, 3.0))


class ShaderError(RuntimeError):
    """A generated or user shader failed to compile."""


# Fragment sources above this size are where drivers start to give up
# (llvmpipe: about 1,000 primitives).
LARGE_SOURCE_BYTES = 256 * 1024


def compile_failure_message(program: Program, exc: Exception) -> str:
    """One line for the user: what failed and the likely limit. Blender's own
    text ("see console") is not passed on; the driver's log still is printed
    to the system console by Blender."""
    kib = len(program.fragment_source) / 1024
    if len(program.fragment_source) > LARGE_SOURCE_BYTES:
        return (f"SDF shader failed to compile: the scene's generated shader is {kib:.0f} KiB, more than this "
                f"GPU driver's compiler accepts; use fewer SDF objects or join them into fewer operations")
    detail = str(exc).split(",")[0].strip() or type(exc).__name__
    return f"SDF shader failed to compile ({kib:.0f} KiB of GLSL): {detail}; the driver's log is in the system console"


def software_renderer(name: str) -> bool:
    """Whether a GL renderer's name is one of the CPU rasterisers (Mesa's
    llvmpipe, softpipe and lavapipe, SwiftShader)."""
    name = name.lower()
    return any(k in name for k in ("llvmpipe", "softpipe", "lavapipe", "swiftshader"))


@dataclass
class RenderResult:
    """Float32 images, rows top to bottom: ``color`` RGBA, ``depth`` planar
    camera depth (1e10 on a miss), ``normal`` world-space unit normal (zero on
    a miss), ``steps`` sphere-tracing iterations of the pixel-centre ray.
    The single-channel images are strided views of the read-back targets."""

    color: np.ndarray
    depth: np.ndarray
    normal: np.ndarray
    steps: np.ndarray
    inner_steps: Optional[np.ndarray] = None  # estimator iterations (algebraic surfaces)
    variant: str = ""  # the program's value variant (codegen.choose_variant)
    block_steps: Optional[np.ndarray] = None  # each pixel's share of its block ray's steps (bakes)
    albedo: Optional[np.ndarray] = None  # the pixel centre's albedo, (H, W, 3), zero on a miss (bakes)
    ids: Optional[np.ndarray] = None  # the pixel centre's pick id, (H, W) int32, 0 on a miss (Program.id_names)
    object_index: Optional[np.ndarray] = None  # Cycles' Object Index pass: the hit object's pass_index (bakes)
    metadata: dict = field(default_factory=dict)  # header attributes for image files (camera matrices, stamps)

    def mean_steps(self) -> float:
        """Field evaluations per pixel of the pixel-centre rays, block rays included."""
        total = self.steps.mean()
        return float(total + (self.block_steps.mean() if self.block_steps is not None else 0.0))


def view_for(program: Program, view: View) -> View:
    """The view as the program draws it: re-based on the origin a folded
    program holds its placements around (core/rebase.py), or on the view's
    own (the program's values are re-based per draw)."""
    if program.variant == "constant":
        return dataclasses.replace(view, focus=np.asarray(program.origin, dtype=np.float64))
    return view


def tile_edge(tile_size: int) -> int:
    """Tile edge of one draw (one ray per pixel per draw)."""
    return max(16, int(tile_size))


# Ray samples one bake draw may trace (pixels times samples): a 512 x 512
# tile with 16 samples. Fewer, longer draws cost less (2x measured at
# 1080p, 16 samples, llvmpipe); the cap keeps each draw short enough for
# drivers' watchdogs.
RAYS_PER_DRAW = 512 * 512 * 16
# Edge in pixels of the blocks whose rays a bake traces first, so that each
# pixel's rays start where its block is proven clear (SDF_SHARED_START
# programs; README "Speed").
BLOCK = 4


def samples_per_draw(pixels: int, samples: int) -> int:
    """Samples a bake draw of ``pixels`` traces at once."""
    return max(1, min(samples, RAYS_PER_DRAW // max(pixels, 1)))


def tiles(width: int, height: int, edge: int) -> list[tuple[int, int, int, int]]:
    """(x, y, w, h) tiles covering the image, y measured from the bottom row."""
    return [
        (x, y, min(edge, width - x), min(edge, height - y))
        for y in range(0, height, edge)
        for x in range(0, width, edge)
    ]


def _tile(readback, height: int, width: int) -> np.ndarray:
    """The first height x width RGBA pixels of a flat read-back buffer."""
    return np.asarray(readback)[: height * width * 4].reshape(height, width, 4)


class _Target:
    """Four float colour attachments (colour, geometry, stats, albedo) plus
    depth, and the float sum of the samples' colour, reused while the size
    fits."""

    def __init__(self, width: int, height: int) -> None:
        self.width, self.height = width, height
        self.textures = [gpu.types.GPUTexture((width, height), format="RGBA32F") for _ in range(4)]
        self.depth = gpu.types.GPUTexture((width, height), format="DEPTH32F_STENCIL8")
        self.accum = gpu.types.GPUTexture((width, height), format="RGBA32F")
        self.bind_framebuffers()

    def bind_framebuffers(self) -> None:
        """(Re)make the framebuffers over the textures. Textures are shared
        between Blender's GPU contexts, framebuffers are not: a render
        engine's render runs in a context of its own, so each render makes
        them afresh in whatever context is current."""
        self.framebuffer = gpu.types.GPUFrameBuffer(color_slots=self.textures, depth_slot=self.depth)
        self.accum_fb = gpu.types.GPUFrameBuffer(color_slots=(self.accum,))

    def free(self) -> None:
        # GPUTexture has no explicit free; dropping the references releases them.
        self.framebuffer = self.accum_fb = None
        self.textures = []
        self.depth = self.accum = None


class _TileTargets:
    """A bake's tile target and its block pass's, each reused while it is
    big enough, with framebuffers of the current context."""

    def __init__(self) -> None:
        self.tile: Optional[_Target] = None
        self.blocks: Optional[_Target] = None

    @staticmethod
    def _grown(t: Optional[_Target], width: int, height: int) -> tuple[_Target, bool]:
        """``t`` where it is big enough, else a new target of this size (``t``
        freed); and whether it is new."""
        if t is not None and t.width >= width and t.height >= height:
            return t, False
        if t is not None:
            t.free()
        return _Target(width, height), True

    def tile_for(self, width: int, height: int) -> _Target:
        self.tile, new = self._grown(self.tile, width, height)
        if not new:
            self.tile.bind_framebuffers()
        if self.blocks is not None:
            self.blocks.bind_framebuffers()
        return self.tile

    def blocks_for(self, width: int, height: int) -> _Target:
        self.blocks, _ = self._grown(self.blocks, width, height)
        return self.blocks

    def free(self) -> None:
        for t in (self.tile, self.blocks):
            if t is not None:
                t.free()
        self.tile = self.blocks = None


class Renderer:
    """Owner of every GPU resource the add-on creates."""

    def __init__(self) -> None:
        self._shaders: dict[str, gpu.types.GPUShader] = {}
        self._batches: dict[str, gpu.types.GPUBatch] = {}
        self._targets = _TileTargets()  # shared by every draw that runs to its end
        self._failed: dict[str, str] = {}
        self._data: Optional[tuple] = None  # (content digest, texture, the values array it came from)
        self._no_blocks = self._no_frame = None
        self._user_checks: dict[str, list[tuple[Optional[int], str]]] = {}  # a Text's digest -> its errors
        self.compile_count = 0  # every compile attempt, failed ones included
        self._software: Optional[bool] = None  # whether the GL renderer runs on the CPU (read once)

    # -- shaders ---------------------------------------------------------
    def is_compiled(self, program: Program) -> bool:
        """Whether drawing the program needs no compile (compiled, or known to fail)."""
        return program.key in self._shaders or program.key in self._failed

    def shader(self, program: Program) -> gpu.types.GPUShader:
        """The compiled shader for a program, compiling only on a new key."""
        sh = self._shaders.get(program.key)
        if sh is not None:
            return sh
        if program.key in self._failed:  # never retry a known failure every frame
            raise ShaderError(self._failed[program.key])
        ensure_gpu()
        if self._software is None:
            self._software = software_renderer(gpu.platform.renderer_get())
        # software renderers read a uniform program's values from a private copy (codegen.with_private_values)
        source = with_private_values(program).fragment_source if self._software else program.fragment_source
        info = gpu.types.GPUShaderCreateInfo()
        info.typedef_source(program.typedef_source)
        info.uniform_buf(0, "FrameData", "frame")
        info.uniform_buf(1, "SceneData", "scene")
        info.vertex_in(0, "VEC2", "pos")
        if program.has_texture:
            info.sampler(1, "FLOAT_2D", "scene_data")
        if program.shared_start:
            info.sampler(2, "FLOAT_2D", "block_start")
        if program.entry == "probe":
            info.sampler(0, "FLOAT_2D", "points")
            info.fragment_out(0, "VEC4", "out_color")
        else:
            info.fragment_out(0, "VEC4", "out_color")
            info.fragment_out(1, "VEC4", "out_geometry")
            info.fragment_out(2, "VEC4", "out_stats")
            if program.albedo_out:
                info.fragment_out(3, "VEC4", "out_albedo")
            if hasattr(info, "depth_write"):  # Blender 4.3+; 4.2 takes gl_FragDepth as it is
                info.depth_write("ANY")
        info.vertex_source(program.vertex_source)
        info.fragment_source(source)
        self.compile_count += 1
        try:
            sh = gpu.shader.create_from_info(info)
        except Exception as exc:  # Blender raises a bare Exception on compile errors
            self._failed[program.key] = compile_failure_message(program, exc)
            raise ShaderError(self._failed[program.key]) from exc
        self._shaders[program.key] = sh
        self._batches[program.key] = batch_for_shader(sh, "TRIS", {"pos": _FULLSCREEN})
        return sh

    def check_user_code(self, source: str) -> list[tuple[Optional[int], str]]:
        """Compile one user Text on its own (core/user_glsl.check_source),
        once per content: [] when it compiles, else the compiler's errors as
        (line in the Text, message; see user_glsl.error_text). Raises UserCodeError for a Text that is
        no SDF at all (empty, no sdf(), preprocessor lines)."""
        digest = hashlib.sha1(source.encode("utf-8", errors="replace")).hexdigest()
        known = self._user_checks.get(digest)
        if known is not None:
            return known
        code = user_glsl.prepare(source, "u0_")
        ensure_gpu()
        info = gpu.types.GPUShaderCreateInfo()
        info.vertex_in(0, "VEC2", "pos")
        info.fragment_out(0, "VEC4", "out_color")
        info.vertex_source(read_glsl("fullscreen_vert.glsl"))
        info.fragment_source(user_glsl.check_source(code))
        self.compile_count += 1
        failure = None
        with captured_output() as log:
            try:
                gpu.shader.create_from_info(info)
            except Exception as exc:  # Blender raises a bare Exception on compile errors
                failure = exc
        errors = []
        if failure is not None:
            errors = (user_glsl.compile_errors(log.text, code.prefix, code.source)
                      or [(None, "the compiler rejected it and gave no message")])
        self._user_checks[digest] = errors
        return errors

    def utility_shader(self, name: str) -> gpu.types.GPUShader:
        """Fixed helper shaders of the progressive viewport ('composite' or
        'accumulate'), compiled once and cached beside the scene shaders."""
        key = f"utility:{name}"
        sh = self._shaders.get(key)
        if sh is not None:
            return sh
        ensure_gpu()
        info = gpu.types.GPUShaderCreateInfo()
        info.vertex_in(0, "VEC2", "pos")
        info.fragment_out(0, "VEC4", "out_color")
        if name == "composite":
            info.sampler(0, "FLOAT_2D", "color_tex")
            info.sampler(1, "FLOAT_2D", "depth_tex")
            info.push_constant("VEC2", "target_size")
            info.push_constant("FLOAT", "weight")
            info.push_constant("FLOAT", "srgb_target")
            if hasattr(info, "depth_write"):  # Blender 4.3+; 4.2 takes gl_FragDepth as it is
                info.depth_write("ANY")
        elif name == "accumulate":
            info.sampler(0, "FLOAT_2D", "source_tex")
            info.push_constant("FLOAT", "scale")
        else:
            raise ValueError(f"unknown utility shader {name!r}")
        info.vertex_source(read_glsl("fullscreen_vert.glsl"))
        info.fragment_source(read_glsl(f"main_{name}.glsl"))
        sh = gpu.shader.create_from_info(info)
        self.compile_count += 1
        self._shaders[key] = sh
        self._batches[key] = batch_for_shader(sh, "TRIS", {"pos": _FULLSCREEN})
        return sh

    def draw_utility(self, name: str, **uniforms) -> None:
        """Draw a utility shader over the bound framebuffer; textures and
        floats/vectors are set by uniform name."""
        sh = self.utility_shader(name)
        sh.bind()
        for k, v in uniforms.items():
            if isinstance(v, gpu.types.GPUTexture):
                sh.uniform_sampler(k, v)
            else:
                sh.uniform_float(k, v)
        self._batches[f"utility:{name}"].draw(sh)

    def _bind_blocks(self, shader, program: Program, frame_ubo, scene_ubo, block_start=None, origin=None) -> None:
        for name, ubo in (("frame", frame_ubo), ("scene", scene_ubo)):
            if ubo is None:
                continue
            try:
                shader.uniform_block(name, ubo)
            except ValueError:
                pass  # optimised away: the program does not read it
        if program.has_texture:
            shader.uniform_sampler("scene_data", self._data_texture(program, origin))
        if program.shared_start:
            # a draw with no block pass (FrameData block 0) reads none
            shader.uniform_sampler("block_start", block_start if block_start is not None else self._no_blocks_texture())

    def _data_texture(self, program: Program, origin=None) -> gpu.types.GPUTexture:
        """The program's scene_data texture (the data-driven program's tree,
        or the instance tables) around ``origin``, uploaded once per content.
        The same program and origin are recognised without hashing again: a
        draw binds it per tile, and at 10,000 objects it is 1.4 MB."""
        origin = np.zeros(3) if origin is None else np.asarray(origin, dtype=np.float64).reshape(3)
        known = (program.key, id(program), origin.tobytes())
        if self._data is not None and self._data[2] == known:
            return self._data[1]
        texels = program.texels_at(origin)
        digest = hashlib.sha1(texels.tobytes()).hexdigest()
        if self._data is None or self._data[0] != digest:
            h, w = texels.shape[:2]
            limit = gpu.capabilities.max_texture_size_get()
            if h > limit:
                raise ShaderError(f"SDF scene too large: its data needs {h} texture rows and this GPU's textures "
                                  f"hold {limit} (GL_MAX_TEXTURE_SIZE); use fewer SDF objects")
            buf = gpu.types.Buffer("FLOAT", (h * w * 4,), np.ascontiguousarray(texels, dtype=np.float32).ravel())
            self._data = (digest, gpu.types.GPUTexture((w, h), format="RGBA32F", data=buf), known)
        else:
            self._data = (self._data[0], self._data[1], known)
        return self._data[1]

    def _no_blocks_texture(self) -> gpu.types.GPUTexture:
        if self._no_blocks is None:
            self._no_blocks = gpu.types.GPUTexture((1, 1), format="RGBA32F")
        return self._no_blocks

    def _no_frame_buffer(self) -> gpu.types.GPUUniformBuf:
        """A FrameData of zeros, for a probe: it reads no camera, but its shader declares
        the block, and Vulkan needs a buffer bound there (left unbound, Blender 4.3 and
        5.3 crashed in the draw on lavapipe) where OpenGL reads zeros."""
        if self._no_frame is None:
            self._no_frame = gpu.types.GPUUniformBuf(np.zeros(sum(n for _, n in FRAME_LAYOUT), dtype=np.float32))
        return self._no_frame

    def _target_for(self, width: int, height: int) -> _Target:
        """The draw target, at least this big, with framebuffers of the current context."""
        return self._targets.tile_for(width, height)

    @staticmethod
    def _check_frame(program: Program, data: np.ndarray) -> None:
        """A program with a folded FrameData draws only that view and settings."""
        if program.frame is not None:
            mask = fixed_frame_mask()
            if not np.array_equal(program.frame[mask], data[mask]):
                raise ValueError("this program was generated for another camera, trace settings or lighting")

    def _frame_buffer(self, ubo, program: Program, data: np.ndarray):
        """The FrameData buffer holding ``data``: made (and checked against
        the program) for a render's first draw, updated for the others."""
        if ubo is None:
            self._check_frame(program, data)
            return gpu.types.GPUUniformBuf(data)
        ubo.update(data)
        return ubo

    # -- drawing ---------------------------------------------------------
    def draw(self, program: Program, frame_ubo, scene_ubo, block_start=None, origin=None) -> None:
        """Draw the full-screen pass into whatever framebuffer is bound."""
        sh = self.shader(program)
        sh.bind()
        self._bind_blocks(sh, program, frame_ubo, scene_ubo, block_start, origin)
        self._batches[program.key].draw(sh)

    def render(
        self,
        program: Program,
        view: View,
        trace: TraceSettings,
        lighting: Lighting,
        samples: int = 1,
        tile_size: int = 512,
        progress: Optional[Callable[[int, int], None]] = None,
    ) -> RenderResult:
        """Render a full image in tiles and read it back (:meth:`render_tiles`
        run to its end, ``progress(done, total)`` after each tile)."""
        return run_to_end(self.render_tiles(program, view, trace, lighting, samples, tile_size), progress)

    def render_tiles(
        self,
        program: Program,
        view: View,
        trace: TraceSettings,
        lighting: Lighting,
        samples: int = 1,
        tile_size: int = 512,
        private: bool = False,
    ):
        """Render a full image in tiles, yielding (tiles done, tiles) after
        each and returning the RenderResult. A draw traces several samples
        per pixel (samples_per_draw): the pixel centre first, which also
        gives depth, normal and steps, then the jittered ones. Where a tile
        takes several draws, each draw's mean is summed on the GPU by
        :meth:`accumulate`, the viewport's path; each tile is read back once.
        ``private``: draw into targets of its own, freed when it ends or is
        closed, so other draws may run between its tiles (a modal bake's)."""
        ensure_gpu()
        w, h = view.width, view.height
        edge = tile_edge(tile_size)
        tw, th = min(edge, w), min(edge, h)
        targets = _TileTargets() if private else self._targets
        try:
            return (yield from self._render_tiles(program, view, trace, lighting, samples, edge, tw, th, targets))
        finally:
            if private:
                targets.free()

    def _render_tiles(self, program, view, trace, lighting, samples, edge, tw, th, targets: _TileTargets):
        w, h = view.width, view.height
        target = targets.tile_for(tw, th)
        # rows top to bottom: each tile's rows land flipped, with no copy of the whole image afterwards
        out = [np.empty((h, w, 4), dtype=np.float32) for _ in range(4 if program.albedo_out else 3)]
        view = view_for(program, view)
        origin = view.origin
        scene_ubo = gpu.types.GPUUniformBuf(np.ascontiguousarray(program.uniform_values_at(origin), dtype=np.float32))
        frame_ubo = None
        samples = max(1, samples)
        todo = tiles(w, h, edge)
        # one read-back buffer, reused by every tile (Blender allocates a new one per read otherwise)
        readback = gpu.types.Buffer("FLOAT", tw * th * 4)
        block = BLOCK if program.shared_start else 0
        for i, (x, y, cw, ch) in enumerate(todo):
            per_draw = samples_per_draw(cw * ch, samples)
            starts = None
            if block:
                # the block pass: one ray per block, where its rays are clear
                bw, bh = (x + cw - 1) // block - x // block + 1, (y + ch - 1) // block - y // block + 1
                frame_ubo = self._frame_buffer(frame_ubo, program, pack_frame(view, trace, lighting, (x, y), 1, 0,
                                                                              block, True))
                blocks = targets.blocks
                if blocks is None or blocks.width < bw or blocks.height < bh:
                    blocks = targets.blocks_for(max(bw, tw // block + 2), max(bh, th // block + 2))
                with blocks.framebuffer.bind():
                    gpu.state.viewport_set(0, 0, bw, bh)
                    gpu.state.depth_test_set("ALWAYS")
                    gpu.state.depth_mask_set(True)
                    gpu.state.blend_set("NONE")
                    self.draw(program, frame_ubo, scene_ubo, origin=origin)  # reads no block starts itself
                    gpu.state.depth_test_set("NONE")
                    gpu.state.depth_mask_set(False)
                starts = blocks.textures[0]
            for sample in range(0, samples, per_draw):
                count = min(per_draw, samples - sample)
                frame_ubo = self._frame_buffer(frame_ubo, program,
                                               pack_frame(view, trace, lighting, (x, y), count, sample, block))
                with target.framebuffer.bind():
                    gpu.state.viewport_set(0, 0, cw, ch)
                    gpu.state.depth_test_set("ALWAYS")
                    gpu.state.depth_mask_set(True)
                    gpu.state.blend_set("NONE")
                    self.draw(program, frame_ubo, scene_ubo, starts, origin)
                    if sample == 0:
                        for slot in range(1, len(out)):
                            target.framebuffer.read_color(0, 0, cw, ch, 4, slot, "FLOAT", data=readback)
                            out[slot][h - y - ch : h - y, x : x + cw] = _tile(readback, ch, cw)[::-1]
                    gpu.state.depth_test_set("NONE")
                    gpu.state.depth_mask_set(False)
                if count < samples:
                    self.accumulate(target.accum_fb, (cw, ch), target.textures[0], count / samples,
                                    clear=sample == 0)
            # a tile whose samples fit in one draw is its own mean: summing it
            # once into a cleared target would copy it texel for texel
            done = target.framebuffer if per_draw >= samples else target.accum_fb
            with done.bind():
                done.read_color(0, 0, cw, ch, 4, 0, "FLOAT", data=readback)
            out[0][h - y - ch : h - y, x : x + cw] = _tile(readback, ch, cw)[::-1]
            yield i + 1, len(todo)
        color, geom, stats = out[:3]
        return RenderResult(
            color=color,
            depth=geom[..., 0],
            normal=geom[..., 1:4],
            steps=stats[..., 0],
            # shared-start programs keep each pixel's clear start in stats.w
            inner_steps=None if program.shared_start else stats[..., 3],
            variant=program.variant,
            block_steps=stats[..., 1],
            albedo=out[3][..., :3] if program.albedo_out else None,
            ids=np.rint(out[3][..., 3]).astype(np.int32) if program.id_names is not None else None,
        )

    def accumulate(self, framebuffer, size: tuple[int, int], source: gpu.types.GPUTexture, scale: float,
                   clear: bool) -> None:
        """Add ``scale`` times a finished sample's colour into the sum held by
        ``framebuffer`` (cleared first when ``clear``), texel for texel: the
        one accumulation path of the bake and the progressive viewport."""
        with framebuffer.bind():
            gpu.state.viewport_set(0, 0, size[0], size[1])
            if clear:
                framebuffer.clear(color=(0.0, 0.0, 0.0, 0.0))
            gpu.state.depth_test_set("NONE")
            gpu.state.blend_set("ADDITIVE_PREMULT")
            self.draw_utility("accumulate", source_tex=source, scale=scale)
            gpu.state.blend_set("NONE")

    def trace_into(
        self,
        program: Program,
        view: View,
        trace: TraceSettings,
        lighting: Lighting,
        framebuffer,
        samples: int = 1,
        sample_base: int = 0,
        tile_size: int = 512,
        only: Optional[list[tuple[int, int, int, int]]] = None,
        starts: Optional[gpu.types.GPUTexture] = None,
        pixel_starts: int = 0,
    ) -> None:
        """Trace an image into a framebuffer of the view's size, in tiles
        (each its own draw), without reading it back; ``only`` restricts the
        work to some of those tiles (progressive passes spread over redraws).
        For programs with a shared start, ``pixel_starts`` 1 runs the block
        pass of those tiles first (into ``starts``, a texture of
        :meth:`block_target_size`) and keeps each pixel's clear start in the
        stats; 2 starts the samples at the starts kept in ``starts`` (that
        pass's stats texture)."""
        ensure_gpu()
        sh = self.shader(program)
        view = view_for(program, view)
        origin = view.origin
        scene_ubo = gpu.types.GPUUniformBuf(np.ascontiguousarray(program.uniform_values_at(origin), dtype=np.float32))
        if not program.shared_start:
            pixel_starts = 0
        block = BLOCK if pixel_starts == 1 else 0
        data = pack_frame(view, trace, lighting, (0, 0), samples, sample_base, block, False, pixel_starts)
        self._check_frame(program, data)
        frame_ubo = gpu.types.GPUUniformBuf(data)
        todo = only if only is not None else tiles(view.width, view.height, tile_edge(tile_size))
        if block:
            self._block_pass_into(program, view, trace, lighting, starts, todo, scene_ubo)
        with framebuffer.bind():
            gpu.state.depth_test_set("ALWAYS")
            gpu.state.depth_mask_set(True)
            gpu.state.blend_set("NONE")
            for x, y, cw, ch in todo:
                gpu.state.viewport_set(x, y, cw, ch)
                sh.bind()
                self._bind_blocks(sh, program, frame_ubo, scene_ubo, starts if pixel_starts else None, origin)
                self._batches[program.key].draw(sh)
            gpu.state.viewport_set(0, 0, view.width, view.height)
            gpu.state.depth_test_set("NONE")
            gpu.state.depth_mask_set(False)

    @staticmethod
    def block_target_size(width: int, height: int) -> tuple[int, int]:
        """The block-start texture a view of this size needs (one texel per block)."""
        return (width + BLOCK - 1) // BLOCK, (height + BLOCK - 1) // BLOCK

    def _block_pass_into(self, program: Program, view: View, trace: TraceSettings, lighting: Lighting,
                         starts: gpu.types.GPUTexture, rects, scene_ubo) -> None:
        """The block pass of the blocks these pixel rectangles touch, into
        ``starts`` at the blocks' own texels (the whole view's grid)."""
        frame_ubo = gpu.types.GPUUniformBuf(pack_frame(view, trace, lighting, (0, 0), 1, 0, BLOCK, True))
        fb = gpu.types.GPUFrameBuffer(color_slots=(starts,))
        with fb.bind():
            gpu.state.depth_test_set("NONE")
            gpu.state.blend_set("NONE")
            for x, y, cw, ch in rects:
                bx, by = x // BLOCK, y // BLOCK
                gpu.state.viewport_set(bx, by, (x + cw - 1) // BLOCK - bx + 1, (y + ch - 1) // BLOCK - by + 1)
                self.draw(program, frame_ubo, scene_ubo, origin=view.origin)

    def probe(self, program: Program, points: np.ndarray, origin=(0.0, 0.0, 0.0)) -> np.ndarray:
        """Evaluate the program's map() at world points (N, 3); returns (N,).
        With ``origin`` the shader's points are offsets from it (as a view
        around it draws: core/rebase.py), taken in float64."""
        return self._probe(program, points, origin)[:, 0]

    def probe_surface(self, program: Program, points: np.ndarray, origin=(0.0, 0.0, 0.0)) -> np.ndarray:
        """The surface (N, 5) at world points, from a probe program generated
        with ``probe_surface``: albedo (linear RGB), specular and roughness
        (to 1/1023)."""
        out = self._probe(program, points, origin)
        packed = np.rint(out[:, 3].astype(np.float64))
        return np.concatenate([out[:, :3], (np.floor(packed / 1024.0) / 1023.0)[:, None],
                               (np.mod(packed, 1024.0) / 1023.0)[:, None]], axis=1)

    def _probe(self, program: Program, points: np.ndarray, origin) -> np.ndarray:
        ensure_gpu()
        origin = np.asarray(origin, dtype=np.float64).reshape(3)
        pts = (np.asarray(points, dtype=np.float64).reshape(-1, 3) - origin).astype(np.float32)
        n = len(pts)
        w = min(n, 256)
        h = (n + w - 1) // w
        data = np.zeros((h * w, 4), dtype=np.float32)
        data[:n, :3] = pts
        tex = gpu.types.GPUTexture((w, h), format="RGBA32F", data=gpu.types.Buffer("FLOAT", h * w * 4, data.ravel()))
        target = self._target_for(w, h)
        scene_ubo = gpu.types.GPUUniformBuf(np.ascontiguousarray(program.uniform_values_at(origin), dtype=np.float32))
        sh = self.shader(program)
        with target.framebuffer.bind():
            gpu.state.viewport_set(0, 0, w, h)
            sh.bind()
            sh.uniform_sampler("points", tex)
            self._bind_blocks(sh, program, self._no_frame_buffer(), scene_ubo, origin=origin)
            self._batches[program.key].draw(sh)
            buf = target.framebuffer.read_color(0, 0, w, h, 4, 0, "FLOAT")
        return buffer_to_array(buf, h, w, 4).reshape(-1, 4)[:n]

    def free(self) -> None:
        """Release every GPU object (on unregister and at exit)."""
        self._targets.free()
        self._no_blocks = self._no_frame = None
        self._shaders.clear()
        self._batches.clear()
        self._failed.clear()
        self._data = None


_renderer: Optional[Renderer] = None


def get_renderer() -> Renderer:
    """The process-wide renderer (shared by viewport, bake and tests)."""
    global _renderer
    if _renderer is None:
        _renderer = Renderer()
    return _renderer


def free_renderer() -> None:
    global _renderer
    if _renderer is not None:
        _renderer.free()
    _renderer = None
