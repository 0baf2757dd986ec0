// SPDX-License-Identifier: GPL-3.0-or-later
// Viewport composite: draws the accumulated SDF image over Blender's own
// drawing with depth. color_tex holds premultiplied scene-linear colour
// summed over the passes (weight = 1 / passes); depth_tex holds the window
// depth of the pixel-centre ray in .z (1 on a miss). Pixels the centre ray
// missed keep depth 1, so their anti-aliased coverage only blends where
// nothing nearer was drawn. Blender's viewport overlay framebuffer is
// sRGB-encoded (the hardware encodes what we write, and blends in linear), so
// linear colour goes out as is there (srgb_target = 1); a plain 8-bit target
// such as a GPUOffScreen gets sRGB-encoded values instead.
vec3 linearToSrgb(vec3 c)
{
  c = clamp(c, 0.0, 1.0);
  return mix(12.92 * c, 1.055 * pow(c, vec3(1.0 / 2.4)) - 0.055, step(0.0031308, c));
}

void main()
{
  vec2 uv = gl_FragCoord.xy / target_size;
  vec4 c = texture(color_tex, uv) * weight;
  if (c.a <= 0.0) {
    discard;
  }
  ivec2 texel = ivec2(uv * vec2(textureSize(depth_tex, 0)));
  float depth = texelFetch(depth_tex, texel, 0).z;
  vec3 straight = c.rgb / c.a;
  vec3 encoded = srgb_target > 0.5 ? clamp(straight, 0.0, 1.0) : linearToSrgb(straight);
  out_color = vec4(encoded * c.a, c.a);
  gl_FragDepth = depth;
}
