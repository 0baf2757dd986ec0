// SPDX-License-Identifier: GPL-3.0-or-later
// Albedo through the set operations, with the weights the distances use: a
// hard operation takes the colour of the operand its value comes from (the
// nearer for a union, the farther for an intersection, the cut's own
// surface for a difference); a soft one mixes the two by the partial
// derivatives of its blend (glsl/op_smooth.glsl: d/db of the quadratic soft
// minimum is h/2 where a < b, 1 - h/2 beyond), and a meta-surface by its
// kernel weights exp(-d_i / r) / sum (glsl/op_meta.glsl).
vec3 colorUnion(float a, float b, vec3 ca, vec3 cb)
{
  return a <= b ? ca : cb;
}

vec3 colorIntersection(float a, float b, vec3 ca, vec3 cb)
{
  return a >= b ? ca : cb;
}

vec3 colorDifference(float a, float b, vec3 ca, vec3 cb)
{
  return a >= -b ? ca : cb;
}

// the weight of b in the soft minimum of a and b with blend radius k
float softMinWeight(float a, float b, float k)
{
  float h = max(k - abs(a - b), 0.0) / k;
  return a < b ? 0.5 * h : 1.0 - 0.5 * h;
}

vec3 colorSmoothUnion(float a, float b, float k, vec3 ca, vec3 cb)
{
  return mix(ca, cb, softMinWeight(a, b, k));
}

vec3 colorSmoothIntersection(float a, float b, float k, vec3 ca, vec3 cb)
{
  return mix(ca, cb, softMinWeight(-a, -b, k));
}

vec3 colorSmoothDifference(float a, float b, float k, vec3 ca, vec3 cb)
{
  return mix(ca, cb, softMinWeight(-a, b, k));
}

vec3 colorMeta(float a, float b, float r, vec3 ca, vec3 cb)
{
  return mix(ca, cb, 1.0 / (1.0 + exp((b - a) / r)));
}
