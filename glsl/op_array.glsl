// SPDX-License-Identifier: GPL-3.0-or-later
// Arrays: copies of a shape placed along an offset (linear) or around the
// local Z axis (radial). The generated map (addon/core/codegen.py) evaluates
// the copies within K cells of the point's nearest cell, and bounds every
// other copy by its bounding sphere: the nearest unchecked copies on each
// side (cell i0 - K - 1 and i0 + K + 1) are nearer than any farther one
// (the distance to the copies' centres grows with the cell distance: along
// a line it is convex in the cell, around a circle monotone in the angle up
// to half a turn), so min(checked fields, |p - c_j| - R over those two) is
// no larger than the distance to the union of all copies. K is chosen from
// the shape's bounding radius R so that those spheres never hold the point
// (the union's sign is the checked copies'): the neighbour cells are
// checked wherever an operand crosses its cell.

// The cell (0 .. count - 1) whose copy's centre c + i offset is nearest p.
int opArrayCell(vec3 p, vec3 c, vec3 offset, int count)
{
  float t = dot(p - c, offset) / max(dot(offset, offset), 1e-30);  // copies that coincide: cell 0
  return int(clamp(floor(t + 0.5), 0.0, float(count - 1)));
}

// The radial cell (any integer; the copy is i mod count) whose copy's
// centre, at angle phase + i * step about local Z, is nearest p in angle.
int opRadialCell(vec3 p, float step, float phase)
{
  return int(floor((atan(p.y, p.x) - phase) / step + 0.5));
}

// p rotated by -angle about local Z: the point in the frame of the copy
// placed at that angle.
vec3 opRadialPoint(vec3 p, float angle)
{
  float c = cos(angle);
  float s = sin(angle);
  return vec3(c * p.x + s * p.y, -s * p.x + c * p.y, p.z);
}
