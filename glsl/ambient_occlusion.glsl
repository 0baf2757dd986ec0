// SPDX-License-Identifier: GPL-3.0-or-later
// Ambient occlusion (scene.sdf.ambient_occlusion): the share of the
// cosine-weighted hemisphere above a shaded point whose rays travel the AO
// distance (frame.light.y) without meeting a surface, which scales the
// sky/ground ambient light. Each shaded sample traces frame.light.z rays,
// stratified over the hemisphere, the pattern shifted per pixel and sample
// (glsl/sampling.glsl): the mean over a pixel's samples, in a bake or over
// the viewport's progressive passes, converges to the cosine-weighted
// visibility. The rays are sphere traced with mapRay, whose
// steps never pass a surface (algebraic ones included).
const int AO_STEPS = 64;

// seed: the pixel (xy) and the sample's index (z).
float ambientOcclusion(vec3 p, vec3 n, float footprint, vec3 seed)
{
  float reach = frame.light.y;
  int rays = max(int(frame.light.z), 1);
  vec3 t_axis, b_axis;
  orthonormalBasis(n, t_axis, b_axis);
  vec2 shift = sampleShift(seed, 0.0);
  vec3 o = p + n * 0.25 * footprint;
  float t_start = 0.5 * footprint + 1e-4;
  int open = 0;
  for (int k = 0; k < rays; k++) {
    vec2 u = fract(vec2((float(k) + 0.5) / float(rays), float(k) * 0.6180339887498949) + shift);
    float r = sqrt(u.x);
    float phi = 6.283185307179586 * u.y;
    vec3 d = normalize(t_axis * (r * cos(phi)) + b_axis * (r * sin(phi)) + n * sqrt(max(1.0 - u.x, 0.0)));
    float t = t_start;
    // a ray that runs out of steps before it meets anything counts as open:
    // it skims a surface without meeting it, or crosses an algebraic
    // surface's bound sphere in short safe steps
    bool blocked = false;
    for (int i = 0; i < AO_STEPS && t < reach; i++) {
      float h = mapRay(o + d * t, d);
      if (h < 1e-4 * t) {  // as the shadow rays' test
        blocked = true;
        break;
      }
      t += max(h, 0.001 * t_start);
    }
    open += blocked ? 0 : 1;
  }
  return float(open) / float(rays);
}
