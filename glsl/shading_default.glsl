// SPDX-License-Identifier: GPL-3.0-or-later
// The default look until materials exist: each object's albedo (obj.sdf.color,
// the clay DEFAULT_ALBEDO of addon/core/ir.py where none is set) lit by every
// visible Sun lamp (frame.light.x of them; a fixed key light where there are
// none), a sky/ground hemisphere ambient term (with SDF_AO, times its
// ambient occlusion: glsl/ambient_occlusion.glsl) and a soft highlight per lamp.
// With SDF_SHADOWS each lamp casts its shadow (glsl/shadow_sun.glsl: hard, or
// soft with the lamp's angle) over its diffuse light and its highlight alike.
// sun_color is irradiance as Blender's Sun strength (W/m^2), so a Lambertian
// surface reflects albedo * E * cos / pi. The background is a sky gradient
// over world Z.
vec3 shadeSky(vec3 rd)
{
  float up = rd.z;
  vec3 sky = mix(frame.sky_horizon.rgb, frame.sky_zenith.rgb, sqrt(clamp(up, 0.0, 1.0)));
  return up >= 0.0 ? sky : mix(frame.sky_horizon.rgb, frame.ground.rgb, clamp(-4.0 * up, 0.0, 1.0));
}

// seed: the pixel (xy) and the sample's index (z), for ambient occlusion.
vec3 shadeSurface(vec3 p, vec3 n, vec3 rd, float footprint, vec3 albedo, vec3 seed)
{
  const float inv_pi = 0.3183098861837907;
  vec3 ambient = mix(frame.ground.rgb, frame.sky_zenith.rgb, 0.5 + 0.5 * n.z);
#if SDF_AO
  ambient *= ambientOcclusion(p, n, footprint, seed);
#endif
  vec3 c = albedo * 0.35 * ambient;
  int suns = int(frame.light.x);
  for (int i = 0; i < suns; i++) {
    vec3 l = frame.sun_dir[i].xyz;
    float diffuse = max(dot(n, l), 0.0);
    float lit = 1.0;  // the lamp's visibility: both its diffuse and its highlight
#if SDF_SHADOWS
    if (diffuse > 0.0) {
      // the ray from the hit itself, starting a footprint along it: it then
      // leaves the surface unless the lamp grazes it (an offset along the
      // normal instead would move the ray, and the penumbra with it)
      lit = sunShadow(p, l, footprint + 1e-4, frame.trace.z,
                      frame.sun_dir[i].w, seed);
    }
#endif
    vec3 h = normalize(l - rd);
    float spec = pow(max(dot(n, h), 0.0), 48.0) * 0.25 * step(0.0, dot(n, l));
    c += lit * (albedo * diffuse + spec) * inv_pi * frame.sun_color[i].rgb;
  }
  return c;
}
