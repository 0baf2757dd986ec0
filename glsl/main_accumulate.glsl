// SPDX-License-Identifier: GPL-3.0-or-later
// Adds one finished pass into the progressive sum (drawn with additive
// blending), texel for texel; scale is the pass's sample count, since a pass
// stores the average of its samples.
void main()
{
  out_color = scale * texelFetch(source_tex, ivec2(gl_FragCoord.xy), 0);
}
