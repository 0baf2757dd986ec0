// SPDX-License-Identifier: GPL-3.0-or-later
// Displace: the field plus noise, divided by the noise's Lipschitz factor.
// The noise is a sum of octaves o = 0 .. n - 1, each a product of three sines
// of the point turned by a fixed rotation o times, scaled by 2^o s and
// weighted by a 2^-o:
//   noise(p) = a sum_o 2^-o sin(x_o) sin(y_o) sin(z_o),  (x_o, y_o, z_o) = 2^o s R^o p.
// Why the result stays a bound: the gradient of sin x sin y sin z has length
// at most 1 (its squared length is (1-A)BC + A(1-B)C + AB(1-C) with A = sin^2 x,
// ..., at most 1 on [0, 1]^3), so octave o is (a s)-Lipschitz and the noise
// (n a s)-Lipschitz; f + noise is then (1 + n a s)-Lipschitz, and divided by
// that it is 1-Lipschitz, which never exceeds the distance to its own zero
// set (see op_round.glsl).
// The fixed rotation R (orthonormal, determinant 1), applied row by row.
vec3 opDisplaceTurn(vec3 q)
{
  return vec3(dot(vec3(0.36, -0.8, 0.48), q), dot(vec3(0.48, 0.6, 0.64), q), dot(vec3(-0.8, 0.0, 0.6), q));
}

float opDisplaceNoise(vec3 p, float amplitude, float scale, int octaves)
{
  float sum = 0.0;
  float weight = amplitude;
  vec3 q = p * scale;
  for (int o = 0; o < octaves; o++) {
    sum += weight * sin(q.x) * sin(q.y) * sin(q.z);
    q = 2.0 * opDisplaceTurn(q);
    weight *= 0.5;
  }
  return sum;
}

float opDisplace(float d, vec3 p, float amplitude, float scale, int octaves)
{
  return (d + opDisplaceNoise(p, amplitude, scale, octaves)) / (1.0 + float(octaves) * amplitude * scale);
}
