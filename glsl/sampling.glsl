// SPDX-License-Identifier: GPL-3.0-or-later
// Sampling helpers of the shading's secondary rays (shadows, ambient
// occlusion): an orthonormal basis around a direction, and a per-pixel,
// per-sample shift of a stratified pattern. The shift is interleaved
// gradient noise of the pixel (Jimenez 2014, "Next Generation
// Post-Processing in Call of Duty: Advanced Warfare") plus the sample
// index times (sqrt 2 - 1, sqrt 3 - 1), a Kronecker sequence: over a
// pixel's samples the pattern covers the domain evenly, so means converge
// as samples accumulate, in a bake or over the viewport's passes. (With the
// R2 steps of the pixel offsets each sample's shadow ray was tied to where
// in the pixel it lay, and penumbrae came out 0.02 too bright.)

// An orthonormal basis (t, b) around the unit vector n (Duff et al. 2017,
// "Building an Orthonormal Basis, Revisited").
void orthonormalBasis(vec3 n, out vec3 t, out vec3 b)
{
  float s = n.z >= 0.0 ? 1.0 : -1.0;
  float a = -1.0 / (s + n.z);
  float c = n.x * n.y * a;
  t = vec3(1.0 + s * n.x * n.x * a, s * c, -s * n.x);
  b = vec3(c, s + n.y * n.y * a, -n.y);
}

// seed: the pixel (xy) and the sample's index (z); salt decorrelates the
// patterns of different uses at the same sample.
vec2 sampleShift(vec3 seed, float salt)
{
  float noise = fract(52.9829189 * fract(dot(seed.xy + salt, vec2(0.06711056, 0.00583715))));
  return fract(vec2(noise, fract(noise + 0.5 * salt)) + seed.z * vec2(0.41421356237309515, 0.7320508075688772));
}
