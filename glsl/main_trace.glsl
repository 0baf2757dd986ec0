// SPDX-License-Identifier: GPL-3.0-or-later
// Fragment entry of the renderer. Sample 0 is the unjittered pixel-centre ray;
// it alone provides depth, normal and step count. Colour and coverage average
// frame.trace.w samples, starting at sample index frame.pixel.z, so
// progressive passes continue one sequence. Later samples come in antithetic
// pairs mirrored about the pixel centre, their offsets from the R2
// low-discrepancy sequence (Roberts 2018): every prefix of 1, 3, 5... samples
// is point-symmetric, which keeps edges unbiased while samples accumulate.
// gl_FragCoord plus the tile origin gives the full-image pixel, so a tiled
// render equals an untiled one exactly.
vec2 sampleOffset(int index)
{
  if (index == 0) {
    return vec2(0.5);
  }
  float j = float((index + 1) / 2);
  vec2 o = fract(vec2(0.5) + j * vec2(0.7548776662466927, 0.5698402909980532)) - 0.5;
  return vec2(0.5) + ((index & 1) == 1 ? o : -o);
}

// How far any ray through the square [corner, corner + size] (pixels)
// strays from the ray (ro, rd) through its centre: spread.x + spread.y t at
// parameter t. The largest offsets of origin and direction over the square
// are at its corners (the rays through a square in the image plane are an
// affine family of origins on the near plane and directions within a
// convex cone).
vec2 squareSpread(vec2 corner, float size, vec3 ro, vec3 rd)
{
  vec2 spread = vec2(0.0);
  for (int k = 0; k < 4; k++) {
    vec3 o, v;
    cameraRay(corner + size * vec2(float(k % 2), float(k / 2)), o, v);
    spread = max(spread, vec2(length(o - ro), length(v - rd)));
  }
  return spread;
}

// One sample of the square [pixel, pixel + size] (a pixel, or a block in the
// block pass): its colour and coverage added in; returns the parameter up
// to which every ray of the square is clear of surfaces (sample 0 with
// SDF_SHARED_START only, else t_start). Sample 0 (``first``) also refines its
// depth and writes depth, normal and steps. With SDF_FIRST_APART (bakes
// whose frames repay a second copy's compile: codegen.first_apart), main()
// calls it with literal arguments, so the compiler keeps the refinement out
// of the loop over the other samples; otherwise one inlined copy serves
// every sample, compiled once.
float traceSample(vec2 pixel, float size, int index, bool first, bool long_steps, float t_start, bool transparent,
                  inout vec3 color, inout float coverage)
{
  vec3 ro, rd;
  cameraRay(pixel + size * sampleOffset(index), ro, rd);
#if SDF_SHARED_START
  // always tracked, so the centre's steps (and its depth, normal and
  // steps outputs) do not depend on how many samples follow it
  vec2 spread = first ? squareSpread(pixel, size, ro, rd) : vec2(-1.0);
#else
  vec2 spread = vec2(-1.0);
#endif
  TraceResult r = sphereTraceFrom(ro, rd, first, long_steps, t_start, spread);
  vec3 c;
  vec3 albedo = vec3(0.0);
  vec3 n = vec3(0.0);
  vec3 p = ro + rd * r.t;
  if (r.hit) {
    float footprint = pixelFootprint(cameraDepth(p));
    // the stencil radius: scene.sdf.normal_epsilon footprints, and never
    // below what float32 resolves at p
    float e = frame.pixel.w * footprint + 1e-5 * length(p);
    n = sdfNormal(p, e);
    n = dot(n, rd) > 0.0 ? -n : n;  // two-sided surfaces face the viewer
    Surface surf = sceneSurface(p);  // walked once, for the shading and the albedo layer
    albedo = surf.albedo;
    c = shadeSurface(p, n, rd, footprint, surf, vec3(pixel, float(index)));
    coverage += 1.0;
  }
  else {
    c = transparent ? vec3(0.0) : shadeSky(rd);
  }
  color += c;
  if (first) {
    out_geometry = r.hit ? vec4(cameraDepth(p), n) : vec4(1e10, 0.0, 0.0, 0.0);
    out_stats = vec4(float(r.steps), 0.0, r.hit ? windowDepth(p) : 1.0, float(g_inner_steps));
#if SDF_ALBEDO_OUT
    // the bake's albedo layer: the pixel centre's, as depth and normal
#if SDF_ID_OUT
    // the pick id in alpha (codegen: Program.id_names), 0 on a miss
    out_albedo = r.hit ? vec4(albedo, sceneId(p)) : vec4(0.0);
#else
    out_albedo = r.hit ? vec4(albedo, 1.0) : vec4(0.0);
#endif
#endif
    gl_FragDepth = r.hit ? windowDepth(p) : 1.0;
  }
  return first ? r.clear_t : t_start;
}

void main()
{
#if SDF_ALBEDO_OUT
  out_albedo = vec4(0.0);
#endif
  vec2 pixel = gl_FragCoord.xy - 0.5 + frame.viewport.zw;
  int samples = max(int(frame.trace.w), 1);
  int base = int(frame.pixel.z);
  vec3 color = vec3(0.0);
  float coverage = 0.0;
  bool transparent = frame.options.x > 0.5;
#if SDF_SHARED_START
  // Bakes trace several samples a draw. Every draw traces the pixel centre
  // first (its colour counts in the draw that holds sample 0), and the other
  // samples start where its spheres prove every ray of the pixel clear, so
  // close to the surface that plain steps serve them best. With blocks
  // (frame.options.y, their edge in pixels) a block pass first traces one
  // ray per block from the camera the same way, and the pixel-centre rays
  // start where it proved the whole block clear; out_stats.y is each
  // pixel's share of its block ray's steps, out_stats.w its clear_t.
  // The viewport draws one sample a draw: its first full pass keeps each
  // pixel's clear_t (frame.options.w 1), and its later passes (options.w 2)
  // start their samples there, read from that pass's stats (block_start,
  // by pixel), without tracing the centre again.
  float t_start = 0.0;
  bool centre = frame.options.w < 1.5;
  float block = frame.options.y;
  bool block_pass = frame.options.z > 0.5;
  vec2 corner = pixel;
  float size = 1.0;
  float t0 = 0.0;
  float block_steps = 0.0;
  if (!centre) {
    t_start = texelFetch(block_start, ivec2(pixel), 0).w;
    out_geometry = vec4(1e10, 0.0, 0.0, 0.0);
    out_stats = vec4(0.0, 0.0, 1.0, t_start);
    gl_FragDepth = 1.0;
  }
  else {
    // blocks lie on the whole image's grid, so a tiled render equals an
    // untiled one; a tile's block pass covers the blocks its pixels touch
    vec2 first_block = floor(frame.viewport.zw / max(block, 1.0));
    if (block_pass) {
      corner = (first_block + gl_FragCoord.xy - 0.5) * block;
      size = block;
    }
    else if (block > 0.0) {
      vec2 b = texelFetch(block_start, ivec2(floor(pixel / block) - first_block), 0).xy;
      t0 = b.x;
      block_steps = b.y / (block * block);
    }
  }
#if SDF_FIRST_APART
  int rest = 0;
  if (centre) {
    vec3 centre_color = vec3(0.0);
    float centre_coverage = 0.0;
    t_start = traceSample(corner, size, 0, true, true, t0, transparent, centre_color, centre_coverage);
    if (block_pass) {
      out_color = vec4(t_start, out_stats.x, 0.0, 1.0);
      return;
    }
    out_stats.y = block_steps;
    out_stats.w = t_start;
    if (base == 0) {
      color = centre_color;
      coverage = centre_coverage;
      rest = 1;
    }
  }
  for (int s = rest; s < samples; s++) {
    traceSample(pixel, 1.0, base + s, false, false, t_start, transparent, color, coverage);
  }
#else
  // one inlined copy of the tracer: the centre is the loop's iteration -1
  for (int s = centre ? -1 : 0; s < samples; s++) {
    bool at_centre = s < 0;
    vec3 sample_color = vec3(0.0);
    float sample_coverage = 0.0;
    float t = traceSample(at_centre ? corner : pixel, at_centre ? size : 1.0, at_centre ? 0 : base + s, at_centre,
                          at_centre, at_centre ? t0 : t_start, transparent, sample_color, sample_coverage);
    if (at_centre) {
      t_start = t;
      if (block_pass) {
        out_color = vec4(t_start, out_stats.x, 0.0, 1.0);
        return;
      }
      out_stats.y = block_steps;
      out_stats.w = t_start;
      if (base != 0) {
        continue;  // the centre's colour counts in the draw that holds sample 0
      }
      s = 0;  // the centre is sample 0: the loop goes on at sample 1
    }
    color += sample_color;
    coverage += sample_coverage;
  }
#endif
#elif SDF_FIRST_APART
  int rest = 0;
  if (base == 0) {
    traceSample(pixel, 1.0, 0, true, true, 0.0, transparent, color, coverage);
    rest = 1;
  }
  for (int s = rest; s < samples; s++) {
    traceSample(pixel, 1.0, base + s, false, true, 0.0, transparent, color, coverage);
  }
#else
  // one inlined copy of the tracer: algebraic steps are large to compile twice
  for (int s = 0; s < samples; s++) {
    traceSample(pixel, 1.0, base + s, base + s == 0, true, 0.0, transparent, color, coverage);
  }
#endif
  float alpha = transparent ? coverage / float(samples) : 1.0;
  out_color = vec4(color / float(samples), alpha);
}
