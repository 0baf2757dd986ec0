// SPDX-License-Identifier: GPL-3.0-or-later
// Hard set operations on distance bounds (Hart 1994, Theorem 2.5 of Balint &
// Valasek 2018): min / max of lower bounds are lower bounds of the combined
// set's distance, so the results stay safe for sphere tracing.
float opUnion(float a, float b)
{
  return min(a, b);
}

float opIntersection(float a, float b)
{
  return max(a, b);
}

float opDifference(float a, float b)
{
  return max(a, -b);
}
