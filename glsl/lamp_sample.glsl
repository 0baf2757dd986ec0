// SPDX-License-Identifier: GPL-3.0-or-later
// One sample of lamp i's light at a shaded point p, in Cycles' units
// (the Lamp of addon/core/frame; README "Lamps, World and materials"): the
// direction l towards the sampled point of the lamp, the distance t to it
// (1e30 for a Sun), and the weight w, the sample's radiance over its
// density, such that the point reflects w * bsdf(l) n.l. Each shaded
// sample draws its own point of the lamp (u, stratified over a pixel's
// samples: glsl/sampling.glsl), so a lamp with an area lights and shadows
// as the sampled lamp does, converging as samples accumulate:
// - Sun: a direction uniform in the solid angle of the cone its Angle
//   spans around its axis, as Cycles samples it; w the irradiance. Its
//   shadow ray aims there too, so the penumbra is the disc's visible share
//   in the limit of samples.
// - Point and Spot of radius 0: w = I / t^2 (intensity I = power / 4 pi).
// - Radius R > 0, Soft Falloff on (Blender's default): a disk of radius R
//   facing p, of radiance I / (pi R^2), sampled uniformly by area:
//   w = I cos / t^2, the cosine at the disk.
// - Soft Falloff off: a sphere of that radiance, sampled uniformly in the
//   solid angle of the cap p sees: w = (I / pi R^2) * 2 pi (1 - cos theta_max).
// - Spot: times smoothstep((cos phi - cos(size / 2)) / ((1 - cos(size / 2))
//   blend)), phi measured after the lamp's inverse transform (a scaled spot
//   is elliptic).
// - Rectangle: one-sided, of radiance L, sampled uniformly in its solid
//   angle S (Urena, Fajardo and King 2013, "An Area-Preserving
//   Parametrization for Spherical Rectangles"): w = L S; far away (where
//   the spherical form loses precision), by area.
// - Ellipse and disk: sampled uniformly by area: w = L A cos / t^2.
// - Area lamps with Spread below 180 degrees: times k max(tan s - tan a, 0),
//   a the angle from the lamp's normal, s half the spread, k keeping the
//   lamp's power.
struct LampSample {
  vec3 l;
  float t;
  vec3 w;
};

const float LAMP_PI = 3.141592653589793;

LampSample lampNone()
{
  return LampSample(vec3(0.0, 0.0, 1.0), 0.0, vec3(0.0));
}

// A point of the disk of radius r around c, facing along the unit axis (u uniform in [0, 1)^2).
vec3 lampDiskPoint(vec3 c, vec3 axis, float r, vec2 u)
{
  vec3 a, b;
  orthonormalBasis(axis, a, b);
  float rho = r * sqrt(u.x);
  float phi = 2.0 * LAMP_PI * u.y;
  return c + rho * (cos(phi) * a + sin(phi) * b);
}

#if SDF_LAMP_SPOT
float lampSpotAttenuation(int i, vec3 from_lamp)
{
  vec3 local = vec3(dot(frame.lamp_u[i].xyz, from_lamp), dot(frame.lamp_v[i].xyz, from_lamp),
                    dot(frame.lamp_n[i].xyz, from_lamp));
  float x = -normalize(local).z - frame.lamp_u[i].w;
  if (x <= 0.0) {
    return 0.0;
  }
  float smooth_ = frame.lamp_v[i].w;
  if (smooth_ <= 0.0) {
    return 1.0;
  }
  float s = clamp(x * smooth_, 0.0, 1.0);
  return s * s * (3.0 - 2.0 * s);
}
#endif

#if SDF_LAMP_POINT
// Point and spot lamps: the emitter (a point, disk or sphere) sampled.
LampSample lampPointSample(int i, vec3 p, vec3 n, vec2 u)
{
  vec3 c = frame.lamp_pos[i].xyz;
  vec3 I = frame.lamp_emit[i].rgb;
  float R = frame.lamp_emit[i].w;
  vec3 to = c - p;
  float d = length(to);
  LampSample s = lampNone();
  if (R <= 0.0) {
    s.t = d;
    s.l = to / max(d, 1e-30);
    s.w = I / max(d * d, 1e-30);
    return s;
  }
#if SDF_LAMP_SPHERE
  if (int(frame.lamp_n[i].w) / 2 % 2 == 1) {
    vec3 L = I / (LAMP_PI * R * R);
    if (d <= R) {  // inside the sphere: light from every direction above the surface
      vec3 a, b;
      orthonormalBasis(n, a, b);
      float r = sqrt(u.x);
      float phi = 2.0 * LAMP_PI * u.y;
      s.l = normalize(r * cos(phi) * a + r * sin(phi) * b + sqrt(max(1.0 - u.x, 0.0)) * n);
      s.t = 0.0;
      s.w = L * LAMP_PI / max(dot(n, s.l), 1e-4);
      return s;
    }
    float cos_max = sqrt(max(1.0 - R * R / (d * d), 0.0));
    float ct = 1.0 - u.x * (1.0 - cos_max);
    float st = sqrt(max(1.0 - ct * ct, 0.0));
    float phi = 2.0 * LAMP_PI * u.y;
    vec3 axis = to / d;
    vec3 a, b;
    orthonormalBasis(axis, a, b);
    s.l = normalize(ct * axis + st * (cos(phi) * a + sin(phi) * b));
    s.t = d * ct - sqrt(max(R * R - d * d * st * st, 0.0));  // the law of cosines: the sphere's near side
    s.w = L * (2.0 * LAMP_PI * (1.0 - cos_max));
    return s;
  }
#endif
  vec3 facing = -to / max(d, 1e-30);
  vec3 q = lampDiskPoint(c, facing, R, u);
  vec3 dq = q - p;
  s.t = length(dq);
  s.l = dq / max(s.t, 1e-30);
  s.w = I * max(dot(facing, -s.l), 0.0) / max(s.t * s.t, 1e-30);
  return s;
}
#endif

#if SDF_LAMP_RECT || SDF_LAMP_ELLIPSE
// The spread's emission factor at the angle whose cosine is ct.
float lampSpread(int i, float ct)
{
  float k = frame.lamp_u[i].w;
  if (k <= 0.0) {
    return 1.0;
  }
  float ta = sqrt(max(1.0 - ct * ct, 0.0)) / max(ct, 1e-6);
  return k * max(frame.lamp_v[i].w - ta, 0.0);
}

// By area: a point q of the emitter with its area A.
LampSample lampAreaPoint(int i, vec3 p, vec3 q, float area)
{
  vec3 nl = frame.lamp_n[i].xyz;
  vec3 dq = q - p;
  LampSample s = lampNone();
  s.t = length(dq);
  s.l = dq / max(s.t, 1e-30);
  float ct = dot(nl, -s.l);
  if (ct <= 0.0) {
    return lampNone();
  }
  s.w = frame.lamp_emit[i].rgb * (area * ct / max(s.t * s.t, 1e-30)) * lampSpread(i, ct);
  return s;
}
#endif

#if SDF_LAMP_RECT
LampSample lampRectSample(int i, vec3 p, vec2 u)
{
  vec3 c = frame.lamp_pos[i].xyz;
  vec3 hu = frame.lamp_u[i].xyz;
  vec3 hv = frame.lamp_v[i].xyz;
  vec3 nl = frame.lamp_n[i].xyz;
  if (dot(p - c, nl) <= 0.0) {
    return lampNone();  // behind the emitting face
  }
  float eu = 2.0 * length(hu);
  float ev = 2.0 * length(hv);
  float dist = length(c - p);
  if (eu + ev < 0.05 * dist || eu * ev <= 0.0) {
    return lampAreaPoint(i, p, c + (2.0 * u.x - 1.0) * hu + (2.0 * u.y - 1.0) * hv, eu * ev);
  }
  // the spherical rectangle of the rectangle seen from p (Urena et al. 2013)
  vec3 x = hu / (0.5 * eu);
  vec3 y = hv / (0.5 * ev);
  vec3 z = cross(x, y);
  vec3 dd = c - hu - hv - p;
  float x0 = dot(dd, x);
  float y0 = dot(dd, y);
  float z0 = dot(dd, z);
  if (z0 > 0.0) {
    z0 = -z0;
    z = -z;
  }
  float x1 = x0 + eu;
  float y1 = y0 + ev;
  vec3 v00 = vec3(x0, y0, z0);
  vec3 v01 = vec3(x0, y1, z0);
  vec3 v10 = vec3(x1, y0, z0);
  vec3 v11 = vec3(x1, y1, z0);
  vec3 n0 = normalize(cross(v00, v10));
  vec3 n1 = normalize(cross(v10, v11));
  vec3 n2 = normalize(cross(v11, v01));
  vec3 n3 = normalize(cross(v01, v00));
  float g0 = acos(clamp(-dot(n0, n1), -1.0, 1.0));
  float g1 = acos(clamp(-dot(n1, n2), -1.0, 1.0));
  float g2 = acos(clamp(-dot(n2, n3), -1.0, 1.0));
  float g3 = acos(clamp(-dot(n3, n0), -1.0, 1.0));
  float b0 = n0.z;
  float b1 = n2.z;
  float k = 2.0 * LAMP_PI - g2 - g3;
  float S = g0 + g1 - k;
  if (S <= 1e-6) {
    return lampAreaPoint(i, p, c + (2.0 * u.x - 1.0) * hu + (2.0 * u.y - 1.0) * hv, eu * ev);
  }
  float au = u.x * S + k;
  float fu = (cos(au) * b0 - b1) / sin(au);
  float cu = clamp((fu > 0.0 ? 1.0 : -1.0) / sqrt(fu * fu + b0 * b0), -1.0, 1.0);
  float xu = clamp(-(cu * z0) / max(sqrt(1.0 - cu * cu), 1e-7), x0, x1);
  float dx = sqrt(xu * xu + z0 * z0);
  float h0 = y0 / sqrt(dx * dx + y0 * y0);
  float h1 = y1 / sqrt(dx * dx + y1 * y1);
  float hv2 = h0 + u.y * (h1 - h0);
  float yv = hv2 * hv2 < 1.0 - 1e-6 ? hv2 * dx / sqrt(1.0 - hv2 * hv2) : y1;
  vec3 q = p + xu * x + yv * y + z0 * z;
  LampSample s = lampNone();
  vec3 dq = q - p;
  s.t = length(dq);
  s.l = dq / max(s.t, 1e-30);
  s.w = frame.lamp_emit[i].rgb * S * lampSpread(i, dot(nl, -s.l));
  return s;
}
#endif

#if SDF_LAMP_ELLIPSE
LampSample lampEllipseSample(int i, vec3 p, vec2 u)
{
  vec3 c = frame.lamp_pos[i].xyz;
  vec3 hu = frame.lamp_u[i].xyz;
  vec3 hv = frame.lamp_v[i].xyz;
  if (dot(p - c, frame.lamp_n[i].xyz) <= 0.0) {
    return lampNone();
  }
  float rho = sqrt(u.x);
  float phi = 2.0 * LAMP_PI * u.y;
  vec3 q = c + rho * (cos(phi) * hu + sin(phi) * hv);
  return lampAreaPoint(i, p, q, LAMP_PI * length(hu) * length(hv));
}
#endif

LampSample lampSample(int i, vec3 p, vec3 n, vec2 u)
{
  int kind = int(frame.lamp_pos[i].w);
#if SDF_LAMP_SUN
  if (kind == 0) {
    vec3 l = frame.lamp_pos[i].xyz;
    float k = u.x * frame.lamp_emit[i].w;  // 1 - cos of the angle from the axis
    if (k > 0.0) {
      vec3 a, b;
      orthonormalBasis(l, a, b);
      float phi = 2.0 * LAMP_PI * u.y;
      l = normalize((1.0 - k) * l + sqrt(k * (2.0 - k)) * (cos(phi) * a + sin(phi) * b));
    }
    return LampSample(l, 1e30, frame.lamp_emit[i].rgb);
  }
#endif
#if SDF_LAMP_POINT
  if (kind == 1 || kind == 2) {
    LampSample s = lampPointSample(i, p, n, u);
#if SDF_LAMP_SPOT
    if (kind == 2) {
      s.w *= lampSpotAttenuation(i, -s.l);
    }
#endif
    return s;
  }
#endif
#if SDF_LAMP_RECT
  if (kind == 3) {
    return lampRectSample(i, p, u);
  }
#endif
#if SDF_LAMP_ELLIPSE
  if (kind == 4) {
    return lampEllipseSample(i, p, u);
  }
#endif
  return lampNone();
}
