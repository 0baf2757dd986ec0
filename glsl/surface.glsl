// SPDX-License-Identifier: GPL-3.0-or-later
// What a surface point looks like: the generated sceneSurface(p) returns it
// (obj.sdf.color, specular and roughness, blended through the operations:
// glsl/color_blend.glsl), glsl/bsdf_principled.glsl shades it.
struct Surface {
  vec3 albedo;
  float specular;   // Principled's IOR Level, 0 to 1 (0.5: F0 0.04)
  float roughness;  // 0 to 1
};
