// Pairs of doubles in one SIMD register, for the (u, v) pairs on the hot path
// of LocateTile. Private to the library.
//
// GCC / Clang vector extensions (SSE2 on x86-64, NEON on AArch64, plain code
// elsewhere). Arithmetic is IEEE double arithmetic lane by lane, so a lane
// gives bit for bit what the same scalar expression gives. Comparisons give
// lane masks, and `mask ? a : b` selects lane by lane without a branch,
// which scalar code does not guarantee (compilers turn many scalar ?: on
// doubles into branches, mispredicted half the time on random places).
#pragma once

#include <bit>
#include <cstdint>

namespace planet::detail {

/// Two doubles, lanes [0] and [1].
using Double2 = double __attribute__((vector_size(16)));
/// A lane mask (all ones or zero per lane), as comparisons of Double2 give.
using Mask2 = std::int64_t __attribute__((vector_size(16)));
/// Two 32-bit integers (tile columns and rows).
using Int2 = std::int32_t __attribute__((vector_size(8)));

/// x in both lanes.
inline Double2 Splat(double x) { return Double2{x, x}; }

/// |x| per lane (clears the sign bits; exact).
inline Double2 Abs(Double2 x) {
  const Mask2 magnitude = Mask2{1, 1} * INT64_MAX;
  return std::bit_cast<Double2>(std::bit_cast<Mask2>(x) & magnitude);
}

/// The magnitude of `magnitude` with the sign of `sign`, per lane.
inline Double2 CopySign(Double2 magnitude, Double2 sign) {
  const Mask2 sign_bit = Mask2{1, 1} * INT64_MIN;
  return std::bit_cast<Double2>((std::bit_cast<Mask2>(magnitude) & ~sign_bit) |
                                (std::bit_cast<Mask2>(sign) & sign_bit));
}

/// a where `mask` is all ones, b where it is zero, per lane (bitwise: for
/// masks not made by a comparison).
inline Double2 Blend(Mask2 mask, Double2 a, Double2 b) {
  return std::bit_cast<Double2>((std::bit_cast<Mask2>(a) & mask) |
                                (std::bit_cast<Mask2>(b) & ~mask));
}

/// Truncation towards zero per lane, for |x| < 2^31.
inline Int2 TruncateToInt(Double2 x) { return __builtin_convertvector(x, Int2); }

}  // namespace planet::detail
