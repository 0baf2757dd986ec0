// SPDX-License-Identifier: GPL-3.0-or-later
// Surface normal from the tetrahedron stencil of Balint & Valasek 2018,
// section 5: four samples at alternate cube vertices, as cheap as a one-sided
// difference and more accurate. e is the stencil half size in world units.
vec3 normalTetrahedron(vec3 p, float e)
{
  const vec2 k = vec2(1.0, -1.0);
  vec3 g = k.xyy * map(p + e * k.xyy) + k.yyx * map(p + e * k.yyx) +
           k.yxy * map(p + e * k.yxy) + k.xxx * map(p + e * k.xxx);
  float len = length(g);
  return len > 0.0 ? g / len : vec3(0.0, 0.0, 1.0);
}
