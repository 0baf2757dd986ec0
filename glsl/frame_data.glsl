// SPDX-License-Identifier: GPL-3.0-or-later
// Per-draw values shared by every scene: camera, tracing budget, lamps and World.
// Filled by addon/core/frame.py; every member is a vec4 or mat4 so the
// std140 layout equals a packed float32 array.
struct FrameData {
  mat4 cam_to_world;   // camera frame: columns are right, up, back, position
  mat4 world_to_cam;
  mat4 proj;           // camera-space -> clip space (OpenGL convention)
  mat4 inv_proj;
  vec4 viewport;       // full width, full height, tile x, tile y (pixels)
  vec4 trace;          // max steps, hit threshold (pixels), max distance, samples
  vec4 pixel;          // world size of a pixel at depth d: x + y * d; z: sample base; w: normal stencil radius (pixels)
  // per lamp (frame.MAX_LAMPS; addon/core/frame.py lamp_records):
  vec4 lamp_pos[8];    // xyz: position (an offset from the view's origin), a Sun's unit direction towards it; w: kind
  vec4 lamp_emit[8];   // rgb: irradiance (Sun), intensity (point, spot) or radiance (area); w: radius (point,
                       // spot) or tan(angular radius) (Sun)
  vec4 lamp_u[8];      // area: half-size vector u, w: spread's k (0: no spread); spot: inverse row 0, w: cos(size / 2)
  vec4 lamp_v[8];      // area: half-size vector v, w: tan(spread / 2); spot: inverse row 1, w: 1 / ((1 - cos) blend)
  vec4 lamp_n[8];      // area: unit emission direction; spot: inverse row 2; w: flags (frame.LAMP_*)
  vec4 world;          // rgb: the World's uniform radiance; w: 1 with a World, 0: the fixed sky below
  vec4 sky_zenith;     // rgb
  vec4 sky_horizon;    // rgb
  vec4 ground;         // rgb
  vec4 options;        // x: transparent background (1) or sky (0); y: block edge (pixels, 0: none); z: block pass (1);
                       // w: per-pixel starts (1 keep, 2 read; see main_trace.glsl)
  vec4 light;          // x: number of lamps; y: AO distance; z: AO rays per sample
};
