// SPDX-License-Identifier: GPL-3.0-or-later
// EXACT estimator (this project's default, beyond the paper): the exact
// coefficients of f along the ray, expanded symbolically at shader generation
// and re-centred at the current point inside the bound sphere, then the first
// root on [0, S] isolated with Bernstein-coefficient exclusion tests.
//
// On an interval [a, a + w] the polynomial is rewritten in the Bernstein basis
// of that interval; by the convex hull property, if every Bernstein
// coefficient has the same strict sign there is no root in it (Farouki &
// Rajan 1987). The search advances only over intervals proven root-free, so it
// can never step past the first root (no tunnelling through thin features);
// intervals that cannot be excluded are halved until they are narrower than
// the hit tolerance, then the root is refined (see algRefineRoot). The
// exclusion margin covers float32 rounding of the coefficients, so
// near-touching rays resolve to the tolerance, not beyond it.
// Returns the root (a safe along-ray distance), or -1 when there is none.

const int ALG_MAX_ITERATIONS = 96;

float algBisect(in float c[ALG_N], int k, float lo, float hi)
{
  float glo = algDerivative(c, k, lo).x;
  for (int i = 0; i < 24; i++) {
    float mid = 0.5 * (lo + hi);
    float gm = algDerivative(c, k, mid).x;
    if (glo * gm <= 0.0) {
      hi = mid;
    }
    else {
      lo = mid;
      glo = gm;
    }
  }
  return lo;
}

// Float32 rounding of a value from algDerivative: the size of its terms
// times the Horner evaluation's error bound (Higham, "Accuracy and Stability
// of Numerical Algorithms", eq. 5.3: 2 n u).
float algNoise(vec2 g)
{
  return 2.0 * float(ALG_N) * 1.2e-7 * g.y;
}

// The root inside an isolated interval [lo, hi] (narrower than the hit
// tolerance). A simple root: bisection on g. A multiple root (touching rays,
// singular lines, rays inside a coordinate plane where f restricts to a cube)
// is ill-conditioned in g (error ~ noise^(1/m)) but simple in g^(k): the first
// derivative whose root is well conditioned gives it, provided g itself is
// zero there to float32 precision. That proviso keeps two close simple roots
// apart: between them g' vanishes where g is clearly nonzero (the bottom of
// the dip), and taking that point would step past the first root. A touch
// with no sign change anywhere keeps the interval start.
float algRefineRoot(in float c[ALG_N], float lo, float hi)
{
  float simple = -1.0;
  if (algDerivative(c, 0, lo).x * algDerivative(c, 0, hi).x <= 0.0) {
    simple = algBisect(c, 0, lo, hi);
    // the root's float32 uncertainty, noise / slope, within 2 % of the interval
    if (abs(algDerivative(c, 1, simple).x) * (hi - lo) > 50.0 * algNoise(algDerivative(c, 0, simple))) {
      return simple;
    }
  }
  for (int k = 1; k < 3 && k < ALG_N - 1; k++) {
    if (algDerivative(c, k, lo).x * algDerivative(c, k, hi).x > 0.0) {
      continue;
    }
    float r = algBisect(c, k, lo, hi);
    vec2 g = algDerivative(c, 0, r);
    float slope = abs(algDerivative(c, k + 1, r).x);
    if (slope * (hi - lo) > 50.0 * algNoise(algDerivative(c, k, r)) && abs(g.x) <= algNoise(g)) {
      return r;  // well conditioned in g^(k), and a zero of g
    }
  }
  return simple >= 0.0 ? simple : lo;
}

float algFirstRoot(in float c[ALG_N], float S, float eps)
{
  float a = 0.0;
  float w = S;
  float root = -1.0;
  bool searching = true;
  for (int i = 0; i < ALG_MAX_ITERATIONS && searching; i++) {
    g_inner_steps++;
    if (a >= S) {
      searching = false;
    }
    else {
      w = min(w, S - a);
      if (algIntervalSign(c, a, w) != 0) {
        a += w;  // proven root-free: advance, and try a longer interval next
        w *= 2.0;
      }
      else if (w <= eps) {
        root = algRefineRoot(c, a, a + w);
        searching = false;
      }
      else {
        w *= 0.5;
      }
    }
  }
  // iteration budget spent: a is still a safe (root-free) distance
  return searching ? a : root;
}
