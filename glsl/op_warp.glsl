// SPDX-License-Identifier: GPL-3.0-or-later
// Twist and Bend: the shapes' space turned about the warp's Z axis by an
// angle k z (twist) or k x (bend), k the rate in radians per unit; the
// warp's axis is the modifier's local X, Y or Z, moved to Z by a cyclic
// permutation (a rotation).
// Why the result stays a bound: both maps turn p.xy by an angle that grows
// at rate k along one coordinate, so their Jacobian is a rotation times
// I + w e^T, w of length k r (r = |p.xy|, which both keep). For the twist w
// is orthogonal to e (= Z) and the norm is L(k r) = (k r + sqrt((k r)^2 + 4)) / 2;
// for the bend it is not, and the norm is at most L(k r) = 1 + k r. The
// shapes lie within r <= E (E
// from their bounding sphere), a convex cylinder C. On C, f o warp / L(k E)
// is 1-Lipschitz (the generated code holds L(k E) as a value). The generated map evaluates it at P(p), p's radial
// projection onto C (non-expansive, and no farther from any point of C),
// and takes the max with r - E, the distance to C: a max of 1-Lipschitz
// functions, each no larger than the distance to the warped shapes' zero
// set (which lies in C). So the result is 1-Lipschitz and a bound, with
// the extent E setting how much it is divided by.

// p with the warp's axis (0 X, 1 Y, 2 Z) moved to Z, and back.
vec3 opWarpAxisToZ(vec3 p, int axis)
{
  return axis == 0 ? p.yzx : (axis == 1 ? p.zxy : p);
}

vec3 opWarpAxisFromZ(vec3 p, int axis)
{
  return axis == 0 ? p.zxy : (axis == 1 ? p.yzx : p);
}

// p (axis at Z) projected radially onto the cylinder r <= extent.
vec3 opWarpClamp(vec3 p, float extent)
{
  float r = length(p.xy);
  return r > extent ? vec3(p.xy * (extent / r), p.z) : p;
}

// The warped point: p.xy turned by -rate * (p.z for a twist, p.x for a bend).
vec3 opWarpPoint(vec3 p, float rate, bool bend)
{
  float a = -rate * (bend ? p.x : p.z);
  float c = cos(a);
  float s = sin(a);
  return vec3(c * p.x - s * p.y, s * p.x + c * p.y, p.z);
}
