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
// the hit tolerance. The exclusion margin covers float32 rounding of the
// coefficients, so near-touching rays resolve to the tolerance, not beyond it.
// Returns the root (a safe along-ray distance), or -1 when there is none.

const int ALG_MAX_ITERATIONS = 96;

float algBinomial(int n, int k)
{
  float r = 1.0;
  for (int i = 1; i <= k; i++) {
    r = r * float(n - k + i) / float(i);
  }
  return r;
}

// Bernstein exclusion test of g on [a, a + w]: +1 or -1 when g has that
// strict sign throughout, 0 when a root cannot be ruled out.
int algIntervalSign(in float c[ALG_N], float a, float w)
{
  const int N = ALG_N - 1;
  float d[ALG_N];
  float scale = 0.0;
  // Taylor shift to a, then scale to the unit interval: d[n] = w^n g^(n)(a)/n!
  float wn = 1.0;
  for (int n = 0; n <= N; n++) {
    float acc = 0.0;
    float mag = 0.0;
    float ap = 1.0;
    for (int m = n; m <= N; m++) {
      float t = algBinomial(m, n) * c[m] * ap;
      acc += t;
      mag += abs(t);
      ap *= a;
    }
    d[n] = acc * wn;
    scale += mag * wn;
    wn *= w;
  }
  float tol = 32.0 * float(ALG_N) * 1.2e-7 * scale;
  bool pos = true;
  bool neg = true;
  for (int k = 0; k <= N; k++) {
    float b = 0.0;
    for (int n = 0; n <= k; n++) {
      b += algBinomial(k, n) / algBinomial(N, n) * d[n];
    }
    pos = pos && b > tol;
    neg = neg && b < -tol;
  }
  return pos ? 1 : (neg ? -1 : 0);
}

float algFirstRoot(in float c[ALG_N], float S, float eps)
{
  float a = 0.0;
  float w = S;
  for (int i = 0; i < ALG_MAX_ITERATIONS; i++) {
    g_inner_steps++;
    if (a >= S) {
      return -1.0;
    }
    w = min(w, S - a);
    if (algIntervalSign(c, a, w) != 0) {
      a += w;
      w *= 2.0;
      continue;
    }
    if (w <= eps) {
      // a root (or a touch within tolerance) lies in [a, a + w]: bisect on
      // the sign where g changes sign; otherwise the surface touches the ray
      // (a double root, e.g. at a singular line): take the minimum of |g|
      float lo = a;
      float hi = a + w;
      float glo = polyEval(c, lo);
      if (glo * polyEval(c, hi) < 0.0) {
        for (int k = 0; k < 24; k++) {
          float mid = 0.5 * (lo + hi);
          float gm = polyEval(c, mid);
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
      for (int k = 0; k < 24; k++) {
        float m1 = lo + (hi - lo) * 0.382;
        float m2 = lo + (hi - lo) * 0.618;
        if (abs(polyEval(c, m1)) <= abs(polyEval(c, m2))) {
          hi = m2;
        }
        else {
          lo = m1;
        }
      }
      return lo;
    }
    w *= 0.5;
  }
  return a;  // iteration budget spent: a is still a safe (root-free) distance
}
