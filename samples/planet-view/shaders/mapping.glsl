// The survey's cube mappings in GLSL: the same formulas, in the same
// cancellation-free forms, as libplanet/src/mapping_impl.h (docs/mappings.md
// derives them). A mapping takes a face's standard (u, v) (gnomonic, coords.h
// step 4) to adjusted (u', v') (step 5), both in [-1, 1]^2, and back; tiles
// are a regular grid in (u', v').
//
// The method is chosen when the shader is compiled: the program that includes
// this file defines PLANET_MAPPING as the MappingMethod's number (mapping.h's
// enum order: 0 gnomonic, 1 qsc, 2 tangent, 3 nowell, 4 contcube, 5 unicube,
// 6 everitt, 7 algebraic, 8 logistic, 9 smoothstep, 10 tanh). Its constants
// come in the uniform u_mapping = (c, k1) of Mapping::constants(), as floats.
// glsl_mapping_test compares every method with the C++ on a grid.

#ifndef PLANET_MAPPING
#error "define PLANET_MAPPING (a MappingMethod number) before including mapping.glsl"
#endif

uniform vec2 u_mapping;  // (c, k1): Mapping::Constants, cast to float

const float kPi = 3.14159265358979323846;
const float kSqrt2 = 1.41421356237309504880;

// Trigonometry in float to about 1 ulp. GLSL leaves the precision of its
// sin, cos, tan, asin and atan to the implementation (Mesa's llvmpipe gives
// asin to 3e-4), so these are written out from arithmetic, whose precision
// GLSL does specify: Cody-Waite reduction to [-pi/4, pi/4] and the minimax
// polynomials of Cephes' sinf, cosf, tanf, atanf and asinf (S. L. Moshier).

// x = k pi/2 + r with |r| <= pi/4 (for |x| < 2^15); pi/2 in three parts,
// the first two with few enough bits that k times them is exact.
float ReduceQuadrant(float x, out int k) {
  precise float q = floor(x * (2.0 / kPi) + 0.5);
  k = int(q);
  precise float r = ((x - q * 1.5703125) - q * 4.837512969970703125e-4) - q * 7.54978995489188216e-8;
  return r;
}
float SinPoly(float r) {
  float z = r * r;
  return r + r * z * (-1.6666654611e-1 + z * (8.3321608736e-3 + z * -1.9515295891e-4));
}
float CosPoly(float r) {
  float z = r * r;
  return 1.0 - 0.5 * z + z * z * (4.166664568298827e-2 + z * (-1.388731625493765e-3 + z * 2.443315711809948e-5));
}
float TanPoly(float r) {
  float z = r * r;
  return r + r * z * (3.33331568548e-1 + z * (1.33387994085e-1 + z * (5.34112807005e-2 +
         z * (2.44301354525e-2 + z * (3.11992232697e-3 + z * 9.38540185543e-3)))));
}
float PlanetSin(float x) {
  int k;
  float r = ReduceQuadrant(x, k);
  float s = (k & 1) == 0 ? SinPoly(r) : CosPoly(r);
  return (k & 2) == 0 ? s : -s;
}
float PlanetCos(float x) {
  int k;
  float r = ReduceQuadrant(x, k);
  float c = (k & 1) == 0 ? CosPoly(r) : -SinPoly(r);
  return (k & 2) == 0 ? c : -c;
}
float PlanetTan(float x) {
  int k;
  float r = ReduceQuadrant(x, k);
  float t = TanPoly(r);
  return (k & 1) == 0 ? t : -1.0 / t;
}
float PlanetAtan(float x) {
  float a = abs(x), base = 0.0;
  if (a > 2.414213562373095) {  // tan(3 pi / 8)
    base = 0.5 * kPi;
    a = -1.0 / a;
  } else if (a > 0.4142135623730950) {  // tan(pi / 8)
    base = 0.25 * kPi;
    a = (a - 1.0) / (a + 1.0);
  }
  float z = a * a;
  float y = base + a + a * z * (-3.33329491539e-1 + z * (1.99777106478e-1 + z * (-1.38776856032e-1 + z * 8.05374449538e-2)));
  return x < 0.0 ? -y : y;
}
float PlanetAsin(float x) {
  float a = min(abs(x), 1.0), s, z;
  bool wide = a > 0.5;
  if (wide) {  // asin(a) = pi/2 - 2 asin(sqrt((1 - a) / 2))
    z = 0.5 * (1.0 - a);
    s = sqrt(z);
  } else {
    s = a;
    z = a * a;
  }
  float y = s + s * z * (1.6666752422e-1 + z * (7.4953002686e-2 + z * (4.5470025998e-2 +
            z * (2.4181311049e-2 + z * 4.2163199048e-2))));
  if (wide) y = 0.5 * kPi - 2.0 * y;
  return x < 0.0 ? -y : y;
}

// tanh with full precision near 0 (a series: GLSL's tanh may be
// (e^2x - 1) / (e^2x + 1), which cancels there) and no overflow for large |x|.
float PlanetTanh(float x) {
  float a = abs(x);
  if (a < 0.25) {
    float x2 = x * x;
    return x * (1.0 + x2 * (-1.0 / 3.0 + x2 * (2.0 / 15.0 + x2 * (-17.0 / 315.0 + x2 * (62.0 / 2835.0)))));
  }
  float r = 1.0 - 2.0 / (exp(2.0 * a) + 1.0);
  return x < 0.0 ? -r : r;
}

// atanh(x) = log1p(2x / (1 - x)) / 2, with log1p(y) = log(1 + y) y / ((1 + y) - 1)
// (Kahan's correction: keeps the relative precision that log(1 + y) loses).
float PlanetAtanh(float x) {
  float y = 2.0 * x / (1.0 - x);
  float w = 1.0 + y;
  float log1p = (w == 1.0) ? y : log(w) * y / (w - 1.0);
  return 0.5 * log1p;
}

#if PLANET_MAPPING == 2  // tangent: atan(c w) / atan(c), k1 = atan(c)
float SeparableForward(float w) { return PlanetAtan(u_mapping.x * w) / u_mapping.y; }
float SeparableInverse(float w) { return PlanetTan(w * u_mapping.y) / u_mapping.x; }
#elif PLANET_MAPPING == 5  // unicube
float SeparableForward(float w) { return (6.0 / kPi) * PlanetAtan(w / sqrt(w * w + 2.0)); }
float SeparableInverse(float w) {
  float x = (kPi / 6.0) * w;
  return kSqrt2 * PlanetSin(x) / sqrt(PlanetCos(2.0 * x));
}
#elif PLANET_MAPPING == 6  // everitt: w (c + (1 - c)|w|)
float SeparableForward(float w) { return w * (u_mapping.x + (1.0 - u_mapping.x) * abs(w)); }
float SeparableInverse(float w) {
  float c = u_mapping.x;
  return 2.0 * w / (c + sqrt(c * c - 4.0 * (c - 1.0) * abs(w)));
}
#elif PLANET_MAPPING == 7  // algebraic, k1 = 1 + c^2
float SeparableForward(float w) {
  float c = u_mapping.x;
  return w * sqrt(u_mapping.y / (1.0 + c * c * w * w));
}
float SeparableInverse(float w) {
  float c = u_mapping.x;
  return w / sqrt(1.0 + c * c * (1.0 - w * w));
}
#elif PLANET_MAPPING == 8  // logistic = tanh with c / 2, k1 = tanh(c / 2)
float SeparableForward(float w) { return PlanetTanh(0.5 * u_mapping.x * w) / u_mapping.y; }
float SeparableInverse(float w) { return 2.0 * PlanetAtanh(w * u_mapping.y) / u_mapping.x; }
#elif PLANET_MAPPING == 9  // smoothstep, k1 = 3 - c^2
float SeparableForward(float w) {
  float c = u_mapping.x;
  return w * (3.0 - c * c * w * w) / u_mapping.y;
}
float SeparableInverse(float w) {
  float c = u_mapping.x;
  float half_k = clamp(0.5 * c * u_mapping.y * w, -1.0, 1.0);
  return 2.0 * PlanetSin(PlanetAsin(half_k) / 3.0) / c;
}
#elif PLANET_MAPPING == 10  // tanh, k1 = tanh(c)
float SeparableForward(float w) { return PlanetTanh(u_mapping.x * w) / u_mapping.y; }
float SeparableInverse(float w) { return PlanetAtanh(w * u_mapping.y) / u_mapping.x; }
#endif

#if PLANET_MAPPING == 1
// QSC in the quarter of a face around +u (a >= |b|); see mapping_impl.h.
vec2 QscQuarterForward(float a, float b) {
  float r2 = a * a + b * b;
  if (!(r2 > 0.0)) return vec2(a, b);
  float r = sqrt(r2);
  float cos_theta = a / r, sin_theta = b / r;
  float theta = PlanetAtan(b / a);
  float tan_mu = (12.0 / kPi) * (theta - PlanetAsin(sin_theta / kSqrt2));
  float w = sqrt(1.0 + cos_theta * cos_theta);
  float q = sqrt(1.0 + r2);
  float up = r * sqrt(w * (w + cos_theta) / (q * (q + 1.0)));
  return vec2(up, up * tan_mu);
}
vec2 QscQuarterInverse(float a, float b) {
  if (!(a > 0.0)) return vec2(a, b);
  float alpha = (kPi / 12.0) * (b / a);
  float tan_theta = PlanetSin(alpha) / (PlanetCos(alpha) - 0.5 * kSqrt2);
  float cos_theta = 1.0 / sqrt(1.0 + tan_theta * tan_theta);
  float w = sqrt(1.0 + cos_theta * cos_theta);
  float t = 1.0 / (w * (w + cos_theta));
  float k = a * a * t;
  float u = a * sqrt(t * (2.0 - k)) / (1.0 - k) * cos_theta;
  return vec2(u, u * tan_theta);
}
// The other quarters by symmetry (odd in u and v, symmetric under u <-> v).
vec2 QscUnfold(vec2 r, vec2 p) { return vec2(p.x < 0.0 ? -r.x : r.x, p.y < 0.0 ? -r.y : r.y); }
vec2 AdjustForward(vec2 p) {
  float a = abs(p.x), b = abs(p.y);
  return QscUnfold(a >= b ? QscQuarterForward(a, b) : QscQuarterForward(b, a).yx, p);
}
vec2 AdjustInverse(vec2 p) {
  float a = abs(p.x), b = abs(p.y);
  return QscUnfold(a >= b ? QscQuarterInverse(a, b) : QscQuarterInverse(b, a).yx, p);
}
#elif PLANET_MAPPING == 3  // nowell
vec2 AdjustForward(vec2 p) {
  float u2 = p.x * p.x, v2 = p.y * p.y;
  float b = 3.0 + u2 + v2;
  float uv4 = 4.0 * abs(p.x * p.y);
  float s = sqrt((b - uv4) * (b + uv4));
  return vec2(p.x * sqrt(12.0 / (3.0 + 5.0 * u2 + v2 + s)), p.y * sqrt(12.0 / (3.0 + u2 + 5.0 * v2 + s)));
}
vec2 AdjustInverse(vec2 p) {
  float u2 = p.x * p.x, v2 = p.y * p.y;
  float x = sqrt((1.0 - 0.5 * u2) * (1.0 - 0.5 * v2) + u2 * v2 / 12.0);
  return vec2(p.x * sqrt(0.5 - v2 / 6.0) / x, p.y * sqrt(0.5 - u2 / 6.0) / x);
}
#elif PLANET_MAPPING == 4  // contcube
const float kContCubeA = 0.61547970867038734107;  // atan(1 / sqrt(2))
vec2 AdjustForward(vec2 p) {
  float q = sqrt(1.0 + p.x * p.x);
  return vec2(PlanetAtan(p.x / kSqrt2) / kContCubeA, PlanetAtan(p.y / q) / PlanetAtan(1.0 / q));
}
vec2 AdjustInverse(vec2 p) {
  float t = kSqrt2 * PlanetTan(p.x * kContCubeA);
  float q = sqrt(1.0 + t * t);
  return vec2(t, PlanetTan(p.y * PlanetAtan(1.0 / q)) * q);
}
#elif PLANET_MAPPING == 0  // gnomonic: the identity
vec2 AdjustForward(vec2 p) { return p; }
vec2 AdjustInverse(vec2 p) { return p; }
#else  // a separable method
vec2 AdjustForward(vec2 p) { return vec2(SeparableForward(p.x), SeparableForward(p.y)); }
vec2 AdjustInverse(vec2 p) { return vec2(SeparableInverse(p.x), SeparableInverse(p.y)); }
#endif
