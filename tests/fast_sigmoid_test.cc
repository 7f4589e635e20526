// The private fast paths of LocateTile: FastAtan and FastTanh against their
// stated error bounds (measured against long double references), and the
// two-lane degree sincos against its one-lane form.
#include "fast_sigmoid.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <numbers>
#include <random>
#include <vector>

#include "angles.h"

namespace planet::detail {
namespace {

constexpr double kAtanBound = 2.1e-15;  // fast_sigmoid.h
constexpr double kTanhBound = 1.7e-15;

bool SameBits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

// Arguments where the reductions switch (1, tan(pi/8) and its reciprocal for
// atan; the table's midpoints (2j + 1)/16 and 20 for tanh), scaled, with
// their neighbours, and random ones over many magnitudes.
std::vector<double> Arguments(std::initializer_list<double> breaks, double max) {
  std::vector<double> xs = {0.0, 5e-324, 1e-300, 1e-20, 1e-8, max, 2 * max, 1e300};
  for (double b : breaks) {
    double lo = b, hi = b;
    for (int i = 0; i < 40; ++i) {
      xs.insert(xs.end(), {lo, hi});
      lo = std::nextafter(lo, 0.0);
      hi = std::nextafter(hi, 1e300);
    }
  }
  std::mt19937_64 rng(42);
  std::uniform_real_distribution<double> unit(0, 1);
  for (int i = 0; i < 400000; ++i) {
    const double magnitude = std::pow(10.0, -6 + 8 * unit(rng));  // 1e-6 .. 1e2
    xs.push_back(i % 2 ? unit(rng) * max : magnitude);
  }
  const std::size_t n = xs.size();
  for (std::size_t i = 0; i < n; ++i) xs.push_back(-xs[i]);
  return xs;
}

TEST(FastAtan, RelativeErrorIsBelowItsBound) {
  const double t8 = std::numbers::sqrt2 - 1;
  const std::vector<double> ys = Arguments({1.0, t8, 1 / t8, 0.5, 2.0}, 100);
  double worst = 0;
  for (std::size_t i = 0; i < ys.size(); ++i) {
    const double y = ys[i], other = ys[(i * 7919) % ys.size()];
    const Double2 r = FastAtan(Double2{y, other});
    const long double exact = std::atan(static_cast<long double>(y));
    if (exact == 0) {
      ASSERT_TRUE(SameBits(r[0], y)) << y;  // +-0 keep their sign
      continue;
    }
    worst = std::max(worst, static_cast<double>(std::fabs((r[0] - exact) / exact)));
    ASSERT_TRUE(SameBits(r[1], FastAtan(Splat(other))[0])) << "lanes are independent";
  }
  EXPECT_LE(worst, kAtanBound);
  EXPECT_GT(worst, 0);  // it is an approximation, measured
}

TEST(FastTanh, RelativeErrorIsBelowItsBound) {
  const TanhTable& table = GetTanhTable();
  const std::vector<double> xs =
      Arguments({1.0 / 16, 3.0 / 16, 5.0 / 16, 0.5, 1.0, 79.0 / 16, 20.0, 19.0}, 40);
  double worst = 0;
  for (std::size_t i = 0; i < xs.size(); ++i) {
    const double x = xs[i], other = xs[(i * 7919) % xs.size()];
    const Double2 r = FastTanh(Double2{x, other}, table);
    const long double exact = std::tanh(static_cast<long double>(x));
    if (exact == 0) {
      ASSERT_TRUE(SameBits(r[0], x)) << x;
      continue;
    }
    worst = std::max(worst, static_cast<double>(std::fabs((r[0] - exact) / exact)));
    ASSERT_TRUE(SameBits(r[1], FastTanh(Splat(other), table)[0])) << "lanes are independent";
  }
  EXPECT_LE(worst, kTanhBound);
  EXPECT_GT(worst, 0);
  for (int j = 0; j < kTanhTableSize; ++j) {  // within 2 ulp (the bound assumes it)
    const long double exact = std::tanh(static_cast<long double>(0.125 * j));
    EXPECT_LE(std::fabs(table.value[j] - exact), 2 * 0x1p-53 * exact) << j;
  }
  EXPECT_EQ(table.value[kTanhTableSize - 1], 1.0);  // tanh(20) rounds to 1
}

TEST(SinCosDegrees, TwoLanesGiveTheOneLaneResultsAndExactQuadrants) {
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> angle(-720, 720);
  for (int i = 0; i < 200000; ++i) {
    const double a = i % 3 ? angle(rng) : 45.0 * static_cast<int>(angle(rng) / 45);
    const double b = i % 5 ? angle(rng) : std::nextafter(90.0 * static_cast<int>(a / 90), 1e9);
    const SinCos2 r = SinCosDegrees(Double2{a, b});
    const SinCos p = SinCosDegrees(a), q = SinCosDegrees(b);
    ASSERT_TRUE(SameBits(r.sin[0], p.sin) && SameBits(r.cos[0], p.cos)) << a;
    ASSERT_TRUE(SameBits(r.sin[1], q.sin) && SameBits(r.cos[1], q.cos)) << b;
    const long double radians = a * (std::numbers::pi_v<long double> / 180);
    ASSERT_NEAR(p.sin, std::sin(radians), 2.3e-16) << a;  // 1 ulp of 1
    ASSERT_NEAR(p.cos, std::cos(radians), 2.3e-16) << a;
  }
  for (int k = -8; k <= 8; ++k) {
    const SinCos s = SinCosDegrees(90.0 * k);
    const int m = ((k % 4) + 4) % 4;
    EXPECT_EQ(s.sin, (m == 1) - (m == 3)) << k;
    EXPECT_EQ(s.cos, (m == 0) - (m == 2)) << k;
    const SinCos h = SinCosDegrees(45.0 + 90.0 * k);
    EXPECT_EQ(std::fabs(h.sin), std::fabs(h.cos)) << k;
  }
}

}  // namespace
}  // namespace planet::detail
