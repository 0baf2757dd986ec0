// SPDX-License-Identifier: GPL-3.0-or-later
// Hard visibility along a shadow ray: whether the segment from p + d t_start
// to p + d t_max meets no surface. The steps are mapRay's, which never pass
// a surface (algebraic ones included). A ray runs out of steps only where
// its bound stays tiny for long: closing in on a surface at a grazing angle,
// or along a thin shell whose bound is divided by its Lipschitz factor. It
// counts as blocked: counted clear, such rays lit specks of light inside
// the gyroid's shadow in scenes/custom_glsl.py (their bounds wiggle, so
// whether they still fall at the end tells nothing). A sampled lamp's light
// is the mean of this over its samples: its penumbra converges as the
// samples of a pixel accumulate (glsl/lamp_sample.glsl).
const int SHADOW_RAY_STEPS = 256;

float shadowVisible(vec3 p, vec3 d, float t_start, float t_max)
{
  float t = t_start;
  float min_step = 0.01 * t_start + 1e-4;
  for (int i = 0; i < SHADOW_RAY_STEPS && t < t_max; i++) {
    float h = mapRay(p + d * t, d);
    if (h < 1e-4 * t) {
      return 0.0;
    }
    t += clamp(h, min_step, 0.25 * t_max);
  }
  return t < t_max ? 0.0 : 1.0;
}
