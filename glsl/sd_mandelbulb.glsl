// SPDX-License-Identifier: GPL-3.0-or-later
// The power-n Mandelbulb (White and Nylander 2009): z -> z^n + c from z = c,
// with the triplex power (radius to the n-th power, both spherical angles
// times n), at most `iterations` times or until |z| passes `bailout`. Its
// distance is the derivative estimate 0.5 log r r / dr (Quilez, "Mandelbulb",
// cited by Balint & Valasek 2018), with dr the running derivative
// n r^(n-1) dr + 1. In 2D that estimate is the Koebe lower bound of the
// distance to the Mandelbrot set; for the 3D bulb no such theorem exists:
// it is NOT a proven bound. tests/core/test_fractal.py measures how often it
// oversteps (near the fine, disconnected detail of the N-iteration set).
// Far away it would overstep badly (0.5 |c| log |c| grows faster than |c|),
// so beyond the solid's reach it returns the distance to the sphere of that
// radius, which is a safe bound: for n >= 2 an orbit from |c| > 2 only grows
// (|z^n + c| >= |c|^n - |c| > |c|), so the solid lies within min(bailout, 2).
float sdMandelbulb(vec3 c, float power, float iterations, float bailout)
{
  float reach = min(bailout, 2.0);
  float rc = length(c);
  if (rc > reach + 0.25) {
    return rc - reach;
  }
  vec3 z = c;
  float dr = 1.0;
  float r = rc;
  for (int i = 0; i < int(iterations); i++) {
    if (r > bailout) {
      break;
    }
    float theta = acos(clamp(z.z / max(r, 1e-30), -1.0, 1.0)) * power;
    float phi = atan(z.y, z.x) * power;
    float rn1 = pow(r, power - 1.0);
    dr = power * rn1 * dr + 1.0;
    z = rn1 * r * vec3(sin(theta) * cos(phi), sin(theta) * sin(phi), cos(theta)) + c;
    r = length(z);
  }
  r = max(r, 1e-30);
  return 0.5 * log(r) * r / dr;
}
