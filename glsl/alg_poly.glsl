// SPDX-License-Identifier: GPL-3.0-or-later
// Univariate polynomial arithmetic for algebraic surfaces along a ray:
// g(s) = sum c[n] s^n, n < ALG_N (ALG_N = highest degree in the scene + 1,
// a generated constant). The fixed-size array kernels (polyMul, polyEval...)
// are generated unrolled for ALG_N by addon/core/alg_kernels.py; products are
// truncated at ALG_N, which loses nothing because no subexpression's degree
// exceeds ALG_N - 1.

// Product of (value, gradient) pairs: forward-mode differentiation.
vec4 dualMul(vec4 a, vec4 b)
{
  return vec4(a.x * b.x, a.x * b.yzw + b.x * a.yzw);
}

// Ray q + t v against the sphere |q| <= R (t in the units of v), in the
// cancellation-free form: the closest approach h = q + t_c v is computed
// first, so a camera hundreds of radii away keeps the entry point accurate
// (b^2 - ac would lose it in float32). Returns (t_entry, t_exit), or
// t_exit < t_entry when the ray misses.
vec2 ballHits(vec3 q, vec3 v, float R)
{
  float a = dot(v, v);
  float tc = -dot(q, v) / a;
  vec3 h = q + tc * v;
  float k = R * R - dot(h, h);
  if (k < 0.0) {
    return vec2(1.0, -1.0);
  }
  float half_chord = sqrt(k / a);
  return vec2(tc - half_chord, tc + half_chord);
}

// Exit distance from the sphere for a point inside it (or -1 if none).
float ballExit(vec3 q, vec3 v, float R)
{
  vec2 t = ballHits(q, v, R);
  return t.y >= t.x ? t.y : -1.0;
}

// Along-ray distance from outside to the sphere (exact), or "never" (1e10)
// when the ray misses it or moves away: along this ray the surface, which
// lies inside the sphere, cannot be met. Both are safe steps along the ray.
float ballApproach(vec3 q, vec3 v, float R)
{
  vec2 t = ballHits(q, v, R);
  return (t.y < t.x || t.y < 0.0) ? 1e10 : max(t.x, 0.0);
}

// Within this relative margin a point counts as inside the bound sphere, so
// a step that lands on the sphere does not stall just outside it.
bool ballInside(vec3 q, float R)
{
  return dot(q, q) <= R * R * (1.0 + 1e-4);
}
