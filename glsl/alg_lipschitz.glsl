// SPDX-License-Identifier: GPL-3.0-or-later
// LIPSCHITZ estimator (this project's): the paper's Lipschitz fixed point
// (Balint & Valasek 2018, eq. 3.1 and 4.3) on the exact, re-centred ray
// coefficients c of g(s) = f(q + s v), made safe. For any r > 0,
// Lip(r) = sum n r^(n-1) |c_n| bounds |g'| on [0, r], so |g| stays positive
// below r' = |c_0| / Lip(r) when r' <= r, and below r when r' > r: the step
// min(r, r') is always safe, whatever the iteration did. No division by the
// point's coordinates (Algorithm 1's weakness on the coordinate planes).
float algLipschitzStep(in float c[ALG_N], float r0, int iterations)
{
  float f0 = abs(c[0]);
  float r = r0;
  float safe = 0.0;
  for (int i = 0; i <= iterations; i++) {
    g_inner_steps++;
    float lip = 0.0;
    float rp = 1.0;
    for (int n = 1; n < ALG_N; n++) {
      lip += float(n) * rp * abs(c[n]);
      rp *= r;
    }
    float rr = lip > 0.0 ? f0 / lip : 1e30;
    safe = min(r, rr);
    r = rr;
  }
  return safe;
}
