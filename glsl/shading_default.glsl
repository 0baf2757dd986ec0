// SPDX-License-Identifier: GPL-3.0-or-later
// The default look until materials exist: each object's albedo (obj.sdf.color,
// the clay DEFAULT_ALBEDO of addon/core/ir.py where none is set) lit by one key light
// (the first Sun lamp, or a fixed one), a sky/ground hemisphere ambient term
// and a soft highlight; with SDF_SHADOWS the key light casts soft shadows
// (over its diffuse light and its highlight alike). sun_color is irradiance
// as Blender's Sun strength
// (W/m^2), so a Lambertian surface reflects albedo * E * cos / pi. The
// background is a sky gradient over world Z.
vec3 shadeSky(vec3 rd)
{
  float up = rd.z;
  vec3 sky = mix(frame.sky_horizon.rgb, frame.sky_zenith.rgb, sqrt(clamp(up, 0.0, 1.0)));
  return up >= 0.0 ? sky : mix(frame.sky_horizon.rgb, frame.ground.rgb, clamp(-4.0 * up, 0.0, 1.0));
}

vec3 shadeSurface(vec3 p, vec3 n, vec3 rd, float footprint, vec3 albedo)
{
  vec3 l = frame.sun_dir.xyz;
  float diffuse = max(dot(n, l), 0.0);
  float lit = 1.0;  // the key light's visibility: both its diffuse and its highlight
#if SDF_SHADOWS
  if (diffuse > 0.0) {
    // start a few footprints off the surface so the hit itself does not occlude
    lit = softShadow(p + n * 2.0 * footprint, l, 4.0 * footprint + 1e-3, frame.trace.z);
  }
#endif
  diffuse *= lit;
  vec3 ambient = mix(frame.ground.rgb, frame.sky_zenith.rgb, 0.5 + 0.5 * n.z);
  vec3 h = normalize(l - rd);
  float spec = pow(max(dot(n, h), 0.0), 48.0) * 0.25 * step(0.0, dot(n, l)) * lit;
  const float inv_pi = 0.3183098861837907;
  return albedo * (diffuse * inv_pi * frame.sun_color.rgb + 0.35 * ambient) + spec * inv_pi * frame.sun_color.rgb;
}
