// SPDX-License-Identifier: GPL-3.0-or-later
// Primary rays from a projection matrix, so perspective, orthographic, lens
// shift and viewport matrices all go through one path: the pixel is
// unprojected onto the near and far planes in camera space.
void cameraRay(vec2 pixel, out vec3 ro, out vec3 rd)
{
  vec2 ndc = 2.0 * pixel / frame.viewport.xy - 1.0;
  vec4 a = frame.inv_proj * vec4(ndc, -1.0, 1.0);
  vec4 b = frame.inv_proj * vec4(ndc, 1.0, 1.0);
  vec3 near_p = a.xyz / a.w;
  vec3 far_p = b.xyz / b.w;
  ro = (frame.cam_to_world * vec4(near_p, 1.0)).xyz;
  rd = normalize(mat3(frame.cam_to_world) * (far_p - near_p));
}

// Planar camera depth of a world point (distance from the camera plane).
float cameraDepth(vec3 p)
{
  return -(frame.world_to_cam * vec4(p, 1.0)).z;
}

// Window depth in [0, 1] for depth compositing with rasterised geometry.
float windowDepth(vec3 p)
{
  vec4 clip = frame.proj * (frame.world_to_cam * vec4(p, 1.0));
  return clamp(0.5 * clip.z / clip.w + 0.5, 0.0, 1.0);
}

// World size of a pixel at a planar depth (perspective: grows with depth).
float pixelFootprint(float depth)
{
  return frame.pixel.x + frame.pixel.y * max(depth, 0.0);
}
