// SPDX-License-Identifier: GPL-3.0-or-later
// Capped cylinder along local Z, radius r, full height h, centred at the origin.
// Exact signed distance: in the (radial, axial) half plane the solid is the
// rectangle [0, r] x [-h/2, h/2]; the distance to a rectangle is the 2D box
// distance (outside: length of the positive part, inside: the largest part).
float sdCylinder(vec3 p, float r, float h)
{
  vec2 q = vec2(length(p.xy), abs(p.z)) - vec2(r, 0.5 * h);
  return length(max(q, 0.0)) + min(max(q.x, q.y), 0.0);
}
