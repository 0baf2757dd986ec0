// SPDX-License-Identifier: GPL-3.0-or-later
// TAYLOR estimator as published (Balint & Valasek 2018, section 4,
// Algorithms 1 and 2). For a term A x^i y^j z^k, g(t) = (p_x + t v_x)^i ...
// has g' = g h with h(t) = i v_x / (p_x + t v_x) + j v_y / (p_y + t v_y) +
// k v_z / (p_z + t v_z), so g^(n+1) = sum_m C(n, m) g^(m) h^(n-m) and
// h^(n)(0) = (-1)^n n! (i (v_x/p_x)^(n+1) + ...), eq. 4.2. P_n, the Taylor
// coefficients of f along the ray, sum A g^(n)(0) / n! over the terms.
// Kept faithful on purpose: the divisions by p_x, p_y, p_z blow up on the
// coordinate planes, and the fixed point can overshoot the surface; the
// EXACT and LIPSCHITZ estimators are the fixes, measured against this one.
void taylorTerm(float A, vec3 e, vec3 p, vec3 v, inout float P[ALG_N])
{
  float G[ALG_N];
  float H[ALG_N];
  G[0] = pow(abs(p.x), e.x) * pow(abs(p.y), e.y) * pow(abs(p.z), e.z)
       * (mod(e.x, 2.0) > 0.5 && p.x < 0.0 ? -1.0 : 1.0)
       * (mod(e.y, 2.0) > 0.5 && p.y < 0.0 ? -1.0 : 1.0)
       * (mod(e.z, 2.0) > 0.5 && p.z < 0.0 ? -1.0 : 1.0);
  vec3 ratio = v / p;
  float fact = 1.0;
  for (int n = 0; n < ALG_N - 1; n++) {
    vec3 pw = pow(abs(ratio), vec3(float(n + 1))) * mix(vec3(1.0), sign(ratio), mod(float(n + 1), 2.0));
    H[n] = (n % 2 == 0 ? 1.0 : -1.0) * fact * dot(e, pw);
    fact *= float(n + 1);
  }
  float nfact = 1.0;
  P[0] += A * G[0];
  for (int n = 0; n < ALG_N - 1; n++) {
    float acc = 0.0;
    float binom = 1.0;
    for (int m = 0; m <= n; m++) {
      acc += binom * G[m] * H[n - m];
      binom = binom * float(n - m) / float(m + 1);
    }
    G[n + 1] = acc;
    nfact *= float(n + 1);
    P[n + 1] += A * G[n + 1] / nfact;
  }
}

// Algorithm 2: r <- (1 - lambda) r + lambda f(p) / Lip_[-r, r], from r0.
float taylorFixedPoint(in float P[ALG_N], float lambda, float r0, int iterations)
{
  float f0 = abs(P[0]);
  float r = r0;
  for (int i = 0; i < iterations; i++) {
    g_inner_steps++;
    float lip = 0.0;
    float rp = 1.0;
    for (int n = 1; n < ALG_N; n++) {
      lip += float(n) * rp * abs(P[n]);
      rp *= r;
    }
    r = (1.0 - lambda) * r + lambda * f0 / max(lip, 1e-30);
  }
  return r;
}
