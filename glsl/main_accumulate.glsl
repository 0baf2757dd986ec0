// SPDX-License-Identifier: GPL-3.0-or-later
// Adds one finished pass into the progressive sum (drawn with additive
// blending), texel for texel.
void main()
{
  out_color = texelFetch(source_tex, ivec2(gl_FragCoord.xy), 0);
}
