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
const int SHADOW_STEPS = 256;

float discSegment(float x)
{
  x = clamp(x, -1.0, 1.0);
  return 0.5 + (x * sqrt(1.0 - x * x) + asin(x)) * 0.3183098861837907;
}

float sunShadow(vec3 p, vec3 l, float t_start, float t_max, float tan_half)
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
