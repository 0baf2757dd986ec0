// SPDX-License-Identifier: GPL-3.0-or-later
// Point estimators of the distance to {f = 0} from the value and derivatives
// at one point (no ray): the baselines of Balint & Valasek 2018, Figure 4.
// LINEAR: |f| / |grad f|, the first-order estimate (exact for planes, not a
// bound in general). QUADRATIC: the smallest r with
// |f| = |grad f| r + |H| r^2 / 2 (H the Hessian, Frobenius norm), i.e. the
// second-order Taylor estimate, r = 2|f| / (|g| + sqrt(|g|^2 + 2 |H| |f|)).
// Neither is guaranteed safe: they can overshoot thin features.
float algLinear(float f, vec3 g)
{
  return abs(f) / max(length(g), 1e-20);
}

float algQuadratic(float f, vec3 g, float h)
{
  float gl = length(g);
  return 2.0 * abs(f) / max(gl + sqrt(gl * gl + 2.0 * h * abs(f)), 1e-20);
}
