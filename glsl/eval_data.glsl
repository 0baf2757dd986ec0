// SPDX-License-Identifier: GPL-3.0-or-later
// The data-driven evaluator: map(p) interprets the scene's tree, encoded as
// postfix instructions in the scene_data texture by addon/core/tree_data.py
// (which documents the layout), so this shader does not change with the
// scene. Every value it combines is one of the sdf*() bounds and the op*()
// operations of the generated programs, so map() is the same safe bound
// (never larger than the true distance), in the same order of operations.
// Culled unions are walked nearest first: a group is skipped only where
// it cannot lower the union, so the value is the unculled one.
const int DATA_NESTING = 4;
const int DATA_DEFER = 32;

float dataPrimitive(int shape, vec3 q, vec4 v)
{
  if (shape == 0) {
    return sdSphere(q, v.x);
  }
  if (shape == 1) {
    return sdBox(q, v.xyz, v.w);
  }
  if (shape == 2) {
    return sdTorus(q, v.x, v.y);
  }
  if (shape == 3) {
    return sdCylinder(q, v.x, v.y);
  }
  if (shape == 4) {
    return sdCapsule(q, v.x, v.y);
  }
  return sdPlane(q);
}

float dataOperation(int fn, float a, float b, float k)
{
  if (fn == 0) {
    return opUnion(a, b);
  }
  if (fn == 1) {
    return opIntersection(a, b);
  }
  if (fn == 2) {
    return opDifference(a, b);
  }
  if (fn == 3) {
    return opSmoothUnion(a, b, k);
  }
  if (fn == 4) {
    return opSmoothIntersection(a, b, k);
  }
  if (fn == 5) {
    return opSmoothDifference(a, b, k);
  }
  return opMeta(a, b, k);
}

// signed distance from p to an axis-aligned box (centre c, half extents e):
// a lower bound of every signed distance to a solid inside the box, inside
// it too (the solid's surface is no farther than the box's); and the
// distance to its farthest point
float dataBoxNear(vec3 p, vec3 c, vec3 e)
{
  vec3 q = abs(p - c) - e;
  return length(max(q, 0.0)) + min(max(q.x, max(q.y, q.z)), 0.0);
}

float dataBoxFar(vec3 p, vec3 c, vec3 e)
{
  return length(abs(p - c) + e);
}

float map(vec3 p)
{
  // the stack below the top as registers s0 (nearest) .. s7: the common
  // push and pop cost a few moves instead of indexed stores
  float s0 = 0.0, s1 = 0.0, s2 = 0.0, s3 = 0.0, s4 = 0.0, s5 = 0.0, s6 = 0.0, s7 = 0.0;
  float top = 1e10;
  // open culled unions: cut (upper bound of the distance), FINISH address,
  // and where their deferred groups start
  float cuts[DATA_NESTING];
  int ends[DATA_NESTING];
  int bases[DATA_NESTING];
  int cp = -1;
  // deferred groups: address and box distance
  int defer_at[DATA_DEFER];
  float defer_near[DATA_DEFER];
  int dp = 0;
  int pc = 0;
  // every jump is forward, RET only ever pops, and the code ends with END
  while (true) {
    vec4 h = dataFetch(pc);
    int op = int(h.x);
    if (op == 1) {
      vec3 q = opTransform(p, dataFetch(pc + 1), dataFetch(pc + 2), dataFetch(pc + 3));
      float d = dataPrimitive(int(h.y), q, dataFetch(pc + 4)) * h.z;
      if (h.w > 0.5) {
        top = min(top, d);
      }
      else {
        s7 = s6; s6 = s5; s5 = s4; s4 = s3; s3 = s2; s2 = s1; s1 = s0; s0 = top;
        top = d;
      }
      pc += 5;
    }
    else if (op == 4) {
      vec3 ca = dataFetch(pc + 1).xyz, ea = dataFetch(pc + 2).xyz;
      vec3 cb = dataFetch(pc + 3).xyz, eb = dataFetch(pc + 4).xyz;
      float near_a = dataBoxNear(p, ca, ea);
      float near_b = dataBoxNear(p, cb, eb);
      int flags = int(h.z);
      if ((flags & 1) != 0) {
        cuts[cp] = min(cuts[cp], dataBoxFar(p, ca, ea));
      }
      if ((flags & 2) != 0) {
        cuts[cp] = min(cuts[cp], dataBoxFar(p, cb, eb));
      }
      bool go_a = near_a <= cuts[cp] && near_a < top;
      bool go_b = near_b <= cuts[cp] && near_b < top;
      if (go_a && go_b) {
        bool b_first = near_b < near_a;
        defer_at[dp] = b_first ? pc + 5 : int(h.y);
        defer_near[dp] = b_first ? near_a : near_b;
        dp++;
        pc = b_first ? int(h.y) : pc + 5;
      }
      else {
        pc = go_a ? pc + 5 : (go_b ? int(h.y) : int(h.w));
      }
    }
    else if (op == 5) {
      if (dp == bases[cp]) {
        pc = ends[cp];
      }
      else {
        dp--;
        if (defer_near[dp] <= cuts[cp] && defer_near[dp] < top) {
          pc = defer_at[dp];
        }
      }
    }
    else if (op == 2) {
      top = h.w > 0.5 ? dataOperation(int(h.y), top, s0, h.z) : dataOperation(int(h.y), s0, top, h.z);
      s0 = s1; s1 = s2; s2 = s3; s3 = s4; s4 = s5; s5 = s6; s6 = s7;
      pc += 1;
    }
    else if (op == 3) {
      s7 = s6; s6 = s5; s5 = s4; s4 = s3; s3 = s2; s2 = s1; s1 = s0; s0 = top;
      top = 1e10;
      cp++;
      cuts[cp] = 1e10;
      ends[cp] = int(h.y);
      bases[cp] = dp;
      pc += 1;
    }
    else if (op == 6) {
      cp--;
      pc += 1;
    }
    else {
      break;
    }
  }
  return top;
}

float mapRay(vec3 p, vec3 v)
{
  return map(p);
}
