// SPDX-License-Identifier: GPL-3.0-or-later
// Capsule along local Z, radius r, total length h tip to tip, centred.
// Exact signed distance: the distance to the axis segment between the cap
// centres (half length max(h/2 - r, 0)) minus r (Hart 1994, sec. 3).
float sdCapsule(vec3 p, float r, float h)
{
  float a = max(0.5 * h - r, 0.0);
  vec3 q = vec3(p.xy, p.z - clamp(p.z, -a, a));
  return length(q) - r;
}
