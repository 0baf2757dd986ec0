// SPDX-License-Identifier: GPL-3.0-or-later
// The surface's BSDF: Blender's Principled BSDF for a dielectric (metallic,
// coat, sheen and transmission 0), as Cycles evaluates it, measured against
// Cycles' renders (README "Lamps, World and materials"):
// - a GGX microfacet lobe (Trowbridge-Reitz D with alpha = roughness^2,
//   Walter et al. 2007; the height-correlated Smith masking, Heitz 2014,
//   "Understanding the Masking-Shadowing Function") with the exact
//   dielectric Fresnel term at v.h for the IOR whose F0 is
//   0.08 * specular (IOR 1.5 at Principled's IOR Level, scaled by it);
// - its multiple-scattering compensation (Kulla and Conty 2017, "Revisiting
//   Physically Based Shading at Imageworks"; Cycles' default MULTI_GGX):
//   1 + Fms (1 - E(mu)) / E(mu), E the lobe's directional albedo;
// - a Lambertian base beneath it, scaled by 1 - the lobe's albedo from the
//   viewing direction, so energy is conserved.
// Directional albedos use Karis' fitted approximation of the split-sum
// terms ("Physically Based Shading on Mobile", 2014). Specular 0 is exactly
// Lambertian: no lobe, no scaling.
const float BSDF_PI = 3.141592653589793;

// (A, B) with the lobe's Fresnel-weighted albedo ~ F0 A + B (Karis 2014).
vec2 bsdfSplitSum(float nv, float roughness)
{
  vec4 r = roughness * vec4(-1.0, -0.0275, -0.572, 0.022) + vec4(1.0, 0.0425, 1.04, -0.04);
  float a004 = min(r.x * r.x, exp2(-9.28 * nv)) * r.x + r.y;
  return vec2(-1.04, 1.04) * a004 + r.zw;
}

float bsdfF0(float specular)
{
  return 0.08 * clamp(specular, 0.0, 1.25);
}

// The exact Fresnel reflectance of a dielectric of relative IOR eta at the
// cosine c of the incident angle (unpolarised).
float bsdfFresnel(float c, float eta)
{
  float g2 = eta * eta - 1.0 + c * c;
  if (g2 < 0.0) {
    return 1.0;
  }
  float g = sqrt(g2);
  float a = (g - c) / (g + c);
  float b = (c * (g + c) - 1.0) / (c * (g - c) + 1.0);
  return 0.5 * a * a * (1.0 + b * b);
}

float bsdfEta(float f0)
{
  float s = sqrt(clamp(f0, 0.0, 0.99));
  return (1.0 + s) / (1.0 - s);
}

// The multiple-scattering factor of the lobe seen from nv.
float bsdfMultiScatter(float nv, float roughness, float f0)
{
  float e = dot(bsdfSplitSum(nv, roughness), vec2(1.0));
  // the albedo's cosine-weighted mean over the hemisphere, E_avg = 2 int E mu dmu
  // (4-point Gauss-Legendre on [0, 1], unrolled)
  float e_avg = 2.0 * (0.1739274226 * 0.0694318442 * dot(bsdfSplitSum(0.0694318442, roughness), vec2(1.0))
                       + 0.3260725774 * 0.3300094782 * dot(bsdfSplitSum(0.3300094782, roughness), vec2(1.0))
                       + 0.3260725774 * 0.6699905218 * dot(bsdfSplitSum(0.6699905218, roughness), vec2(1.0))
                       + 0.1739274226 * 0.9305681558 * dot(bsdfSplitSum(0.9305681558, roughness), vec2(1.0)));
  float f_avg = f0 + (1.0 - f0) / 21.0;  // the Fresnel term's hemispherical mean (Schlick)
  float f_ms = f_avg * e_avg / (1.0 - f_avg * (1.0 - e_avg));
  return 1.0 + f_ms * (1.0 - e) / max(e, 1e-4);
}

// What one shaded point's BSDF needs whatever the light: the terms that
// depend only on the surface and the viewing direction.
struct Bsdf {
  vec3 n;
  vec3 v;
  vec3 base;   // the Lambertian base's albedo, times its share under the lobe
  float nv;
  float a2;    // alpha^2 (alpha = roughness^2)
  float eta;   // the IOR the lobe's Fresnel term uses
  float ms;    // the multiple-scattering factor
  float lobe;  // what the lobe reflects of uniform light towards v
  bool glossy; // specular > 0
};

Bsdf bsdfPrepare(Surface s, vec3 n, vec3 v)
{
  Bsdf b;
  b.n = n;
  b.v = v;
  b.nv = max(dot(n, v), 1e-4);
  b.glossy = s.specular > 0.0;
  b.base = s.albedo;
  b.a2 = 1.0;
  b.eta = 1.0;
  b.ms = 1.0;
  b.lobe = 0.0;
  if (b.glossy) {
    float f0 = bsdfF0(s.specular);
    float rough = clamp(s.roughness, 0.0, 1.0);
    vec2 ab = bsdfSplitSum(b.nv, rough);
    b.a2 = max(rough * rough * rough * rough, 1e-7);
    b.eta = bsdfEta(f0);
    b.ms = bsdfMultiScatter(b.nv, rough, f0);
    b.lobe = clamp((f0 * ab.x + ab.y) * b.ms, 0.0, 1.0);
    b.base = s.albedo * (1.0 - b.lobe);
  }
  return b;
}

// The BSDF times n.l for light arriving from l, in two parts (lamps may
// light only one of them): the diffuse base (rgb) and the lobe (white).
void bsdfEval(Bsdf b, vec3 l, out vec3 diffuse, out float specular)
{
  float nl = dot(b.n, l);
  diffuse = vec3(0.0);
  specular = 0.0;
  if (nl <= 0.0) {
    return;
  }
  diffuse = b.base * (nl / BSDF_PI);
  if (!b.glossy) {
    return;
  }
  vec3 h = normalize(l + b.v);
  float nh = max(dot(b.n, h), 0.0);
  float d = nh * nh * (b.a2 - 1.0) + 1.0;
  float D = b.a2 / (BSDF_PI * d * d);
  float lv = 0.5 * (sqrt(1.0 + b.a2 * (1.0 - b.nv * b.nv) / (b.nv * b.nv)) - 1.0);
  float ll = 0.5 * (sqrt(1.0 + b.a2 * (1.0 - nl * nl) / (nl * nl)) - 1.0);
  float G = 1.0 / (1.0 + lv + ll);
  float F = bsdfFresnel(max(dot(b.v, h), 0.0), b.eta);
  specular = D * G * F / (4.0 * b.nv) * b.ms;
}

// What the surface reflects of a uniform environment of radiance 1 towards
// v: the base's albedo (times its share) plus the lobe's albedo.
vec3 bsdfUniform(Bsdf b)
{
  return b.base + vec3(b.lobe);
}
