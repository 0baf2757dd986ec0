// SPDX-License-Identifier: GPL-3.0-or-later
// Diagnostic entry with surfaces: map() and the surface's albedo at world
// points read from a texture, one point per pixel (mesh colours:
// addon/blender/meshing.py).
void main()
{
  vec3 p = texelFetch(points, ivec2(gl_FragCoord.xy), 0).xyz;
  out_color = vec4(map(p), sceneSurface(p).albedo);
}
