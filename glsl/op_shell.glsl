// SPDX-License-Identifier: GPL-3.0-or-later
// Shell (onion): a wall of thickness t centred on the surface, |f| - t / 2.
// Why it stays a bound: |f| is 1-Lipschitz when f is (| |a| - |b| | <= |a - b|),
// so, as for opRound, its value less a constant never exceeds the distance
// to its own zero set.
float opShell(float d, float t)
{
  return abs(d) - 0.5 * t;
}
