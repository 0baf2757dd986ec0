// SPDX-License-Identifier: GPL-3.0-or-later
// Sphere tracing (Hart 1994; Balint & Valasek 2018, Figure 1). mapRay(p, v)
// returns a lower bound of the distance along v to the surface (map(p), an
// isotropic bound, unless algebraic surfaces step with directional
// estimators), so stepping by it never passes the first intersection. The hit threshold is a fraction of the pixel
// footprint at the current depth, so distant surfaces neither band nor cost
// extra steps. After the hit a few more steps (safe for the same reason, and
// counted) tighten the depth to a hundredth of the threshold, each at most
// the hit tolerance long: cheap on surfaces seen head-on. Where rays graze
// they do not converge, and a secant march with the isotropic field map()
// followed by a bracketed solve finds the near crossing (below, where the
// refinement ends).
// It refines depth after the hit decision and never affects which surface
// is hit; only rays that report depth (refine) pay for it: the jittered
// anti-aliasing samples shade their unrefined hit, within the tolerance.
// Step methods (SDF_STEP_METHOD, a generated constant):
// 0 SPHERE: Hart's step d, the reference.
// 1 RELAXED: over-relaxation, a step of RELAX_OMEGA d (Keinert et al.,
//   "Enhanced Sphere Tracing", 2014).
// 2 ACCELERATED: the step a plane seen at the ray's current slope allows
//   (Balint & Valasek, "Accelerating Sphere Tracing", 2018). With the slope
//   s = (d_prev - d) / last_step, the distance along the ray falls as d - s x,
//   and the next unbounding sphere still touches this one up to a step of
//   2 d / (1 + s); ACCEL_BETA of that margin is taken.
// Both accept a longer step only where the unbounding spheres of its two ends
// overlap (step <= d + d_next), so [t, t + step] holds no root; otherwise the
// plain step d is taken. No method passes the first root.
// A ray that runs out of steps, or reaches max distance, ends on its best
// candidate in screen space (smallest d per pixel footprint, Keinert et al.)
// when that is within CANDIDATE_PIXELS hit tolerances, instead of a hole:
// a floor seen towards the horizon then reaches max distance (its rays
// converge ever slower there) instead of stopping short of it in a band of
// misses. Only the last stretch where d keeps falling counts: a close pass
// the ray then moved away from is a silhouette, and taking it would fatten
// silhouettes.
// Shared start (Amanatides, "Ray tracing with cones", 1984, applied to the
// unbounding spheres): every point of a ray within spread.x + spread.y t of
// this one at parameter t lies inside the union of this ray's empty spheres
// as long as each accepted step satisfies step <= d + d_next - 2 reach(t_next)
// (consecutive spheres, shrunk by the reach, still overlap). clear_t is the
// farthest parameter up to which that held: the pixel's anti-aliasing samples
// start there instead of at the camera. While it holds, the accelerated step
// aims for that overlap (the plane model's 2 d / (1 + s) less twice the
// reach), and a long step that would end it is refused like one whose
// spheres do not overlap, so the shared start lasts until the surface is
// near, where plain steps end it. Against ending it at the first long step
// that missed the reach: 25-45 % fewer field evaluations and 12-33 % less
// frame time in 16-sample bakes of the demo scenes (README "Speed"). It needs
// isotropic bounds (map()), so algebraic programs, whose mapRay() is
// directional, do not use it.
const int REFINE_STEPS = 6;
const int MARCH_STEPS = 48;
const int SOLVE_STEPS = 10;
const int REFINE_GRACE = 8;
const float RELAX_OMEGA = 1.6;
const float ACCEL_BETA = 0.9;
const float MAX_STEP_FACTOR = 8.0;
const float CANDIDATE_PIXELS = 8.0;

struct TraceResult {
  bool hit;
  float t;
  int steps;
  float clear_t;  // rays within the spread are empty of surfaces up to here (from t_start)
};

// How much longer than d the next step may be tried (1: no longer); the
// method is a compile-time constant, so the compiler drops the others. The
// accelerated step aims for spheres that overlap by ``margin`` (0 but where
// a shared start is tracked: below).
float stepFactor(float d, float d_prev, float last, float margin)
{
  if (SDF_STEP_METHOD == 1) {
    return RELAX_OMEGA;
  }
  if (SDF_STEP_METHOD == 2 && last > 0.0) {
    float s = clamp((d_prev - d) / last, -0.8, 0.99);
    float reach = (2.0 * d - margin) / (1.0 + s);
    return clamp(1.0 + ACCEL_BETA * (reach / max(d, 1e-30) - 1.0), 1.0, MAX_STEP_FACTOR);
  }
  return 1.0;
}

// How far a ray within ``spread`` of this one may be at parameter t, with a
// margin for float32 rounding of the positions.
float spreadReach(vec2 spread, vec3 ro, float t)
{
  return 1.001 * (spread.x + spread.y * t) + 1e-6 * (length(ro) + t);
}

// Where the rays of the spread leave the empty sphere of radius d at
// parameter t, shrunk by their reach: the clear part one sphere proves on its
// own (never before t).
float shrunkEnd(vec2 spread, vec3 ro, float t, float d)
{
  return t + max(d - spreadReach(spread, ro, t + d), 0.0);
}

// Trace from parameter t_start; long_steps false takes plain steps whatever
// the method; spread.x < 0 tracks no shared start.
TraceResult sphereTraceFrom(vec3 ro, vec3 rd, bool refine, bool long_steps, float t_start, vec2 spread)
{
  // A compiler inlines the field at every call, so the number of calls, not
  // of evaluations, sets the compile time: one loop calls mapRay() once an
  // iteration for the whole trace (its first iteration samples the start,
  // phase 1 refines a hit), and the grazing march below calls map() once.
  int max_steps = max(int(frame.trace.x), 1);
  float threshold = frame.trace.y;
  float depth0 = cameraDepth(ro);
  // max distance counts from the camera plane: orthographic viewports start
  // rays on a near plane far behind the view point
  float max_t = frame.trace.z - min(depth0, 0.0);
  float depth_rate = -dot(mat3(frame.world_to_cam) * rd, vec3(0.0, 0.0, 1.0));
  TraceResult r = TraceResult(false, t_start, 0, t_start);
  float d = 0.0;
  float d_prev = 0.0;
  float last = 0.0;
  float best_t = t_start;
  bool clear = false;
  float best_err = 1e30;
  bool relax = long_steps;
  bool keep_relaxing = long_steps;
  bool started = false;
  bool ended = false;  // a step passed max distance: the trace ends at the next iteration
  // the refinement (phase 1) continues the same loop from the hit's own
  // sample (d at r.t), with the method's steps and the same overlap test;
  // a refused long step is retried plain on the next iteration, as in the
  // trace
  int phase = 0;
  bool converged = false;
  bool retry = false;
  int taken = 0;
  int refined = 0;
  // the budget ends the trace by iteration max_steps; the refinement takes
  // at most 2 REFINE_STEPS more
  for (int i = 0; i < max_steps + 2 + 2 * REFINE_STEPS; i++) {
    float step = 0.0;
    if (phase == 0 && started) {
      float tol = threshold * pixelFootprint(depth0 + depth_rate * r.t);
      bool done = ended;
      if (!done && d < tol) {
        r.hit = true;
        done = true;
      }
      if (!done) {
        if (d > d_prev) {
          best_err = 1e30;  // moving away: an earlier close pass is a silhouette, not a surface being reached
        }
        else if (d < best_err * tol) {
          best_err = d / tol;
          best_t = r.t;
        }
        // the budget, or nothing within reach: the plain step alone passes max distance
        done = r.steps >= max_steps || r.t + d > max_t;
      }
      if (done) {
        if (clear) {
          r.clear_t = shrunkEnd(spread, ro, r.t, d);  // max distance, the budget or a hit ended it
          clear = false;
        }
        if (!r.hit && best_err < CANDIDATE_PIXELS) {
          r.hit = true;
          r.t = best_t;
          d = best_err * threshold * pixelFootprint(depth0 + depth_rate * best_t);
        }
        if (!(r.hit && refine)) {
          break;
        }
        phase = 1;
      }
      else {
        step = d;
#if SDF_LONG_STEPS
        if (relax) {
          // while the rays of the spread are clear, the step leaves room for them
          // (their reach is taken where a step of 2 d would end, no nearer)
          step = d * stepFactor(d, d_prev, last, clear ? 2.0 * spreadReach(spread, ro, r.t + 2.0 * d) : 0.0);
        }
#endif
      }
    }
    if (phase == 1) {
      float tol = threshold * pixelFootprint(depth0 + depth_rate * r.t);
      if (refined >= 2 * REFINE_STEPS || taken >= REFINE_STEPS) {
        break;
      }
      if (!retry && d < 0.01 * tol) {
        converged = true;
        break;
      }
      if (!retry && d > tol) {
        // a refinement never ends farther than the hit tolerance: a ray
        // grazing a silhouette has passed its closest approach (a long step
        // there once ended 3 tolerances off), or a directional step's
        // rounding put it past the root; it goes back to its last sample
        // within the tolerance
        if (taken > 0) {
          r.t -= last;
          d = d_prev;
        }
        converged = true;
        break;
      }
      step = (relax && !retry) ? d * stepFactor(d, d_prev, last, 0.0) : d;
      refined++;
    }
    // one evaluation an iteration, accepted or not: a refused long step is
    // retried as a plain one on the next iteration, so SIMD lanes that
    // refuse never make the others wait for a second evaluation
    float d_next = mapRay(ro + rd * (r.t + step), rd);
    r.steps++;
    if (!started) {
      // the field at the start; the caller knows the rays within the spread
      // clear up to t_start (the camera, or a block ray's clear_t), and the
      // chain continues from there
      started = true;
      d = d_next;
      d_prev = d_next;
      clear = spread.x >= 0.0 && d > spreadReach(spread, ro, t_start);
      continue;
    }
    if (phase == 1) {
#if SDF_LONG_STEPS
      if (!retry && step > d && step > d + d_next) {
        relax = SDF_STEP_METHOD != 1;
        retry = true;
        continue;
      }
#endif
      retry = false;
      d_prev = d;
      d = d_next;
      last = step;
      r.t += step;
      taken++;
      continue;
    }
    // how far the step's two unbounding spheres overlap, and how far they
    // must while the rays of the spread are clear
    float overlap = d + d_next - step;
    float chain = clear ? 2.0 * spreadReach(spread, ro, r.t + step) : 0.0;
#if SDF_LONG_STEPS
    if (long_steps && step > d && overlap < chain) {
      // RELAXED stays plain after its first refusal (Keinert et al.); the
      // accelerated step adapts to the slope it measures next. A long step
      // that would end the shared start is retried plain as well
      relax = false;
      keep_relaxing = keep_relaxing && (SDF_STEP_METHOD != 1 || overlap >= 0.0);
      continue;
    }
    relax = keep_relaxing;
#endif
    if (clear && overlap < chain) {
      clear = false;
      r.clear_t = shrunkEnd(spread, ro, r.t, d);
    }
    else if (clear) {
      r.clear_t = r.t + step;
    }
    d_prev = d;
    d = d_next;
    last = step;
    r.t += step;
    ended = r.t > max_t;
  }
  if (r.hit && refine) {
    if (!converged) {
      // grazing: the bounds shrink geometrically, by the sine of the grazing
      // angle a step, so the surface lies up to d / sin further than the hit
      // (57 hit tolerances at 1 degree). March on with the isotropic field
      // map(), each step aiming just past the root of the line through the
      // last two values (the secant: a plane at the measured slope) and at
      // most 1.5 hit tolerances long, until the field changes sign; then
      // solve for the crossing within that last step (the Illinois variant
      // of regula falsi) and keep its near end. A step lands a twentieth of
      // a tolerance past the predicted root, so it enters the surface the
      // field is approaching unless that is thinner, and no feature 1.5
      // tolerances thick lies between two steps; where the field stops
      // falling (the ray grazes a silhouette and leaves it) the ray keeps
      // its hit. Only rays that report depth (refine) pay for it. One loop
      // holds the three stages (the field at the hit, the march, the solve).
      float tol = threshold * pixelFootprint(depth0 + depth_rate * r.t);
      float slope = (d_prev > d && last > 0.0) ? (d_prev - d) / last : 0.0;
      // the budget bounds the march too, past a small grace: a preview's
      // cheap pass stays cheap
      int allowed = max_steps + REFINE_GRACE;
      int stage = 0;  // 0: the field at the hit, 1: marching, 2: solving
      int marched = 0;
      int solved = 0;
      float x = 0.0;
      float fx = 0.0;
      float step = 0.0;
      float lo = 0.0;
      float f_lo = 0.0;
      float hi = 0.0;
      float f_hi = 0.0;
      int side = 0;
      for (int k = 0; k < 1 + MARCH_STEPS + SOLVE_STEPS; k++) {
        float at = 0.0;
        if (stage == 1) {
          step = min(1.5 * tol, fx / slope + 0.05 * tol);
          at = x + step;
        }
        else if (stage == 2) {
          at = clamp(lo + (hi - lo) * f_lo / (f_lo - f_hi), lo + 0.01 * (hi - lo), hi - 0.01 * (hi - lo));
        }
        float f = map(ro + rd * (r.t + at));
        r.steps++;
        if (stage == 0) {
          if (!(f > 0.0 && slope > 0.0)) {
            break;
          }
          fx = f;
          stage = 1;
        }
        else if (stage == 1) {
          marched++;
          if (f <= 0.0) {
            lo = x;
            f_lo = fx;
            hi = at;
            f_hi = f;
            stage = 2;
          }
          else {
            slope = (fx - f) / step;
            x = at;
            fx = f;
          }
        }
        else {
          solved++;
          if (f > 0.0) {
            lo = at;
            f_lo = f;
            f_hi *= side == 1 ? 0.5 : 1.0;  // Illinois: the end kept twice has its value halved
            side = 1;
          }
          else {
            hi = at;
            f_hi = f;
            f_lo *= side == -1 ? 0.5 : 1.0;
            side = -1;
          }
        }
        if (stage == 1 && !(marched < MARCH_STEPS && slope > 0.0 && r.steps < allowed)) {
          break;  // no crossing within the march: the hit stays
        }
        if (stage == 2 && !(solved < SOLVE_STEPS && hi - lo > 1e-6 * (r.t + hi) && r.steps < allowed)) {
          break;
        }
      }
      if (stage == 2) {
        // a hundred-thousandth of the distance short: the field is float32's,
        // whose surface lies within a few millionths of it of the exact one
        r.t += max(lo - 1e-5 * (r.t + lo), 0.0);
      }
    }
  }
  return r;
}

TraceResult sphereTrace(vec3 ro, vec3 rd, bool refine)
{
  return sphereTraceFrom(ro, rd, refine, true, 0.0, vec2(-1.0));
}
