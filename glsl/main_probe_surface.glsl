// SPDX-License-Identifier: GPL-3.0-or-later
// Diagnostic entry with surfaces: the surface at world points read from a
// texture, one point per pixel (mesh colours and materials:
// addon/blender/meshing.py). Alpha packs specular and roughness, each in
// 1023 steps: the integer 1024 round(1023 s) + round(1023 r) is below 2^24,
// so float32 holds it exactly.
void main()
{
  vec3 p = texelFetch(points, ivec2(gl_FragCoord.xy), 0).xyz;
  Surface s = sceneSurface(p);
  out_color = vec4(s.albedo, 1024.0 * round(1023.0 * clamp(s.specular, 0.0, 1.0))
                             + round(1023.0 * clamp(s.roughness, 0.0, 1.0)));
}
