// SPDX-License-Identifier: GPL-3.0-or-later
// Elongate: the shape cut at its local origin and stretched by h (half
// lengths per axis), f(p - clamp(p, -h, h)) (Quilez, "distance functions",
// elongation). Why it stays a bound: p - clamp(p, -h, h) is the identity
// less the projection onto a box, which moves no two points farther apart
// (the projection onto a convex set is firmly non-expansive), so the
// composition is 1-Lipschitz and never exceeds the distance to its own zero
// set (see op_round.glsl).
vec3 opElongate(vec3 p, vec3 h)
{
  return p - clamp(p, -h, h);
}
