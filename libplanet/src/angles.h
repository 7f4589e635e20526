// Degree trigonometry with exact argument reduction. Private to the library.
#pragma once

#include <bit>
#include <cmath>
#include <cstdint>
#include <numbers>

namespace planet::detail {

inline constexpr double kDegree = std::numbers::pi / 180.0;

struct SinCos {
  double sin, cos;
};

// sin and cos of x radians for |x| <= pi/4, within 1 ulp of libm: the
// Taylor series to degree 15 (sin) and 16 (cos), whose truncation error
// there is below 1e-16, evaluated by Estrin's scheme for a short dependency
// chain. Exact at 0.
inline SinCos SinCosReduced(double x) {
  const double z = x * x, z2 = z * z, z4 = z2 * z2;
  const double ps = (-1.0 / 6 + z * (1.0 / 120)) + z2 * (-1.0 / 5040 + z * (1.0 / 362880)) +
                    z4 * ((-1.0 / 39916800 + z * (1.0 / 6227020800)) + z2 * (-1.0 / 1307674368000));
  const double pc =
      (1.0 / 24 + z * (-1.0 / 720)) + z2 * (1.0 / 40320 + z * (-1.0 / 3628800)) +
      z4 * ((1.0 / 479001600 + z * (-1.0 / 87178291200)) + z2 * (1.0 / 20922789888000));
  return {x + x * z * ps, 1.0 - 0.5 * z + z2 * pc};
}

// sin and cos of x degrees, exact reduction for |x| <= 2^40 (callers wrap
// longitudes first; beyond that the result is unspecified but defined).
// The reduction to r in [-45, 45] is exact (r = x - 90 q is representable:
// |r| <= |x| and both are multiples of ulp(x) <= 1), so multiples of 90 give
// exact 0 and +-1, and +-45 gives sin = +-cos. Branch-free but for the
// (predictable) 45-degree test: this sits on the hot path of LocateTile.
inline SinCos SinCosDegrees(double x) {
  // Round x / 90 to the nearest integer without a libm call: adding and
  // subtracting 1.5 * 2^52 rounds to an integer (ties to even).
  // The low bits of the shifted value are q (mod 2^32): no conversion to an
  // integer type, so no undefined behaviour whatever x is.
  constexpr double kRound = 6755399441055744.0;
  const double shifted = x * (1.0 / 90.0) + kRound;
  const double q = shifted - kRound;
  const double r = x - 90.0 * q;
  double sc[2];
  if (std::fabs(r) == 45.0) {
    sc[1] = std::numbers::sqrt2 / 2;
    sc[0] = std::copysign(sc[1], r);
  } else {
    const SinCos p = SinCosReduced(r * kDegree);
    sc[0] = p.sin;
    sc[1] = p.cos;
  }
  // Rotate by q quarter turns: odd q swaps sin and cos; sin changes sign for
  // q = 2, 3 (mod 4), cos for q = 1, 2 (mod 4).
  const unsigned k = static_cast<unsigned>(std::bit_cast<std::uint64_t>(shifted)) & 3u;
  const double s = sc[k & 1u], c = sc[(k & 1u) ^ 1u];
  const double sin_sign = 1.0 - 2.0 * static_cast<double>(k >> 1);
  const double cos_sign = 1.0 - 2.0 * static_cast<double>(((k + 1u) >> 1) & 1u);
  return {sin_sign * s, cos_sign * c};
}

// atan2 in degrees, in [-180, 180].
inline double Atan2Degrees(double y, double x) { return std::atan2(y, x) / kDegree; }

}  // namespace planet::detail
