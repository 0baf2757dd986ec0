# SPDX-License-Identifier: GPL-3.0-or-later
"""Per-draw values (camera, budget, lamps and World) packed as the
``FrameData`` uniform buffer declared in ``glsl/frame_data.glsl``."""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

# Lamps one scene is lit by; FrameData holds this many (glsl/frame_data.glsl).
MAX_LAMPS = 8
MAX_SUNS = MAX_LAMPS  # (the name the Sun-only lighting had)
# A lamp's kind as the shader reads it (frame.lamp_pos[i].w), and its flags
# (frame.lamp_n[i].w): casts shadows, a sphere (Soft Falloff off; a disk
# facing the shaded point otherwise), lights no diffuse / no glossy.
LAMP_KINDS = ("SUN", "POINT", "SPOT", "RECT", "ELLIPSE")
LAMP_SHADOW, LAMP_SPHERE, LAMP_NO_DIFFUSE, LAMP_NO_GLOSSY = 1, 2, 4, 8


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
class Lamp:
    """One lamp in Cycles' units (the conversions from Blender's properties
    are read_scene.lamp's, measured against Cycles).

    ``emission`` is, by kind: SUN the irradiance (W/m^2, colour times
    strength); POINT and SPOT the intensity (W/sr: power / 4 pi); RECT and
    ELLIPSE the radiance of the emitting face (W/m^2/sr: power / (pi area)).
    ``direction``: SUN the unit direction towards it; SPOT, RECT and ELLIPSE
    the direction they emit in (the lamp's -Z). ``radius``: POINT and SPOT
    the emitter's radius (m), SUN its angular diameter (rad). ``axes``: RECT
    and ELLIPSE the world half-size vectors of the emitter; SPOT the rows of
    the inverse of the lamp's 3x3 (a scaled spot's cone is elliptic).
    ``spread``: RECT and ELLIPSE, the angle (rad) they emit into (pi: all
    of the half space)."""

    kind: str
    emission: tuple[float, float, float]
    position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    direction: tuple[float, float, float] = (0.0, 0.0, 1.0)
    radius: float = 0.0
    axes: tuple = ()
    spot_size: float = math.pi
    spot_blend: float = 0.0
    spread: float = math.pi
    shadow: bool = True
    sphere: bool = False
    diffuse: bool = True
    glossy: bool = True

    def __post_init__(self) -> None:
        if self.kind not in LAMP_KINDS:
            raise ValueError(f"unknown lamp kind {self.kind!r}")


def Sun(direction, color, angle: float = 0.0) -> Lamp:
    """A distant light: the direction towards it, its irradiance (colour
    times a Sun lamp's strength, W/m^2) and its angular diameter in radians
    (Blender's Sun Angle): 0 casts hard shadows, more a wider penumbra."""
    return Lamp("SUN", tuple(color), direction=tuple(direction), radius=float(angle))


# The key light of a scene with no lamp and no World.
DEFAULT_SUN = Sun((0.45, -0.35, 0.82), (2.8, 2.7, 2.5), angle=2.0 * math.atan(1.0 / 12.0))


@dataclass
class Lighting:
    """The lamps (at most MAX_LAMPS) and the environment: the World's
    uniform radiance, or without a World the fixed sky/ground hemisphere."""

    lamps: tuple[Lamp, ...] = (DEFAULT_SUN,)
    world: tuple[float, float, float] | None = None  # the World's Background colour times strength
    sky_zenith: tuple[float, float, float] = (0.32, 0.45, 0.7)
    sky_horizon: tuple[float, float, float] = (0.75, 0.8, 0.86)
    ground: tuple[float, float, float] = (0.28, 0.26, 0.24)
    transparent: bool = False
    ignored: tuple[str, ...] = ()  # lamps past MAX_LAMPS, by name: reported, not drawn
    problems: tuple = ()  # what the lamps and World ask for that is not drawn (core.ir Problem), reported once

    @property
    def suns(self) -> tuple[Lamp, ...]:
        return tuple(lamp for lamp in self.lamps if lamp.kind == "SUN")

    def kinds(self) -> frozenset:
        """The lamp kinds present, and SPHERE where a point or spot lamp is a
        sphere: the generated shader holds only their code."""
        lamps = self.lamps[:MAX_LAMPS]
        spheres = any(lamp.sphere and lamp.radius > 0.0 for lamp in lamps if lamp.kind in ("POINT", "SPOT"))
        return frozenset(lamp.kind for lamp in lamps) | (frozenset(("SPHERE",)) if spheres else frozenset())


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
                ("viewport", 4), ("trace", 4), ("pixel", 4),
                ("lamp_pos", 4 * MAX_LAMPS), ("lamp_emit", 4 * MAX_LAMPS), ("lamp_u", 4 * MAX_LAMPS),
                ("lamp_v", 4 * MAX_LAMPS), ("lamp_n", 4 * MAX_LAMPS),
                ("world", 4), ("sky_zenith", 4), ("sky_horizon", 4), ("ground", 4), ("options", 4), ("light", 4))
# Members that are arrays of vec4 (folded only where indexed by a literal).
FRAME_ARRAYS = {name: MAX_LAMPS for name in ("lamp_pos", "lamp_emit", "lamp_u", "lamp_v", "lamp_n")}
PER_DRAW = {"viewport": "zw", "trace": "w", "pixel": "z", "options": "yzw"}


def _unit(v) -> np.ndarray:
    v = np.asarray(v, dtype=np.float64).reshape(3)
    n = float(np.linalg.norm(v))
    return v / n if n > 0.0 else np.array([0.0, 0.0, 1.0])


def lamp_records(lamp: Lamp, origin: np.ndarray) -> tuple[np.ndarray, ...]:
    """A lamp's five FrameData vec4s (glsl/frame_data.glsl), positions as
    offsets from ``origin``."""
    pos, emit, u, v, n = (np.zeros(4) for _ in range(5))
    kind = LAMP_KINDS.index(lamp.kind)
    flags = ((LAMP_SHADOW if lamp.shadow else 0) | (LAMP_SPHERE if lamp.sphere else 0)
             | (0 if lamp.diffuse else LAMP_NO_DIFFUSE) | (0 if lamp.glossy else LAMP_NO_GLOSSY))
    emit[:3] = lamp.emission
    n[3] = flags
    pos[3] = kind
    if lamp.kind == "SUN":
        pos[:3] = _unit(lamp.direction)
        # the cone of directions its Angle spans, as 1 - cos(angle / 2), to
        # keep float32's precision at the default half a degree
        emit[3] = 2.0 * math.sin(0.25 * min(max(lamp.radius, 0.0), math.pi)) ** 2
        return pos, emit, u, v, n
    pos[:3] = np.asarray(lamp.position, dtype=np.float64) - origin
    if lamp.kind in ("POINT", "SPOT"):
        emit[3] = max(lamp.radius, 0.0)
    if lamp.kind == "SPOT":
        rows = np.asarray(lamp.axes, dtype=np.float64).reshape(3, 3) if len(lamp.axes) else np.eye(3)
        u[:3], v[:3], n[:3] = rows
        half = 0.5 * min(max(lamp.spot_size, 0.0), math.pi)
        u[3] = math.cos(half)
        blend = max(lamp.spot_blend, 0.0)
        v[3] = 1.0 / ((1.0 - math.cos(half)) * blend) if blend > 0.0 and half > 0.0 else 0.0
    if lamp.kind in ("RECT", "ELLIPSE"):
        a, b = (np.asarray(x, dtype=np.float64) for x in lamp.axes)
        u[:3], v[:3] = a, b
        n[:3] = _unit(lamp.direction)
        s = 0.5 * min(max(lamp.spread, 1e-4), math.pi)
        if s < 0.5 * math.pi - 1e-6:
            # emission k (tan s - tan a) at angle a from the normal, normalised
            # to the Lambertian face's power: pi k (tan s sin^2 s - s + sin s cos s) = pi
            u[3] = 1.0 / (math.tan(s) * math.sin(s) ** 2 - s + math.sin(s) * math.cos(s))
            v[3] = math.tan(s)
    return pos, emit, u, v, n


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
    origin = view.origin
    c2w = np.asarray(view.cam_to_world, dtype=np.float64).copy()
    c2w[:3, 3] -= origin
    proj = np.asarray(view.projection, dtype=np.float64)
    lamps = lighting.lamps[:MAX_LAMPS]
    records = np.zeros((5, MAX_LAMPS, 4))
    for i, lamp in enumerate(lamps):
        for k, rec in enumerate(lamp_records(lamp, origin)):
            records[k, i] = rec
    a, b = view.pixel_footprint()
    mats = [c2w, np.linalg.inv(c2w), proj, np.linalg.inv(proj)]
    world = (*lighting.world, 1.0) if lighting.world is not None else (0.0, 0.0, 0.0, 0.0)
    vecs = [
        (view.width, view.height, tile_origin[0], tile_origin[1]),
        (trace.max_steps, trace.hit_threshold, trace.max_distance, samples),
        (a, b, sample_base, trace.normal_epsilon),
        *records.reshape(-1, 4),
        world,
        (*lighting.sky_zenith, 0.0),
        (*lighting.sky_horizon, 0.0),
        (*lighting.ground, 0.0),
        (1.0 if lighting.transparent else 0.0, float(block), 1.0 if block_pass else 0.0, float(pixel_starts)),
        (float(len(lamps)), trace.ao_distance, float(trace.ao_samples), 0.0),
    ]
    # GLSL matrices are column-major: upload the transpose's rows.
    parts = [m.T.reshape(-1) for m in mats] + [np.asarray(v, dtype=np.float64) for v in vecs]
    return np.concatenate(parts).astype(np.float32)


def pick_projection(projection, width: int, height: int, x: float, y: float) -> np.ndarray:
    """The projection that draws the pixel at ``(x, y)`` of a ``width`` x
    ``height`` view (pixels from the bottom left) as a whole 1 x 1 view: its
    centre's ray is that pixel centre's, and a pixel's footprint is unchanged.
    (The clip-space scale and shift of a pick matrix, applied after the
    projection so that it holds for perspective and orthographic views.)"""
    cx = 2.0 * (x + 0.5) / width - 1.0
    cy = 2.0 * (y + 0.5) / height - 1.0
    pick = np.array([[width, 0.0, 0.0, -width * cx],
                     [0.0, height, 0.0, -height * cy],
                     [0.0, 0.0, 1.0, 0.0],
                     [0.0, 0.0, 0.0, 1.0]])
    return pick @ np.asarray(projection, dtype=np.float64)
