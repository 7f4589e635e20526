// Fast atan and tanh for the tile index of LocateTile, with proven error
// bounds. Private to the library.
//
// LocateTile needs only which tile holds a place, not u' to the last bit. For
// the sigmoids whose forward mapping calls libm's atan or tanh (tangent,
// logistic, tanh) it evaluates u', v' with FastAtan / FastTanh below, whose
// results are within kFastForwardTolerance of what the exact mapping
// (mapping_impl.h, as LatLonToFaceUV computes it) gives, and keeps a
// coordinate's tile index only where u' - tol and u' + tol (v' likewise)
// have the same index. The index is a monotonic function of u' (every
// floating-point step of FaceUVToTile is), so the exact u', which lies
// between them, has that index too; elsewhere (a fraction 2^L tol of the
// places, and places exactly on tile edges) that coordinate is recomputed
// exactly. The tile is therefore always the exact path's.
//
// The error budget, relative, u = 2^-53 (the unit roundoff):
//   FastAtan  <= 2.1e-15 (truncation 3.9e-16 + rounding, see below)
//   FastTanh  <= 1.7e-15 (truncation 1.3e-17 + rounding, with the table's
//                         std::tanh values within 2 ulp)
//   the exact path's own rounding (libm's atan within 1 ulp, or the Tanh of
//   mapping_impl.h within 15u) and its division by k1 against the product
//   with 1/k1 here (3u): at most 2.1e-15 more; c w is the same product in
//   both paths.
// |u'| <= 1, so |fast u' - exact u'| < 5e-15, against a tolerance of
// 2^-40 = 9.1e-13: a factor of 180 to spare.
#pragma once

#include <numbers>

#include "simd2.h"

namespace planet::detail {

/// Absolute tolerance on the fast u', v' (see the header comment).
inline constexpr double kFastForwardTolerance = 0x1p-40;

/// atan(y) in radians per lane, for finite y, relative error below 2.1e-15.
///
/// Reduction, branch-free: with a = |y|, num = min(a, 1), den = max(a, 1),
/// z = num / den <= 1 and atan(a) = pi/2 - atan(z) where a > 1; for
/// z > tan(pi/8), atan(z) = pi/4 + atan(q), q = (z - 1) / (z + 1) =
/// (num - den) / (num + den). So one division gives |q| <= tan(pi/8), where
/// the odd polynomial below (the Chebyshev series of atan on |q| <= 0.4143
/// truncated at degree 21, expanded into monomials by
/// scripts/fast_atan_coefficients.py) has relative error <= 3.9e-16. The
/// quotient carries <= 3u, the coefficients and Horner steps <= 2u, and the
/// additions of pi/4 and pi/2 (results >= pi/8, so no cancellation beyond a
/// factor 2 each) at most 9u more: 3.9e-16 + 15u < 2.1e-15.
inline Double2 FastAtan(Double2 y) {
  constexpr double kTanPi8 = 0.41421356237309503;  // sqrt(2) - 1
  const Double2 one = Splat(1.0), zero = Splat(0.0);
  const Double2 a = Abs(y);
  const Double2 num = a < one ? a : one;
  const Double2 den = a > one ? a : one;
  const Mask2 mid = num > kTanPi8 * den;
  const Double2 q = (num - (mid ? den : zero)) / (den + (mid ? num : zero));
  const Double2 s = q * q;
  const Double2 s2 = s * s, s4 = s2 * s2;
  // Estrin's scheme in s: q (p1 + p3 s + ... + p21 s^10).
  const Double2 p =
      (0.99999999999999967 + -0.33333333333314036 * s) +
      s2 * (0.199999999970503 + -0.1428571407718697 * s) +
      s4 * ((0.11111102897547474 + -0.090907106239766874 * s) +
            s2 * (0.076892085771753091 + -0.066346215340914644 * s)) +
      s4 * s4 * ((0.056624168524070657 + -0.042809759151959864 * s) + s2 * 0.020391662458744405);
  const Double2 atan_z = (mid ? Splat(std::numbers::pi / 4) : zero) + q * p;
  const Mask2 big = a > one;
  const Double2 atan_a = big ? std::numbers::pi / 2 - atan_z : atan_z;
  return CopySign(atan_a, y);
}

/// tanh(j / 8) for j = 0..kTanhTableSize - 1 (std::tanh, within 2 ulp): the
/// table FastTanh adds to.
inline constexpr int kTanhTableSize = 161;  // up to tanh(20), which rounds to 1
struct TanhTable {
  double value[kTanhTableSize];
};
const TanhTable& GetTanhTable();

/// tanh(x) per lane, for finite x, relative error below 1.7e-15, with
/// `table` = GetTanhTable().
///
/// a = min(|x|, 20) (tanh(20) rounds to 1), j = round(8a), r = a - j/8
/// (exact: Sterbenz), |r| <= 1/16; tanh(a) = (T + t) / (1 + T t) with
/// T = tanh(j/8) from the table and t = tanh(r) by its Maclaurin series to
/// r^11, an alternating series of decreasing terms whose remainder is below
/// the next term, (21844/6081075) r^13: relative 1.3e-17. With T within
/// 2 ulp and t within 3u, T + t (T >= tanh(1/8) >= 2|t| for j >= 1, T = 0
/// for j = 0) carries <= 2 * 4u + 3u + u, the denominator <= 1.2u, the
/// division u: 1.3e-17 + 13.2u < 1.7e-15.
inline Double2 FastTanh(Double2 x, const TanhTable& table) {
  constexpr double kRound = 6755399441055744.0;  // 1.5 * 2^52: adding it rounds to an integer
  const Double2 abs_x = Abs(x);
  const Double2 a = abs_x < 20.0 ? abs_x : Splat(20.0);  // NaN gives 20
  const Double2 j = (8.0 * a + kRound) - kRound;
  const Double2 r = a - 0.125 * j;
  const Double2 s = r * r;
  const Double2 t =
      r + r * s *
              (-1.0 / 3 +
               s * (2.0 / 15 + s * (-17.0 / 315 + s * (62.0 / 2835 + s * (-1382.0 / 155925)))));
  const Int2 index = TruncateToInt(j);
  const Double2 big_t = {table.value[index[0]], table.value[index[1]]};
  return CopySign((big_t + t) / (1.0 + big_t * t), x);
}

}  // namespace planet::detail
