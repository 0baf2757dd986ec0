// SPDX-License-Identifier: GPL-3.0-or-later
// Torus around the local Z axis: ring radius R in the XY plane, tube radius r.
// Exact signed distance: the distance to the ring circle minus the tube radius
// (Hart 1994, sec. 3).
float sdTorus(vec3 p, float R, float r)
{
  vec2 q = vec2(length(p.xy) - R, p.z);
  return length(q) - r;
}
