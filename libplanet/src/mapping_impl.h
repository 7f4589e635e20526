// The survey's adjustment functions as templates on the scalar type T, so that
// the same code runs in float, in double, and on dual numbers (dual.h) for the
// exact Jacobians of the distortion analysis. Private to the library.
//
// Every formula here is rewritten from the survey's printed form to avoid
// cancellation; docs/mappings.md derives each rewrite.
#pragma once

#include <cmath>
#include <numbers>
#include <type_traits>

#include "planet/mapping.h"

namespace planet::detail {

template <typename T>
struct Consts {
  T c;
  T k1;
};

template <typename T>
Consts<T> CastConstants(const Mapping::Constants& k) {
  return {T(k.c), T(k.k1)};
}

// Magnitude of a with the sign of b (sgn(0) = +1, as Everitt's inverse
// needs), written with comparisons so that it works on dual numbers.
template <typename T>
T WithSignOf(T a, T b) {
  return b < T(0) ? -a : a;
}

// ---------------------------------------------------------------------------
// Separable methods: one odd function f: [-1, 1] -> [-1, 1] per coordinate.

template <typename T>
T TangentForward(T w, const Consts<T>& k) {
  using std::atan;
  return atan(k.c * w) / k.k1;  // k1 = atan(c)
}
template <typename T>
T TangentInverse(T w, const Consts<T>& k) {
  using std::tan;
  return tan(w * k.k1) / k.c;
}

template <typename T>
T EverittForward(T w, const Consts<T>& k) {
  using std::fabs;
  return w * (k.c + (T(1) - k.c) * fabs(w));
}
template <typename T>
T EverittInverse(T w, const Consts<T>& k) {
  // sgn(w)(c - sqrt(c^2 - 4(c-1)|w|)) / (2(c-1)), with the numerator
  // rationalised: no cancellation near w = 0 and no division by c - 1.
  using std::fabs;
  using std::sqrt;
  return T(2) * w / (k.c + sqrt(k.c * k.c - T(4) * (k.c - T(1)) * fabs(w)));
}

template <typename T>
T AlgebraicForward(T w, const Consts<T>& k) {
  using std::sqrt;
  return w * sqrt(k.k1 / (T(1) + k.c * k.c * w * w));  // k1 = 1 + c^2
}
template <typename T>
T AlgebraicInverse(T w, const Consts<T>& k) {
  using std::sqrt;
  return w / sqrt(T(1) + k.c * k.c * (T(1) - w * w));
}

// tanh(x): glibc's tanh costs ~35 ns; for |x| >= 0.25 the form
// 1 - 2 / (exp(2|x|) + 1) has no cancellation (the result is >= 0.24) and
// costs one exp. Below, the library tanh keeps full relative precision.
template <typename T>
T Tanh(T x) {
  using std::exp;
  using std::fabs;
  using std::tanh;
  const T a = fabs(x);
  if (a < T(0.25)) return tanh(x);
  const T r = T(1) - T(2) / (exp(T(2) * a) + T(1));
  return x < T(0) ? -r : r;
}

// The logistic sigmoid (2e^c + 2)/(e^c - 1) (1/(1 + e^-cw) - 1/2) equals
// tanh(cw/2)/tanh(c/2): it is the tanh method with c/2.
template <typename T>
T LogisticForward(T w, const Consts<T>& k) {
  return Tanh(T(0.5) * k.c * w) / k.k1;  // k1 = tanh(c/2)
}
template <typename T>
T LogisticInverse(T w, const Consts<T>& k) {
  using std::atanh;
  return T(2) * atanh(w * k.k1) / k.c;
}

template <typename T>
T TanhForward(T w, const Consts<T>& k) {
  return Tanh(k.c * w) / k.k1;  // k1 = tanh(c)
}
template <typename T>
T TanhInverse(T w, const Consts<T>& k) {
  using std::atanh;
  return atanh(w * k.k1) / k.c;
}

// Smoothstep: the printed ratio simplifies to f(w) = w (3 - c^2 w^2) / (3 - c^2).
// Its inverse solves s^3 - 3 s + K = 0 for s = c w with K = c (3 - c^2) w';
// with s = 2 sin(a), s^3 - 3s = -2 sin(3a), so s = 2 sin(asin(K / 2) / 3).
template <typename T>
T SmoothstepForward(T w, const Consts<T>& k) {
  return w * (T(3) - k.c * k.c * w * w) / k.k1;  // k1 = 3 - c^2
}
template <typename T>
T SmoothstepInverse(T w, const Consts<T>& k) {
  using std::asin;
  using std::sin;
  T half_k = T(0.5) * k.c * k.k1 * w;
  if (half_k > T(1)) half_k = T(1);
  if (half_k < T(-1)) half_k = T(-1);
  return T(2) * sin(asin(half_k) / T(3)) / k.c;
}

// Unicube: f(w) = (6/pi) asin(w / sqrt(2w^2 + 2)) = (6/pi) atan(w / sqrt(w^2 + 2)),
// f^-1(w') = sin(x) / sqrt(1/2 - sin^2 x) = sqrt(2) sin(x) / sqrt(cos 2x),
// x = pi w' / 6. The atan and cos(2x) forms avoid asin near 1 and 1/2 - sin^2.
template <typename T>
T UniCubeForward(T w, const Consts<T>&) {
  using std::atan;
  using std::sqrt;
  return T(6 / std::numbers::pi) * atan(w / sqrt(w * w + T(2)));
}
template <typename T>
T UniCubeInverse(T w, const Consts<T>&) {
  using std::cos;
  using std::sin;
  using std::sqrt;
  const T x = T(std::numbers::pi / 6) * w;
  return T(std::numbers::sqrt2) * sin(x) / sqrt(cos(T(2) * x));
}

// ---------------------------------------------------------------------------
// Bivariate methods.

// Continuous Cube: u' = atan(u / sqrt2) / asin(1 / sqrt3),
// v' = atan(v cos(atan u)) / asin(1 / sqrt(2 + u^2)), where
// cos(atan u) = 1/sqrt(1 + u^2) and asin(1/sqrt(2 + u^2)) = atan(1/sqrt(1 + u^2)).
template <typename T>
UV<T> ContCubeForward(T u, T v) {
  using std::atan;
  using std::sqrt;
  const T a = T(0.61547970867038734107);  // asin(1/sqrt(3)) = atan(1/sqrt(2))
  const T q = sqrt(T(1) + u * u);
  return {atan(u / T(std::numbers::sqrt2)) / a, atan(v / q) / atan(T(1) / q)};
}
template <typename T>
UV<T> ContCubeInverse(T up, T vp) {
  using std::atan;
  using std::sqrt;
  using std::tan;
  const T a = T(0.61547970867038734107);
  const T t = T(std::numbers::sqrt2) * tan(up * a);
  const T q = sqrt(T(1) + t * t);
  return {t, tan(vp * atan(T(1) / q)) * q};
}

// Nowell: the survey's forward formula, in terms of the direction (1, u, v)/r,
// rewritten in (u, v) and rationalised:
//   u' = u sqrt(12 / (3 + 5u^2 + v^2 + S)), v' = v sqrt(12 / (3 + u^2 + 5v^2 + S)),
//   S = sqrt((3 + u^2 + v^2)^2 - 16 u^2 v^2),
// where every term is positive (no B - sqrt(B^2 - ...) cancellation).
// Inverse: the printed cube -> sphere formula, divided by its x component;
// 1 - u'^2/2 - v'^2/2 + u'^2 v'^2 / 3 = (1 - u'^2/2)(1 - v'^2/2) + u'^2 v'^2 / 12.
template <typename T>
UV<T> NowellForward(T u, T v) {
  using std::fabs;
  using std::sqrt;
  const T u2 = u * u, v2 = v * v;
  const T b = T(3) + u2 + v2;
  const T uv4 = T(4) * fabs(u * v);
  const T s = sqrt((b - uv4) * (b + uv4));
  return {u * sqrt(T(12) / (T(3) + T(5) * u2 + v2 + s)),
          v * sqrt(T(12) / (T(3) + u2 + T(5) * v2 + s))};
}
template <typename T>
UV<T> NowellInverse(T up, T vp) {
  using std::sqrt;
  const T u2 = up * up, v2 = vp * vp;
  const T x = sqrt((T(1) - T(0.5) * u2) * (T(1) - T(0.5) * v2) + u2 * v2 / T(12));
  return {up * sqrt(T(0.5) - v2 / T(6)) / x, vp * sqrt(T(0.5) - u2 / T(6)) / x};
}

// QSC, for the quarter of a face around the +u axis (a >= |b|), as the survey
// gives it with the quarter mapped onto itself (errata) and in
// cancellation-free form. theta is the azimuth from +u, phi the angle from the
// face centre, mu the adjusted azimuth, nu with tan(nu) = |(u', v')|:
//   mu = atan((12/pi)(theta - asin(sin(theta) / sqrt2)))   [acos(x) - pi/2 = -asin(x)]
//   t  = 1 - cos(atan(1/cos theta)) = 1 / (w (w + cos theta)),  w = sqrt(1 + cos^2 theta)
//   1 - cos(phi) = r^2 / (q (q + 1)),  q = sqrt(1 + r^2),  r = |(u, v)|
//   u' = tan(nu) cos(mu) = sqrt((1 - cos phi) / t),  v' = u' tan(mu).
template <typename T>
UV<T> QscQuarterForward(T a, T b) {
  using std::asin;
  using std::atan;
  using std::atan2;
  using std::sqrt;
  const T r2 = a * a + b * b;
  if (!(r2 > T(0))) return {a, b};  // the face centre
  const T r = sqrt(r2);
  const T cos_theta = a / r, sin_theta = b / r;
  const T theta = atan2(b, a);
  const T alpha = theta - asin(sin_theta / T(std::numbers::sqrt2));
  const T tan_mu = T(12 / std::numbers::pi) * alpha;  // tan(mu), mu = atan(.)
  const T w = sqrt(T(1) + cos_theta * cos_theta);
  const T q = sqrt(T(1) + r2);
  const T up = r * sqrt(w * (w + cos_theta) / (q * (q + T(1))));
  return {up, up * tan_mu};
}
// Inverse for the same quarter (a' >= |b'|):
//   alpha = (pi/12) tan(mu),  tan(theta) = sin(alpha) / (cos(alpha) - 1/sqrt2)
//   k = 1 - cos(phi) = u'^2 t,  tan(phi) = sqrt(k (2 - k)) / (1 - k)
//   u = tan(phi) cos(theta),  v = u tan(theta).
template <typename T>
UV<T> QscQuarterInverse(T a, T b) {
  using std::cos;
  using std::sin;
  using std::sqrt;
  if (!(a > T(0))) return {a, b};  // the face centre
  const T alpha = T(std::numbers::pi / 12) * (b / a);
  const T tan_theta = sin(alpha) / (cos(alpha) - T(std::numbers::sqrt2 / 2));
  const T cos_theta = T(1) / sqrt(T(1) + tan_theta * tan_theta);
  const T w = sqrt(T(1) + cos_theta * cos_theta);
  const T t = T(1) / (w * (w + cos_theta));
  const T k = a * a * t;
  const T u = a * sqrt(t * (T(2) - k)) / (T(1) - k) * cos_theta;
  return {u, u * tan_theta};
}
// The other quarters by symmetry: QSC is odd in u and in v and symmetric
// under u <-> v, so fold (u, v) into the +u quarter, map, and unfold. Each
// quarter maps onto itself.
template <typename T, typename Quarter>
UV<T> QscFold(T u, T v, Quarter quarter) {
  using std::fabs;
  const T a = fabs(u), b = fabs(v);
  UV<T> r;
  if (a >= b) {
    r = quarter(a, b);
  } else {
    const UV<T> s = quarter(b, a);
    r = {s.v, s.u};
  }
  return {WithSignOf(r.u, u), WithSignOf(r.v, v)};
}
template <typename T>
UV<T> QscForward(T u, T v) {
  return QscFold(u, v, [](T a, T b) { return QscQuarterForward(a, b); });
}
template <typename T>
UV<T> QscInverse(T u, T v) {
  return QscFold(u, v, [](T a, T b) { return QscQuarterInverse(a, b); });
}

// ---------------------------------------------------------------------------
// Dispatch.

// f(std::integral_constant<MappingMethod, m>{}) for the run-time method m:
// one switch, after which the method is a compile-time constant in f.
template <typename F>
decltype(auto) WithMethod(MappingMethod m, F&& f) {
  using M = MappingMethod;
  switch (m) {
    case M::kGnomonic: return f(std::integral_constant<M, M::kGnomonic>{});
    case M::kQsc: return f(std::integral_constant<M, M::kQsc>{});
    case M::kTangent: return f(std::integral_constant<M, M::kTangent>{});
    case M::kNowell: return f(std::integral_constant<M, M::kNowell>{});
    case M::kContCube: return f(std::integral_constant<M, M::kContCube>{});
    case M::kUniCube: return f(std::integral_constant<M, M::kUniCube>{});
    case M::kEveritt: return f(std::integral_constant<M, M::kEveritt>{});
    case M::kAlgebraic: return f(std::integral_constant<M, M::kAlgebraic>{});
    case M::kLogistic: return f(std::integral_constant<M, M::kLogistic>{});
    case M::kSmoothstep: return f(std::integral_constant<M, M::kSmoothstep>{});
    case M::kTanh: break;
  }
  return f(std::integral_constant<M, M::kTanh>{});
}

template <typename T>
UV<T> Forward(MappingMethod m, const Consts<T>& k, T u, T v) {
  switch (m) {
    case MappingMethod::kGnomonic: return {u, v};
    case MappingMethod::kQsc: return QscForward(u, v);
    case MappingMethod::kTangent: return {TangentForward(u, k), TangentForward(v, k)};
    case MappingMethod::kNowell: return NowellForward(u, v);
    case MappingMethod::kContCube: return ContCubeForward(u, v);
    case MappingMethod::kUniCube: return {UniCubeForward(u, k), UniCubeForward(v, k)};
    case MappingMethod::kEveritt: return {EverittForward(u, k), EverittForward(v, k)};
    case MappingMethod::kAlgebraic: return {AlgebraicForward(u, k), AlgebraicForward(v, k)};
    case MappingMethod::kLogistic: return {LogisticForward(u, k), LogisticForward(v, k)};
    case MappingMethod::kSmoothstep: return {SmoothstepForward(u, k), SmoothstepForward(v, k)};
    case MappingMethod::kTanh: return {TanhForward(u, k), TanhForward(v, k)};
  }
  return {u, v};
}

template <typename T>
UV<T> Inverse(MappingMethod m, const Consts<T>& k, T u, T v) {
  switch (m) {
    case MappingMethod::kGnomonic: return {u, v};
    case MappingMethod::kQsc: return QscInverse(u, v);
    case MappingMethod::kTangent: return {TangentInverse(u, k), TangentInverse(v, k)};
    case MappingMethod::kNowell: return NowellInverse(u, v);
    case MappingMethod::kContCube: return ContCubeInverse(u, v);
    case MappingMethod::kUniCube: return {UniCubeInverse(u, k), UniCubeInverse(v, k)};
    case MappingMethod::kEveritt: return {EverittInverse(u, k), EverittInverse(v, k)};
    case MappingMethod::kAlgebraic: return {AlgebraicInverse(u, k), AlgebraicInverse(v, k)};
    case MappingMethod::kLogistic: return {LogisticInverse(u, k), LogisticInverse(v, k)};
    case MappingMethod::kSmoothstep: return {SmoothstepInverse(u, k), SmoothstepInverse(v, k)};
    case MappingMethod::kTanh: return {TanhInverse(u, k), TanhInverse(v, k)};
  }
  return {u, v};
}

}  // namespace planet::detail
