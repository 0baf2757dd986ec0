// SPDX-License-Identifier: GPL-3.0-or-later
// Axis-aligned box with half extents b whose edges are rounded by radius r;
// the rounded box keeps the outer half extents b.
// Exact signed distance: the distance to the inner box (b - r) minus r. For a
// point outside the inner box it is the length of the positive part of
// q = |p| - (b - r); inside, the largest component of q (Hart 1994, sec. 3).
float sdBox(vec3 p, vec3 b, float r)
{
  r = clamp(r, 0.0, min(b.x, min(b.y, b.z)));
  vec3 q = abs(p) - (b - vec3(r));
  return length(max(q, 0.0)) + min(max(q.x, max(q.y, q.z)), 0.0) - r;
}
