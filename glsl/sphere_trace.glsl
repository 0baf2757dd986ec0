// SPDX-License-Identifier: GPL-3.0-or-later
// Sphere tracing (Hart 1994; Balint & Valasek 2018, Figure 1). map() returns a
// lower bound of the distance to the surface, so stepping by it never passes
// the first intersection. The hit threshold is a fraction of the pixel
// footprint at the current depth, so distant surfaces neither band nor cost
// extra steps. Two refinement steps after the hit tighten the depth; they are
// safe for the same reason and are counted in the step total.
struct TraceResult {
  bool hit;
  float t;
  int steps;
};

float pixelFootprint(float depth)
{
  return frame.pixel.x + frame.pixel.y * max(depth, 0.0);
}

TraceResult sphereTrace(vec3 ro, vec3 rd)
{
  int max_steps = int(frame.trace.x);
  float threshold = frame.trace.y;
  float max_t = frame.trace.z;
  float depth0 = cameraDepth(ro);
  float depth_rate = -dot(mat3(frame.world_to_cam) * rd, vec3(0.0, 0.0, 1.0));
  TraceResult r = TraceResult(false, 0.0, 0);
  for (int i = 0; i < max_steps; i++) {
    float d = map(ro + rd * r.t);
    r.steps++;
    if (d < threshold * pixelFootprint(depth0 + depth_rate * r.t)) {
      r.hit = true;
      break;
    }
    r.t += d;
    if (r.t > max_t) {
      break;
    }
  }
  if (r.hit) {
    for (int k = 0; k < 2; k++) {
      r.t += max(map(ro + rd * r.t), 0.0);
      r.steps++;
    }
  }
  return r;
}
