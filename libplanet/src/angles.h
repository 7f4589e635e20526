// Degree trigonometry with exact argument reduction. Private to the library.
#pragma once

#include <bit>
#include <cmath>
#include <cstdint>
#include <numbers>

#include "simd2.h"

namespace planet::detail {

inline constexpr double kDegree = std::numbers::pi / 180.0;

struct SinCos {
  double sin, cos;
};

// Per-lane sines and cosines of two angles.
struct SinCos2 {
  Double2 sin, cos;
};

// sin and cos of x radians per lane for |x| <= pi/4, within 1 ulp of libm:
// the Taylor series to degree 15 (sin) and 16 (cos), whose truncation error
// there is below 1e-16, evaluated by Estrin's scheme for a short dependency
// chain. Exact at 0.
inline SinCos2 SinCosReduced(Double2 x) {
  const Double2 z = x * x, z2 = z * z, z4 = z2 * z2;
  const Double2 ps =
      (-1.0 / 6 + z * (1.0 / 120)) + z2 * (-1.0 / 5040 + z * (1.0 / 362880)) +
      z4 * ((-1.0 / 39916800 + z * (1.0 / 6227020800)) + z2 * (-1.0 / 1307674368000));
  const Double2 pc =
      (1.0 / 24 + z * (-1.0 / 720)) + z2 * (1.0 / 40320 + z * (-1.0 / 3628800)) +
      z4 * ((1.0 / 479001600 + z * (-1.0 / 87178291200)) + z2 * (1.0 / 20922789888000));
  return {x + x * z * ps, 1.0 - 0.5 * z + z2 * pc};
}

// sin and cos of x degrees per lane (two angles for the price of one),
// exact reduction for |x| <= 2^40 (callers wrap longitudes first; beyond
// that the result is unspecified but defined). The reduction to r in
// [-45, 45] is exact (r = x - 90 q is representable: |r| <= |x| and both
// are multiples of ulp(x) <= 1), so multiples of 90 give exact 0 and +-1,
// and +-45 gives sin = +-cos. Branch-free: this sits on the hot path of
// LocateTile.
inline SinCos2 SinCosDegrees(Double2 x) {
  // Round x / 90 to the nearest integer without a libm call: adding and
  // subtracting 1.5 * 2^52 rounds to an integer (ties to even).
  // The low bits of the shifted value are q (mod 2^32): no conversion to an
  // integer type, so no undefined behaviour whatever x is.
  constexpr double kRound = 6755399441055744.0;
  const Double2 shifted = x * (1.0 / 90.0) + kRound;
  const Double2 q = shifted - kRound;
  const Double2 r = x - 90.0 * q;
  const SinCos2 p = SinCosReduced(r * kDegree);
  const Mask2 on_45 = Abs(r) == 45.0;
  const Double2 half_sqrt2 = Splat(std::numbers::sqrt2 / 2);
  const Double2 s = on_45 ? CopySign(half_sqrt2, r) : p.sin;
  const Double2 c = on_45 ? half_sqrt2 : p.cos;
  // Rotate by q quarter turns: odd q swaps sin and cos; sin changes sign for
  // q = 2, 3 (mod 4), cos for q = 1, 2 (mod 4).
  // Shifts and negation only: 64-bit lane comparisons would need SSE4.1.
  const Mask2 k = std::bit_cast<Mask2>(shifted);
  const Mask2 odd = -(k & 1);                          // all ones where q is odd
  const Mask2 sin_sign = (k << 62) & INT64_MIN;        // bit 1 of q
  const Mask2 cos_sign = ((k + 1) << 62) & INT64_MIN;  // bit 1 of q + 1
  return {std::bit_cast<Double2>(std::bit_cast<Mask2>(Blend(odd, c, s)) ^ sin_sign),
          std::bit_cast<Double2>(std::bit_cast<Mask2>(Blend(odd, s, c)) ^ cos_sign)};
}

// sin and cos of x degrees: SinCosDegrees above, one lane.
inline SinCos SinCosDegrees(double x) {
  const SinCos2 r = SinCosDegrees(Double2{x, 0.0});
  return {r.sin[0], r.cos[0]};
}

// atan2 in degrees, in [-180, 180].
inline double Atan2Degrees(double y, double x) { return std::atan2(y, x) / kDegree; }

}  // namespace planet::detail
