// SPDX-License-Identifier: GPL-3.0-or-later
// Surfaces (albedo and material) through the set operations, with the
// weights the distances use: the generated sceneSurface() mixes operand a's
// surface with operand b's by the weight of b. A hard operation takes the
// surface of the operand its value comes from (the nearer for a union, the
// farther for an intersection, the cut's own surface for a difference); a
// soft one mixes the two by the partial derivatives of its blend
// (glsl/op_smooth.glsl: d/db of the quadratic soft minimum is h/2 where
// a < b, 1 - h/2 beyond), and a meta-surface by its kernel weights
// exp(-d_i / r) / sum (glsl/op_meta.glsl).
float weightUnion(float a, float b)
{
  return a <= b ? 0.0 : 1.0;
}

float weightIntersection(float a, float b)
{
  return a >= b ? 0.0 : 1.0;
}

float weightDifference(float a, float b)
{
  return a >= -b ? 0.0 : 1.0;
}

// the weight of b in the soft minimum of a and b with blend radius k
float softMinWeight(float a, float b, float k)
{
  float h = max(k - abs(a - b), 0.0) / k;
  return a < b ? 0.5 * h : 1.0 - 0.5 * h;
}

float weightSmoothUnion(float a, float b, float k)
{
  return softMinWeight(a, b, k);
}

float weightSmoothIntersection(float a, float b, float k)
{
  return softMinWeight(-a, -b, k);
}

float weightSmoothDifference(float a, float b, float k)
{
  return softMinWeight(-a, b, k);
}

float weightMeta(float a, float b, float r)
{
  return 1.0 / (1.0 + exp((b - a) / r));
}
