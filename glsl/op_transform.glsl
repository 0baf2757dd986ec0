// SPDX-License-Identifier: GPL-3.0-or-later
// Moves a world-space point into an object's local frame. r0..r2 are the first
// three rows of the inverse world matrix. The local distance is multiplied by
// the smallest singular value of the world matrix afterwards (done by the
// generated map), which keeps non-uniformly scaled or sheared objects a
// conservative bound: |M^-1 (a - b)| <= |a - b| / sigma_min(M).
vec3 opTransform(vec3 p, vec4 r0, vec4 r1, vec4 r2)
{
  vec4 h = vec4(p, 1.0);
  return vec3(dot(r0, h), dot(r1, h), dot(r2, h));
}
