// Forward-mode dual numbers with N derivative components: a value and its
// exact partial derivatives, carried through every operation. Used to get the
// exact Jacobian of a mapping for the distortion analysis. Private.
#pragma once

#include <array>
#include <cmath>

namespace planet::detail {

template <int N>
struct Dual {
  double v = 0;                 // value
  std::array<double, N> d{};    // partial derivatives

  Dual() = default;
  Dual(double value) : v(value) {}  // NOLINT: constants promote implicitly
  static Dual Variable(double value, int index) {
    Dual r(value);
    r.d[index] = 1;
    return r;
  }
  // The chain rule: a function with value fv and derivative df at v.
  Dual Apply(double fv, double df) const {
    Dual r(fv);
    for (int i = 0; i < N; ++i) r.d[i] = df * d[i];
    return r;
  }
};

template <int N> Dual<N> operator-(const Dual<N>& a) { return a.Apply(-a.v, -1); }
template <int N> Dual<N> operator+(const Dual<N>& a, const Dual<N>& b) {
  Dual<N> r(a.v + b.v);
  for (int i = 0; i < N; ++i) r.d[i] = a.d[i] + b.d[i];
  return r;
}
template <int N> Dual<N> operator-(const Dual<N>& a, const Dual<N>& b) {
  Dual<N> r(a.v - b.v);
  for (int i = 0; i < N; ++i) r.d[i] = a.d[i] - b.d[i];
  return r;
}
template <int N> Dual<N> operator*(const Dual<N>& a, const Dual<N>& b) {
  Dual<N> r(a.v * b.v);
  for (int i = 0; i < N; ++i) r.d[i] = a.d[i] * b.v + a.v * b.d[i];
  return r;
}
template <int N> Dual<N> operator/(const Dual<N>& a, const Dual<N>& b) {
  Dual<N> r(a.v / b.v);
  for (int i = 0; i < N; ++i) r.d[i] = (a.d[i] * b.v - a.v * b.d[i]) / (b.v * b.v);
  return r;
}
template <int N> bool operator<(const Dual<N>& a, const Dual<N>& b) { return a.v < b.v; }
template <int N> bool operator>(const Dual<N>& a, const Dual<N>& b) { return a.v > b.v; }
template <int N> bool operator>=(const Dual<N>& a, const Dual<N>& b) { return a.v >= b.v; }

template <int N> Dual<N> sqrt(const Dual<N>& a) {
  const double s = std::sqrt(a.v);
  return a.Apply(s, 0.5 / s);
}
template <int N> Dual<N> fabs(const Dual<N>& a) { return a.v < 0 ? -a : a; }
template <int N> Dual<N> sin(const Dual<N>& a) { return a.Apply(std::sin(a.v), std::cos(a.v)); }
template <int N> Dual<N> cos(const Dual<N>& a) { return a.Apply(std::cos(a.v), -std::sin(a.v)); }
template <int N> Dual<N> tan(const Dual<N>& a) {
  const double t = std::tan(a.v);
  return a.Apply(t, 1 + t * t);
}
template <int N> Dual<N> asin(const Dual<N>& a) {
  return a.Apply(std::asin(a.v), 1 / std::sqrt(1 - a.v * a.v));
}
template <int N> Dual<N> atan(const Dual<N>& a) {
  return a.Apply(std::atan(a.v), 1 / (1 + a.v * a.v));
}
template <int N> Dual<N> tanh(const Dual<N>& a) {
  const double t = std::tanh(a.v);
  return a.Apply(t, 1 - t * t);
}
template <int N> Dual<N> exp(const Dual<N>& a) {
  const double e = std::exp(a.v);
  return a.Apply(e, e);
}
template <int N> Dual<N> atanh(const Dual<N>& a) {
  return a.Apply(std::atanh(a.v), 1 / (1 - a.v * a.v));
}
template <int N> Dual<N> atan2(const Dual<N>& y, const Dual<N>& x) {
  const double r2 = x.v * x.v + y.v * y.v;
  Dual<N> r(std::atan2(y.v, x.v));
  for (int i = 0; i < N; ++i) r.d[i] = (x.v * y.d[i] - y.v * x.d[i]) / r2;
  return r;
}

}  // namespace planet::detail
