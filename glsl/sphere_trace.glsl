// SPDX-License-Identifier: GPL-3.0-or-later
// Sphere tracing (Hart 1994; Balint & Valasek 2018, Figure 1). mapRay(p, v)
// returns a lower bound of the distance along v to the surface (map(p), an
// isotropic bound, unless algebraic surfaces step with directional
// estimators), so stepping by it never passes the first intersection. The hit threshold is a fraction of the pixel
// footprint at the current depth, so distant surfaces neither band nor cost
// extra steps. After the hit a few more steps (safe for the same reason, and
// counted) tighten the depth to a hundredth of the threshold, each at most
// the hit tolerance long: cheap on
// surfaces seen head-on, capped where rays graze. Where they graze, the
// bounds shrink geometrically (by 1 - sin of the grazing angle for a plane),
// so the remaining distance is their geometric series d1 d0 / (d0 - d1); that
// extrapolation is kept only if the isotropic field map() says it lands
// closer to a surface (a directional step would measure to the next root),
// and where it lands past one the crossing is bisected, keeping the near end.
// It refines depth after the hit decision and never affects which surface
// is hit.
const int REFINE_STEPS = 6;
const int BISECT_STEPS = 10;

struct TraceResult {
  bool hit;
  float t;
  int steps;
};

TraceResult sphereTrace(vec3 ro, vec3 rd)
{
  int max_steps = int(frame.trace.x);
  float threshold = frame.trace.y;
  float depth0 = cameraDepth(ro);
  // max distance counts from the camera plane: orthographic viewports start
  // rays on a near plane far behind the view point
  float max_t = frame.trace.z - min(depth0, 0.0);
  float depth_rate = -dot(mat3(frame.world_to_cam) * rd, vec3(0.0, 0.0, 1.0));
  TraceResult r = TraceResult(false, 0.0, 0);
  for (int i = 0; i < max_steps; i++) {
    float d = mapRay(ro + rd * r.t, rd);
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
    float d_prev = 0.0;
    float d = 0.0;
    bool converged = false;
    for (int k = 0; k < REFINE_STEPS; k++) {
      d_prev = d;
      d = mapRay(ro + rd * r.t, rd);
      r.steps++;
      float tol = threshold * pixelFootprint(depth0 + depth_rate * r.t);
      if (d < 0.01 * tol) {
        converged = true;
        break;
      }
      if (d > tol) {
        // a refinement never moves farther than the hit tolerance: a larger
        // directional step means rounding put us past the root
        converged = true;
        break;
      }
      r.t += d;
    }
    if (!converged) {
      d_prev = d;
      d = mapRay(ro + rd * r.t, rd);
      r.steps += 2;
      if (d > 0.0 && d_prev > d) {
        float s = min(d * d_prev / (d_prev - d), 64.0 * d);
        // kept only if the isotropic field says it lands closer to a surface;
        // where it lands past one (the field changes sign), the crossing is
        // bisected and the near end kept: a hit never moves past the surface
        float here = map(ro + rd * r.t);
        float there = map(ro + rd * (r.t + s));
        if (abs(there) < d) {
          if (there * here > 0.0) {
            r.t += s;
          }
          else {
            float lo = 0.0;
            for (int k = 0; k < BISECT_STEPS; k++) {
              float mid = 0.5 * (lo + s);
              if (map(ro + rd * (r.t + mid)) * here > 0.0) {
                lo = mid;
              }
              else {
                s = mid;
              }
            }
            r.t += lo;
          }
        }
      }
    }
  }
  return r;
}
