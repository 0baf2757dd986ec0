# SPDX-License-Identifier: GPL-3.0-or-later
"""Planted bugs for ``./sdf mutate planted``: one edit each, the kind of
mistake a change to the tracer, the shaders or the glue could make. Each must
make ``./sdf test`` fail. ``first`` names the test files to run first (only
to fail sooner; the whole suite runs either way).

Add one whenever a bug slips past the suite, next to the test that now
catches it.
"""
from __future__ import annotations

from typing import NamedTuple


class Mutation(NamedTuple):
    id: str
    path: str
    old: str
    new: str
    first: tuple[str, ...] = ()


M = Mutation
MUTATIONS = [
    # distance functions and operations
    M("box-ignores-rounding", "glsl/sd_box.glsl",
      "min(max(q.x, max(q.y, q.z)), 0.0) - r;", "min(max(q.x, max(q.y, q.z)), 0.0);", ("test_primitives.py",)),
    M("torus-radii-swapped", "glsl/sd_torus.glsl", "vec2(length(p.xy) - R, p.z);\n  return length(q) - r;",
      "vec2(length(p.xy) - r, p.z);\n  return length(q) - R;", ("test_primitives.py",)),
    M("cylinder-full-height-as-half", "glsl/sd_cylinder.glsl", "vec2(r, 0.5 * h)", "vec2(r, h)", ("test_primitives.py",)),
    M("capsule-caps-outside", "glsl/sd_capsule.glsl", "max(0.5 * h - r, 0.0)", "max(0.5 * h, 0.0)",
      ("test_primitives.py",)),
    M("sphere-squared-distance", "glsl/sd_sphere.glsl", "return length(p) - r;", "return dot(p, p) - r * r;",
      ("test_primitives.py",)),
    M("difference-signs-swapped", "glsl/op_boolean.glsl", "return max(a, -b);", "return max(-a, b);",
      ("test_operations.py",)),
    M("smooth-union-too-deep", "glsl/op_smooth.glsl", "h * h * k * 0.25", "h * h * k * 0.5",
      ("test_operations.py",)),
    M("smooth-intersection-hard-max", "glsl/op_smooth.glsl", "return -opSmoothUnion(-a, -b, k);",
      "return max(a, b) + 0.05 * k;", ("test_operations.py",)),
    M("transform-rows-swapped", "glsl/op_transform.glsl", "dot(r1, h), dot(r2, h)", "dot(r2, h), dot(r1, h)",
      ("test_primitives.py",)),
    M("difference-only-two-operands", "addon/core/codegen.py", "        for d in operands[1:]:\n            acc = self.var(f\"{fn}(",
      "        for d in operands[1:2]:\n            acc = self.var(f\"{fn}(", ("test_operations.py",)),
    M("no-sigma-scale", "addon/core/codegen.py", 'return self.var(f"{expr} * scene.v[{base + 4}].x")',
      'return self.var(f"{expr}")', ("test_primitives.py",)),
    # camera and tracer
    M("camera-y-flipped", "glsl/camera_ray.glsl", "vec2 ndc = 2.0 * pixel / frame.viewport.xy - 1.0;",
      "vec2 ndc = 2.0 * pixel / frame.viewport.xy - 1.0;\n  ndc.y = -ndc.y;", ("test_output.py",)),
    M("footprint-ignores-depth", "glsl/camera_ray.glsl", "frame.pixel.x + frame.pixel.y * max(depth, 0.0)",
      "frame.pixel.x + frame.pixel.y", ("test_settings.py",)),
    M("hit-threshold-four-times", "glsl/sphere_trace.glsl",
      "if (d < threshold * pixelFootprint(depth0 + depth_rate * r.t)) {",
      "if (d < 4.0 * threshold * pixelFootprint(depth0 + depth_rate * r.t)) {", ("test_settings.py", "test_accuracy.py")),
    M("no-refinement", "glsl/sphere_trace.glsl", "const int REFINE_STEPS = 6;", "const int REFINE_STEPS = 0;",
      ("test_accuracy.py",)),
    M("extrapolation-unchecked", "glsl/sphere_trace.glsl", "if (abs(map(ro + rd * (r.t + s))) < d) {",
      "if (true) {", ("test_accuracy.py", "test_algebraic_suite.py")),
    M("max-distance-ignored", "glsl/sphere_trace.glsl", "float max_t = frame.trace.z - min(depth0, 0.0);",
      "float max_t = 1e30;", ("test_settings.py",)),
    M("refinement-overshoots", "glsl/sphere_trace.glsl", "      r.t += d;\n    }\n    if (!converged) {",
      "      r.t += 1.5 * d;\n    }\n    if (!converged) {", ("test_accuracy.py",)),
    M("normal-stencil-sign", "glsl/normal_tetrahedron.glsl", "k.yxy * map(p + e * k.yxy)", "k.yxy * map(p - e * k.yxy)",
      ("test_accuracy.py",)),
    # shading
    M("ambient-ignores-normal", "glsl/shading_default.glsl", "0.5 + 0.5 * n.z);", "0.5);", ("test_shading.py",)),
    M("sun-from-below", "glsl/shading_default.glsl", "vec3 l = frame.sun_dir.xyz;", "vec3 l = -frame.sun_dir.xyz;",
      ("test_shading.py",)),
    M("shadow-always-lit", "glsl/shadow_soft.glsl", "      return 0.0;\n    }\n    lit = min(",
      "      return 1.0;\n    }\n    lit = min(", ("test_shading.py",)),
    M("highlight-ignores-shadow", "glsl/shading_default.glsl", "step(0.0, dot(n, l)) * lit;", "step(0.0, dot(n, l));",
      ("test_shading.py",)),
    M("sun-colour-ignored", "addon/blender/read_scene.py",
      "look.sun_color = tuple(float(c) * float(sun.data.energy) for c in sun.data.color)",
      "look.sun_color = tuple(float(c) * float(sun.data.energy) for c in (1.0, 1.0, 1.0))", ("test_shading.py",)),
    # sampling, alpha, composite
    M("samples-not-mirrored", "glsl/main_trace.glsl", "((index & 1) == 1 ? o : -o)", "o", ("test_viewport.py",)),
    M("alpha-always-opaque", "glsl/main_trace.glsl", "float alpha = transparent ? coverage / float(samples) : 1.0;",
      "float alpha = 1.0;", ("test_output.py",)),
    M("composite-srgb-twice", "glsl/main_composite.glsl",
      "srgb_target > 0.5 ? clamp(straight, 0.0, 1.0) : linearToSrgb(straight)", "linearToSrgb(straight)",
      ("test_viewport_callback.py",)),
    M("composite-weight-ignored", "glsl/main_composite.glsl", "vec4 c = texture(color_tex, uv) * weight;",
      "vec4 c = texture(color_tex, uv);", ("test_viewport.py",)),
    M("composite-depth-wrong-channel", "glsl/main_composite.glsl", "float depth = texelFetch(depth_tex, texel, 0).z;",
      "float depth = texelFetch(depth_tex, texel, 0).y;", ("test_viewport.py",)),
    # algebraic estimators
    M("bisection-short", "glsl/alg_exact.glsl", "for (int i = 0; i < 24; i++) {", "for (int i = 0; i < 4; i++) {",
      ("test_algebraic_suite.py",)),
    M("root-search-budget-small", "glsl/alg_exact.glsl", "const int ALG_MAX_ITERATIONS = 96;",
      "const int ALG_MAX_ITERATIONS = 12;", ("test_algebraic_suite.py",)),
    M("ball-chord-wrong", "glsl/alg_poly.glsl", "float half_chord = sqrt(k / a);", "float half_chord = sqrt(k) / a;",
      ("test_algebraic_suite.py",)),
    M("taylor-no-relaxation", "glsl/alg_taylor.glsl", "r = (1.0 - lambda) * r + lambda * f0 / max(lip, 1e-30);",
      "r = f0 / max(lip, 1e-30);", ("test_algebraic_suite.py",)),
    M("lipschitz-unsafe-step", "glsl/alg_lipschitz.glsl", "safe = min(r, rr);", "safe = rr;",
      ("test_algebraic_suite.py",)),
    M("kernel-product-truncated", "addon/core/alg_kernels.py", "for m in range(i + 1)) + \";\")",
      "for m in range(i)) + \" + 0.0;\")", ("test_algebraic_suite.py",)),
    # reading the scene
    M("operands-by-reverse-name", "addon/blender/read_scene.py",
      "kids = [n for n in (build(c) for c in sorted(children.get(o.name, []), key=lambda c: c.name))",
      "kids = [n for n in (build(c) for c in sorted(children.get(o.name, []), key=lambda c: c.name, reverse=True))",
      ("test_blender_glue.py",)),
    M("render-hiding-ignored", "addon/blender/read_scene.py", "        return obj.hide_render\n",
      "        return False\n", ("test_blender_glue.py",)),
    M("percentage-ignored", "addon/blender/read_scene.py", "w = max(1, r.resolution_x * r.resolution_percentage // 100)",
      "w = max(1, r.resolution_x)", ("test_blender_glue.py",)),
    M("pixel-aspect-swapped", "addon/blender/read_scene.py",
      "scale_x=scene.render.pixel_aspect_x,\n                                          scale_y=scene.render.pixel_aspect_y",
      "scale_x=scene.render.pixel_aspect_y,\n                                          scale_y=scene.render.pixel_aspect_x",
      ("test_output.py",)),
    # baking and files
    M("samples-ignored", "addon/blender/bake.py", "samples=samples or scene.sdf.samples,", "samples=1,",
      ("test_output.py",)),
    M("normal-channels-swapped", "addon/blender/bake.py", '"N.X": n[..., 0], "N.Y": n[..., 1]',
      '"N.X": n[..., 1], "N.Y": n[..., 0]', ("test_output.py",)),
    M("temp-file-left-behind", "addon/output/image_io.py", "        os.replace(tmp, path)",
      "        import shutil\n        shutil.copyfile(tmp, path)", ("test_cli.py",)),
    M("exposure-inverted", "addon/output/image_io.py", "np.float32(2.0 ** display.exposure)",
      "np.float32(2.0 ** -display.exposure)", ("test_output.py",)),
    M("bake-error-exit-1", "addon/blender/cli.py", "    except BakeError as exc:\n        print(f\"sdf bake: {exc}\", file=sys.stderr)\n        return 2",
      "    except BakeError as exc:\n        print(f\"sdf bake: {exc}\", file=sys.stderr)\n        return 1", ("test_cli.py",)),
    M("tiles-without-origin", "addon/gpu/renderer.py", "data = pack_frame(view, trace, lighting, (x, y), 1, sample)",
      "data = pack_frame(view, trace, lighting, (0, 0), 1, sample)", ("test_render_basics.py",)),
    M("readback-not-flipped", "addon/gpu/renderer.py",
      "color, geom, stats = (np.ascontiguousarray(a[::-1]) for a in out)",
      "color, geom, stats = (np.ascontiguousarray(a) for a in out)", ("test_output.py",)),
    # viewport
    M("viewport-ignores-trace-settings", "addon/blender/overlay.py", "repr(trace), repr(light)])", "repr(light)])",
      ("test_viewport.py",)),
    M("preview-full-steps", "addon/blender/overlay.py", "TraceSettings(min(trace.max_steps, PREVIEW_MAX_STEPS),",
      "TraceSettings(trace.max_steps,", ("test_viewport.py",)),
    M("one-state-for-all-regions", "addon/blender/overlay.py", "    state = state_for(region.as_pointer())",
      "    state = state_for(0)", ("test_viewport_callback.py",)),
    M("load-does-not-reset", "addon/blender/overlay.py", "def _on_load_post(*_args) -> None:\n    reset_states()",
      "def _on_load_post(*_args) -> None:\n    pass", ("test_viewport_lifecycle.py",)),
    M("accumulate-never-cleared", "addon/gpu/progressive.py", "            if first_sample:\n", "            if False:\n",
      ("test_viewport.py",)),
    M("pair-passes-single", "addon/core/progressive.py", "min(2, self.target_samples - self.samples_done)",
      "min(1, self.target_samples - self.samples_done)", ("test_viewport.py",)),
    M("wrap-loses-placement", "addon/blender/operators.py", "                o.matrix_world = world\n", "",
      ("test_ui.py",)),
    M("panel-shows-wrong-field", "addon/blender/ui.py", '        if p == "TORUS":\n            col.prop(s, "minor_radius")',
      '        if p in ("TORUS", "SPHERE"):\n            col.prop(s, "minor_radius")', ("test_ui.py",)),
    M("sun-not-normalised", "addon/core/frame.py", "    sun = sun / max(np.linalg.norm(sun), 1e-12)\n", "",
      ("test_shading.py",)),
]
