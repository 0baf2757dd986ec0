// SPDX-License-Identifier: GPL-3.0-or-later
// Sphere of radius r at the origin.
// Exact signed distance (Hart 1994, "Sphere tracing", sec. 3): |p| - r.
float sdSphere(vec3 p, float r)
{
  return length(p) - r;
}
