# SPDX-License-Identifier: GPL-3.0-or-later
"""Per-draw values (camera, budget, lighting) packed as the ``FrameData``
uniform buffer declared in ``glsl/frame_data.glsl``."""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

# Sun lamps one scene is lit by; FrameData holds this many (glsl/frame_data.glsl).
MAX_SUNS = 8


@dataclass
class TraceSettings:
    """Scene-wide tracing settings (mirrors ``scene.sdf``)."""

    max_steps: int = 256
    hit_threshold: float = 0.25  # in pixels of footprint at the hit depth
    max_distance: float = 1000.0
    normal_epsilon: float = 0.02  # normal stencil radius, in pixels of footprint at the hit (core/normals.py)
    ao_distance: float = 1.0  # how far ambient-occlusion rays look (world units)
    ao_samples: int = 4  # ambient-occlusion rays per shaded sample


@dataclass(frozen=True)
class Sun:
    """A distant light: the direction towards it, its irradiance (colour
    times a Sun lamp's strength, W/m^2) and its angular diameter in radians
    (Blender's Sun Angle): 0 casts hard shadows, more a wider penumbra."""

    direction: tuple[float, float, float]
    color: tuple[float, float, float]
    angle: float = 0.0


# The key light of a scene with no visible Sun lamp.
DEFAULT_SUN = Sun((0.45, -0.35, 0.82), (2.8, 2.7, 2.5), angle=2.0 * math.atan(1.0 / 12.0))


@dataclass
class Lighting:
    """The default look: Sun lamps (at most MAX_SUNS) and a sky/ground hemisphere."""

    suns: tuple[Sun, ...] = (DEFAULT_SUN,)
    sky_zenith: tuple[float, float, float] = (0.32, 0.45, 0.7)
    sky_horizon: tuple[float, float, float] = (0.75, 0.8, 0.86)
    ground: tuple[float, float, float] = (0.28, 0.26, 0.24)
    transparent: bool = False
    ignored: tuple[str, ...] = ()  # Sun lamps past MAX_SUNS, by name: reported, not drawn


@dataclass
class View:
    """A camera or viewport: world matrix of the camera, projection matrix
    (OpenGL clip convention) and the full image size in pixels."""

    cam_to_world: np.ndarray
    projection: np.ndarray
    width: int
    height: int
    focus: np.ndarray | None = None  # the origin the view is re-based on (core/rebase.focus_point)

    def is_perspective(self) -> bool:
        return abs(float(self.projection[3, 3])) < 0.5

    @property
    def origin(self) -> np.ndarray:
        """The world point the shader's coordinates are offsets from
        (view-relative rendering, core/rebase.py): the focus when one is
        set, else the camera's position."""
        if self.focus is not None:
            return np.asarray(self.focus, dtype=np.float64).reshape(3).copy()
        return np.asarray(self.cam_to_world, dtype=np.float64)[:3, 3].copy()

    def pixel_footprint(self) -> tuple[float, float]:
        """World size of one pixel as ``a + b * depth`` (the smaller axis)."""
        p = np.asarray(self.projection, dtype=np.float64)
        size = min(2.0 / (abs(p[0, 0]) * self.width), 2.0 / (abs(p[1, 1]) * self.height))
        return (0.0, size) if self.is_perspective() else (size, 0.0)


# FrameData's members in buffer order (name, floats), and the components a
# bake's draws change (tile origin, samples of the draw, sample base): all
# others are fixed for a whole bake and may be folded into its program.
FRAME_LAYOUT = (("cam_to_world", 16), ("world_to_cam", 16), ("proj", 16), ("inv_proj", 16),
                ("viewport", 4), ("trace", 4), ("pixel", 4), ("sun_dir", 4 * MAX_SUNS), ("sun_color", 4 * MAX_SUNS),
                ("sky_zenith", 4), ("sky_horizon", 4), ("ground", 4), ("options", 4), ("light", 4))
# Members that are arrays of vec4 (folded only where indexed by a literal).
FRAME_ARRAYS = {"sun_dir": MAX_SUNS, "sun_color": MAX_SUNS}
PER_DRAW = {"viewport": "zw", "trace": "w", "pixel": "z", "options": "yzw"}


def fixed_frame_mask() -> np.ndarray:
    """True for the FrameData floats no draw of a bake changes."""
    mask = []
    for name, size in FRAME_LAYOUT:
        varying = PER_DRAW.get(name, "")
        mask += [size != 4 or "xyzw"[i] not in varying for i in range(size)]
    return np.array(mask, dtype=bool)


def pack_frame(
    view: View,
    trace: TraceSettings,
    lighting: Lighting,
    tile_origin: tuple[int, int] = (0, 0),
    samples: int = 1,
    sample_base: int = 0,
    block: int = 0,
    block_pass: bool = False,
    pixel_starts: int = 0,
) -> np.ndarray:
    """The FrameData buffer as float32 (std140 of vec4/mat4 members only).
    ``block``: the edge in pixels of the blocks whose start depths the draw
    reads (0: rays start at the camera); ``block_pass``: the draw traces
    those blocks instead of pixels; ``pixel_starts``: 1 keeps each pixel's
    clear start in its stats, 2 starts the samples at the kept ones instead
    of tracing the pixel centre (viewport passes, glsl/main_trace.glsl)."""
    # view-relative: the shader's points are offsets from view.origin (core/rebase.py)
    c2w = np.asarray(view.cam_to_world, dtype=np.float64).copy()
    c2w[:3, 3] -= view.origin
    proj = np.asarray(view.projection, dtype=np.float64)
    suns = lighting.suns[:MAX_SUNS]
    dirs, colors = np.zeros((MAX_SUNS, 4)), np.zeros((MAX_SUNS, 4))
    for i, sun in enumerate(suns):
        d = np.asarray(sun.direction, dtype=np.float64)
        # w: the tangent of the lamp's angular radius, the penumbra's slope
        dirs[i] = (*(d / max(np.linalg.norm(d), 1e-12)), math.tan(0.5 * min(max(sun.angle, 0.0), 3.0)))
        colors[i, :3] = sun.color
    a, b = view.pixel_footprint()
    mats = [c2w, np.linalg.inv(c2w), proj, np.linalg.inv(proj)]
    vecs = [
        (view.width, view.height, tile_origin[0], tile_origin[1]),
        (trace.max_steps, trace.hit_threshold, trace.max_distance, samples),
        (a, b, sample_base, trace.normal_epsilon),
        *dirs,
        *colors,
        (*lighting.sky_zenith, 0.0),
        (*lighting.sky_horizon, 0.0),
        (*lighting.ground, 0.0),
        (1.0 if lighting.transparent else 0.0, float(block), 1.0 if block_pass else 0.0, float(pixel_starts)),
        (float(len(suns)), trace.ao_distance, float(trace.ao_samples), 0.0),
    ]
    # GLSL matrices are column-major: upload the transpose's rows.
    parts = [m.T.reshape(-1) for m in mats] + [np.asarray(v, dtype=np.float64) for v in vecs]
    return np.concatenate(parts).astype(np.float32)
