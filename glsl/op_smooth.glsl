// SPDX-License-Identifier: GPL-3.0-or-later
// Polynomial soft minimum / maximum with blend radius k > 0 (Balint & Valasek
// 2018, Figure 2a; the quadratic blend of Quilez's "smooth minimum" article).
// Within |a - b| < k the minimum is lowered by at most k/4 along a parabola.
// Its partial derivatives are (1 - w, w) with w in [0, 1], so the result is
// 1-Lipschitz when a and b are, and it is zero exactly on the blended
// surface: it stays a lower bound of the distance to that surface.
float opSmoothUnion(float a, float b, float k)
{
  float h = max(k - abs(a - b), 0.0) / k;
  return min(a, b) - h * h * k * 0.25;
}

float opSmoothIntersection(float a, float b, float k)
{
  return -opSmoothUnion(-a, -b, k);
}

float opSmoothDifference(float a, float b, float k)
{
  return -opSmoothUnion(-a, b, k);
}
