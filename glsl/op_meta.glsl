// SPDX-License-Identifier: GPL-3.0-or-later
// Meta-surface blend (the paper's Figure 2b): operands summed as fields,
// metaball style, with Blinn's exponential kernel ("A Generalization of
// Algebraic Surface Drawing", 1982) exp(-d / r) of each operand's distance d
// and field radius r > 0; the surface is where the sum reaches 1, in
// distance units f = -r log(sum_i exp(-d_i / r)). This binary form folds
// exactly into the n-ary sum, left to right, and keeps exp() from underflowing.
// Its gradient is a convex combination of the operands' (weights
// exp(-d_i / r) / sum), so it is 1-Lipschitz where they are, and a
// 1-Lipschitz function never exceeds the distance to its zero set: it stays a
// safe bound. It lies at most r log 2 below min(a, b).
float opMeta(float a, float b, float r)
{
  return min(a, b) - r * log(1.0 + exp(-abs(a - b) / r));
}
