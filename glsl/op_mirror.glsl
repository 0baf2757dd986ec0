// SPDX-License-Identifier: GPL-3.0-or-later
// Mirror: the shape's part on the positive side of each chosen local axis
// (axes: 1 where chosen), reflected onto the negative side, f(|x|, y, z).
// Why it stays a bound: p -> abs(p) per axis moves no two points farther
// apart (| |a| - |b| | <= |a - b|), so f composed with it is 1-Lipschitz
// when f is, and a 1-Lipschitz field never exceeds the distance to its own
// zero set (see op_round.glsl).
vec3 opMirror(vec3 p, vec3 axes)
{
  return mix(p, abs(p), axes);
}
