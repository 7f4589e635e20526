// Degree trigonometry with exact argument reduction. Private to the library.
#pragma once

#include <cmath>
#include <numbers>

namespace planet::detail {

inline constexpr double kDegree = std::numbers::pi / 180.0;

struct SinCos {
  double sin, cos;
};

// sin and cos of x degrees (|x| < 2^31 * 90). The reduction to r in
// [-45, 45] is exact (r = x - 90 q is representable: |r| <= |x| and both are
// multiples of ulp(x) <= 1), so multiples of 90 give exact 0 and +-1, and
// +-45 gives sin = +-cos.
inline SinCos SinCosDegrees(double x) {
  const double q = std::nearbyint(x * (1.0 / 90.0));
  const double r = x - 90.0 * q;
  double s, c;
  if (std::fabs(r) == 45.0) {
    c = std::numbers::sqrt2 / 2;
    s = std::copysign(c, r);
  } else {
    s = std::sin(r * kDegree);
    c = std::cos(r * kDegree);
  }
  switch (static_cast<long long>(q) & 3) {
    case 0: return {s, c};
    case 1: return {c, -s};
    case 2: return {-s, -c};
    default: return {-c, s};
  }
}

// atan2 in degrees, in [-180, 180].
inline double Atan2Degrees(double y, double x) { return std::atan2(y, x) / kDegree; }

}  // namespace planet::detail
