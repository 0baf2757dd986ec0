// SPDX-License-Identifier: GPL-3.0-or-later
// Shading, in Cycles' units with no bounces: each surface's Principled BSDF
// (glsl/bsdf_principled.glsl: its albedo, specular and roughness) lit by
// - the World, a uniform environment of radiance frame.world (its
//   Background's Color x Strength), which every direction of the
//   hemisphere sends: the surface reflects radiance times its uniform
//   albedo, times its ambient occlusion with SDF_AO;
// - without a World, a fixed sky/ground hemisphere (a look, not a light:
//   no Cycles scene has it);
// - every lamp (frame.light.x of them; a fixed key light where the scene
//   has no lamp and no World): its sample (glsl/lamp_sample.glsl) times the
//   BSDF, diffuse and glossy as the lamp's ray visibility allows, and with
//   SDF_SHADOWS its shadow, the sample's own shadow ray towards the point
//   of the lamp it drew (glsl/shadow_ray.glsl).
// The background is the World's colour, or the sky gradient over world Z.
vec3 shadeSky(vec3 rd)
{
  if (frame.world.w > 0.5) {
    return frame.world.rgb;
  }
  float up = rd.z;
  vec3 sky = mix(frame.sky_horizon.rgb, frame.sky_zenith.rgb, sqrt(clamp(up, 0.0, 1.0)));
  return up >= 0.0 ? sky : mix(frame.sky_horizon.rgb, frame.ground.rgb, clamp(-4.0 * up, 0.0, 1.0));
}

// Lamp i's light reflected towards the viewer: one sample of it, shadowed.
vec3 lampLight(int i, vec3 p, Bsdf b, float footprint, vec3 seed)
{
  vec2 u = sampleShift(seed, 0.37 + 0.6180339887498949 * float(i));
  LampSample s = lampSample(i, p, b.n, u);
  if (s.w.x + s.w.y + s.w.z <= 0.0) {
    return vec3(0.0);
  }
  vec3 diffuse;
  float specular;
  bsdfEval(b, s.l, diffuse, specular);
  int flags = int(frame.lamp_n[i].w);
  vec3 f = ((flags / 4) % 2 == 1 ? vec3(0.0) : diffuse) + ((flags / 8) % 2 == 1 ? 0.0 : specular);
  if (f.x + f.y + f.z <= 0.0) {
    return vec3(0.0);
  }
  float lit = 1.0;  // the lamp's visibility, over both parts
#if SDF_SHADOWS
  if (flags % 2 == 1) {
    // the ray from the hit itself, starting a footprint along it: it then
    // leaves the surface unless the lamp grazes it (an offset along the
    // normal instead would move the ray, and the penumbra with it)
    // (one call for every lamp type: each call inlines the field again)
    float t_start = footprint + 1e-4;
    bool sun = int(frame.lamp_pos[i].w) == 0;
    if (sun || s.t > t_start) {
      lit = shadowVisible(p, s.l, t_start, sun ? frame.trace.z : min(s.t * (1.0 - 1e-4) - 1e-5, frame.trace.z));
    }
  }
#endif
  return lit * s.w * f;
}

// seed: the pixel (xy) and the sample's index (z), for the stratified samples.
vec3 shadeSurface(vec3 p, vec3 n, vec3 rd, float footprint, Surface surf, vec3 seed)
{
  Bsdf b = bsdfPrepare(surf, n, -rd);
  vec3 c;
#if SDF_AO
  float open = ambientOcclusion(p, n, footprint, seed);
#else
  float open = 1.0;
#endif
  if (frame.world.w > 0.5) {
    c = open * frame.world.rgb * bsdfUniform(b);
  }
  else {
    c = open * surf.albedo * 0.35 * mix(frame.ground.rgb, frame.sky_zenith.rgb, 0.5 + 0.5 * n.z);
  }
  int lamps = int(frame.light.x);
  for (int i = 0; i < lamps; i++) {
    c += lampLight(i, p, b, footprint, seed);
  }
  return c;
}
