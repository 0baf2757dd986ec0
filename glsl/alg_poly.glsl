// SPDX-License-Identifier: GPL-3.0-or-later
// Univariate polynomial arithmetic for algebraic surfaces along a ray:
// g(s) = sum c[n] s^n, n < ALG_N (ALG_N = highest degree in the scene + 1,
// a generated constant). Products are truncated at ALG_N, which loses
// nothing because the total degree never exceeds ALG_N - 1.

void polyConstant(out float a[ALG_N], float k)
{
  for (int n = 0; n < ALG_N; n++) {
    a[n] = 0.0;
  }
  a[0] = k;
}

// One coordinate along the ray: p + s v.
void polyLinear(out float a[ALG_N], float p, float v)
{
  polyConstant(a, p);
  a[1] = v;
}

void polyScale(in float a[ALG_N], float k, out float r[ALG_N])
{
  for (int n = 0; n < ALG_N; n++) {
    r[n] = k * a[n];
  }
}

// r = a + k b
void polyCombine(in float a[ALG_N], in float b[ALG_N], float k, out float r[ALG_N])
{
  for (int n = 0; n < ALG_N; n++) {
    r[n] = a[n] + k * b[n];
  }
}

// Product of (value, gradient) pairs: forward-mode differentiation.
vec4 dualMul(vec4 a, vec4 b)
{
  return vec4(a.x * b.x, a.x * b.yzw + b.x * a.yzw);
}

// (a * (p + s v)): multiplies by one linear factor of the ray.
void polyMulLinear(inout float a[ALG_N], float p, float v)
{
  for (int n = ALG_N - 1; n > 0; n--) {
    a[n] = p * a[n] + v * a[n - 1];
  }
  a[0] = p * a[0];
}

void polyMul(in float a[ALG_N], in float b[ALG_N], out float r[ALG_N])
{
  for (int n = 0; n < ALG_N; n++) {
    float acc = 0.0;
    for (int m = 0; m <= n; m++) {
      acc += a[m] * b[n - m];
    }
    r[n] = acc;
  }
}

void polyAxpy(inout float acc[ALG_N], float k, in float b[ALG_N])
{
  for (int n = 0; n < ALG_N; n++) {
    acc[n] += k * b[n];
  }
}

float polyEval(in float c[ALG_N], float s)
{
  float r = c[ALG_N - 1];
  for (int n = ALG_N - 2; n >= 0; n--) {
    r = r * s + c[n];
  }
  return r;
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
