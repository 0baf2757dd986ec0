// SPDX-License-Identifier: GPL-3.0-or-later
// Per-draw values shared by every scene: camera, tracing budget, lighting.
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
  vec4 sun_dir[8];     // per Sun lamp (frame.MAX_SUNS): xyz unit direction towards it, w tan(angular radius)
  vec4 sun_color[8];   // rgb: its irradiance (colour times strength)
  vec4 sky_zenith;     // rgb
  vec4 sky_horizon;    // rgb
  vec4 ground;         // rgb
  vec4 options;        // x: transparent background (1) or sky (0); y: block edge (pixels, 0: none); z: block pass (1);
                       // w: per-pixel starts (1 keep, 2 read; see main_trace.glsl)
  vec4 light;          // x: number of Sun lamps in sun_dir / sun_color; y: AO distance; z: AO rays per sample
};
