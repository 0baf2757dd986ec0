// SPDX-License-Identifier: GPL-3.0-or-later
// A Sun lamp's shadow: a second sphere trace from the surface point p
// towards the lamp (direction l), returning the share of the lamp's disc
// that is visible, 1 = fully lit, 0 = in shadow.
//
// tan_half is the tangent of the disc's angular radius (half Blender's Sun
// Angle). At 0 the shadow is hard: any point where the bound falls below the
// hit tolerance blocks the lamp. Otherwise, along the ray, h / (t tan_half)
// is where the nearest occluder's edge lies across the disc, in disc radii
// (h bounds the distance to it, t is how far along the ray: the
// cone-tracing estimate of Quilez, "soft shadows in raymarched SDFs", here
// signed, continuing through the occluder where h < 0 so the penumbra is
// centred on the hard shadow's edge rather than lying outside it). With a
// straight edge across the disc at x radii from its centre, the visible
// share is the disc segment's area: 1/2 + (x sqrt(1 - x^2) + asin x) / pi.
// That needs an isotropic bound (SDF_ISOTROPIC); the other branch below
// serves scenes with algebraic surfaces.
const int SHADOW_STEPS = 256;

float discSegment(float x)
{
  x = clamp(x, -1.0, 1.0);
  return 0.5 + (x * sqrt(1.0 - x * x) + asin(x)) * 0.3183098861837907;
}

#if SDF_ISOTROPIC
float sunShadow(vec3 p, vec3 l, float t_start, float t_max, float tan_half, vec3 seed)
{
  float edge = 1.0;  // the nearest occluder edge seen so far, in disc radii
  float t = t_start;
  float min_step = 0.01 * t_start + 1e-4;
  for (int i = 0; i < SHADOW_STEPS && t < t_max; i++) {
    float h = mapRay(p + l * t, l);
    if (tan_half <= 0.0) {
      if (h < 1e-4 * t) {
        return 0.0;
      }
    }
    else {
      edge = min(edge, h / (t * tan_half));
      if (edge <= -1.0) {
        return 0.0;
      }
    }
    // inside an occluder |h| still bounds the distance to its surface, so a
    // step of |h| cannot pass its far side: the ray gets deeper fast. Along
    // a grazing stretch the steps stay a quarter of the penumbra's width at
    // t or more: what lies closer together blurs in the penumbra anyway,
    // and the steps do not run out there (tan_half 0: plain steps)
    t += clamp(abs(h), max(min_step, 0.25 * tan_half * t), 0.25 * t_max);
  }
  return tan_half <= 0.0 ? 1.0 : discSegment(edge);
}
#else
// Scenes with algebraic surfaces: their steps along a ray (mapRay) bound the
// way to the first root in that direction only, not the distance to the
// nearest surface, so there is no cone to estimate from them (h / t would
// speckle; their isotropic f / |grad f| is no bound and bands). Instead each
// sample's shadow ray aims at its own point of the lamp's disc (uniform
// over it, shifted per pixel and sample: glsl/sampling.glsl) and tests it
// with those safe steps, which never pass a root: a hard visibility test,
// whose mean over a pixel's samples is the disc's visible share.
float sunShadow(vec3 p, vec3 l, float t_start, float t_max, float tan_half, vec3 seed)
{
  vec3 d = l;
  if (tan_half > 0.0) {
    vec3 a, b;
    orthonormalBasis(l, a, b);
    vec2 u = sampleShift(seed, 0.37);
    float r = tan_half * sqrt(u.x);
    float phi = 6.283185307179586 * u.y;
    d = normalize(l + r * (cos(phi) * a + sin(phi) * b));
  }
  float t = t_start;
  float min_step = 0.01 * t_start + 1e-4;
  for (int i = 0; i < SHADOW_STEPS && t < t_max; i++) {
    float h = mapRay(p + d * t, d);
    if (h < 1e-4 * t) {
      return 0.0;
    }
    t += clamp(h, min_step, 0.25 * t_max);
  }
  return 1.0;
}
#endif
