# SPDX-License-Identifier: GPL-3.0-or-later
"""The speed anchor of ``./sdf bench perf``: a plain sphere tracer of
tools/bench_scenes/csg5.py written by hand, as a user could write it without
the add-on. One fragment shader with the scene's numbers typed in, Hart's
steps, tetrahedron normals, Lambert shading, all samples in one draw, one
read-back, one EXR. Run: python tools/handwritten_tracer.py OUT.exr [W H SAMPLES]
"""
import math
import sys

import bpy  # noqa: F401  (the gpu module needs it)
import gpu
import numpy as np
from gpu_extras.batch import batch_for_shader

FRAGMENT = """
float box(vec3 p, vec3 b) { vec3 q = abs(p) - b; return length(max(q, 0.0)) + min(max(q.x, max(q.y, q.z)), 0.0); }
float cyl(vec3 p, float r, float h) { vec2 q = vec2(length(p.xy), abs(p.z)) - vec2(r, h);
                                     return length(max(q, 0.0)) + min(max(q.x, q.y), 0.0); }
float scene(vec3 p)
{
  vec3 a = p - vec3(-1.3, 0.0, 0.0);
  float cut = max(box(a, vec3(0.8)), -(length(a) - 1.0));
  vec3 b = p - vec3(1.3, 0.0, 0.0);
  float lens = max(cyl(b, 0.7, 0.8), length(b) - 0.9);
  vec3 c = p - vec3(0.0, 1.6, 0.0);
  float ring = length(vec2(length(c.xy) - 1.0, c.z)) - 0.25;
  return min(min(cut, lens), ring);
}
vec3 normal(vec3 p, float e)
{
  const vec2 k = vec2(1.0, -1.0);
  return normalize(k.xyy * scene(p + k.xyy * e) + k.yyx * scene(p + k.yyx * e) +
                   k.yxy * scene(p + k.yxy * e) + k.xxx * scene(p + k.xxx * e));
}
void main()
{
  vec3 col = vec3(0.0);
  for (int s = 0; s < SAMPLES; s++) {
    vec2 jitter = s == 0 ? vec2(0.5) : fract(vec2(0.5) + float(s) * vec2(0.7548776662466927, 0.5698402909980532));
    vec2 ndc = 2.0 * (gl_FragCoord.xy - 0.5 + jitter) / vec2(WIDTH, HEIGHT) - 1.0;
    vec3 rd = normalize(FORWARD + ndc.x * TAN_X * RIGHT + ndc.y * TAN_Y * UP);
    float t = 0.0;
    bool hit = false;
    for (int i = 0; i < 256; i++) {
      float d = scene(EYE + rd * t);
      if (d < 0.25 * PIXEL * t) { hit = true; break; }
      t += d;
      if (t > 1000.0) break;
    }
    if (hit) {
      vec3 p = EYE + rd * t;
      vec3 n = normal(p, 0.05 * PIXEL * t);
      col += vec3(0.72, 0.70, 0.66) * (max(dot(n, SUN), 0.0) * 0.89 + 0.2);
    } else {
      col += mix(vec3(0.75, 0.8, 0.86), vec3(0.32, 0.45, 0.7), sqrt(clamp(rd.z, 0.0, 1.0)));
    }
  }
  out_color = vec4(col / float(SAMPLES), 1.0);
}
"""


def build(width: int, height: int, samples: int):
    """The shader, its full-screen batch, and a float target of the frame
    with its texture (both must be kept alive)."""
    theta = 1.1659  # the camera of csg5.py: at (0, -7, 3), rotated about x
    forward = (0.0, math.sin(theta), -math.cos(theta))
    up = (0.0, math.cos(theta), math.sin(theta))
    tan_x = 18.0 / 50.0  # 36 mm sensor, 50 mm lens, horizontal fit
    tan_y = tan_x * height / width
    sun = np.array([0.45, -0.35, 0.82])
    sun /= np.linalg.norm(sun)
    consts = {"WIDTH": f"{width:.1f}", "HEIGHT": f"{height:.1f}", "SAMPLES": str(samples),
              "EYE": "vec3(0.0, -7.0, 3.0)", "FORWARD": "vec3({}, {}, {})".format(*forward),
              "RIGHT": "vec3(1.0, 0.0, 0.0)", "UP": "vec3({}, {}, {})".format(*up), "TAN_X": repr(tan_x),
              "TAN_Y": repr(tan_y), "PIXEL": repr(2.0 * tan_x / width), "SUN": "vec3({}, {}, {})".format(*sun)}
    info = gpu.types.GPUShaderCreateInfo()
    info.vertex_in(0, "VEC2", "pos")
    info.fragment_out(0, "VEC4", "out_color")
    info.vertex_source("void main() { gl_Position = vec4(pos, 0.0, 1.0); }")
    info.fragment_source("".join(f"#define {k} {v}\n" for k, v in consts.items()) + FRAGMENT)
    shader = gpu.shader.create_from_info(info)
    batch = batch_for_shader(shader, "TRIS", {"pos": ((-1, -1), (3, -1), (-1, 3))})
    tex = gpu.types.GPUTexture((width, height), format="RGBA32F")
    return shader, batch, gpu.types.GPUFrameBuffer(color_slots=(tex,)), tex  # the framebuffer does not keep tex


def draw(shader, batch, fb, tex, width: int, height: int) -> np.ndarray:
    """One draw of every sample and one read-back: RGBA rows top to bottom."""
    with fb.bind():
        gpu.state.viewport_set(0, 0, width, height)
        shader.bind()
        batch.draw(shader)
        buf = fb.read_color(0, 0, width, height, 4, 0, "FLOAT")
    a = np.asarray(buf)  # C-ordered rows behind a Fortran-strided view (see addon/gpu/readback.py)
    return np.ascontiguousarray(a.T.reshape(height, width, 4)[::-1], dtype=np.float32)


def main(out: str, width: int = 1920, height: int = 1080, samples: int = 16) -> None:
    pixels = draw(*build(width, height, samples), width, height)
    import OpenImageIO as oiio
    spec = oiio.ImageSpec(width, height, 4, oiio.FLOAT)
    image = oiio.ImageOutput.create(out)
    image.open(out, spec)
    image.write_image(np.ascontiguousarray(pixels))
    image.close()


if __name__ == "__main__":
    import os
    sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "addon", "gpu"))
    args = sys.argv[1:]
    from context import ensure_gpu  # the headless GL start-up, nothing else of the add-on
    ensure_gpu()
    main(args[0], *(int(a) for a in args[1:4]))
    sys.stdout.flush()
    os._exit(0)
