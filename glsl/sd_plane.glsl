// SPDX-License-Identifier: GPL-3.0-or-later
// Half space below the local XY plane (local +Z is the outward normal).
// Exact signed distance: the height above the plane.
float sdPlane(vec3 p)
{
  return p.z;
}
