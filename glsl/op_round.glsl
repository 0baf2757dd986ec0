// SPDX-License-Identifier: GPL-3.0-or-later
// Round: the field less a radius r, which grows the shape by r and rounds
// its convex edges (the offset surface, Hart 1996 section 3.3). Why it stays
// a bound: the fields here are 1-Lipschitz, so for any point y where
// f(y) = r, f(x) - r = f(x) - f(y) <= |x - y|; the result never exceeds the
// distance to its own zero set, and subtracting a constant keeps it
// 1-Lipschitz for whatever is built on it.
float opRound(float d, float r)
{
  return d - r;
}
