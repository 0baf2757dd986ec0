// SPDX-License-Identifier: GPL-3.0-or-later
// Diagnostic entry: evaluates map() at world points read from a texture, one
// point per pixel, so tests can compare the generated distance bound with
// exact references.
void main()
{
  vec3 p = texelFetch(points, ivec2(gl_FragCoord.xy), 0).xyz;
  out_color = vec4(map(p), 0.0, 0.0, 1.0);
}
