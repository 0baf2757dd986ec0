// SPDX-License-Identifier: GPL-3.0-or-later
// Surface normal from a sample stencil (Balint & Valasek 2018, section 5):
// the normalised weighted sum of map() at p + e * at_i. SDF_NORMAL_STENCIL is
// a generated constant holding the chosen stencil's terms (addon/core/
// normals.py, scene.sdf.normal_method), so only that stencil is compiled in:
// its taps as a constant array and a loop over them, which inlines map()
// once however many samples the stencil takes.
// e is the stencil radius in world units.
vec3 sdfNormal(vec3 p, float e)
{
  vec3 g = vec3(0.0);
  SDF_NORMAL_STENCIL
  float len = length(g);
  return len > 0.0 ? g / len : vec3(0.0, 0.0, 1.0);
}
