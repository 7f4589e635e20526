#include "mip.h"

#include <cstddef>
#include <cstring>
#include <limits>

namespace planet::detail {
namespace {

// MipQuarter without alpha, for NC channels (no data in channel 0): the
// same sums in the same order (an invalid sample adds +0 instead of being
// skipped, which leaves every sum as it was), written so that the
// compiler vectorises the rows.
template <int NC>
void MipQuarterOpaque(const float* child, float* parent, int n, int ox, int oy) {
  const std::size_t row = static_cast<std::size_t>(n) * NC;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (int j = 0; j < n / 2; ++j) {
    const float* top = child + static_cast<std::size_t>(2 * j) * row;
    const float* bottom = top + row;
    float* out = parent + ((oy + j) * static_cast<std::size_t>(n) + ox) * NC;
    int i = 0;
    if constexpr (NC == 1) {
      // Four parent pixels at a time (GCC/Clang vector types): the same
      // operations in the same order, lane by lane.
      typedef float F4 __attribute__((vector_size(16)));
      typedef float F8 __attribute__((vector_size(32)));
      const F4 zero = {0, 0, 0, 0}, one = {1, 1, 1, 1}, nan4 = {nan, nan, nan, nan};
      for (; i + 4 <= n / 2; i += 4) {
        F8 t, b;
        std::memcpy(&t, top + 2 * i, sizeof t);
        std::memcpy(&b, bottom + 2 * i, sizeof b);
        const F4 q[4] = {__builtin_shufflevector(t, t, 0, 2, 4, 6), __builtin_shufflevector(t, t, 1, 3, 5, 7),
                         __builtin_shufflevector(b, b, 0, 2, 4, 6), __builtin_shufflevector(b, b, 1, 3, 5, 7)};
        F4 sum = zero, count = zero;
        for (int k = 0; k < 4; ++k) {
          const auto valid = q[k] == q[k];
          sum += valid ? q[k] : zero;
          count += valid ? one : zero;
        }
        const F4 mean = count > zero ? sum / count : nan4;
        std::memcpy(out + i, &mean, sizeof mean);
      }
    }
    for (; i < n / 2; ++i) {
      const float* q[4] = {top + 2 * i * NC, top + (2 * i + 1) * NC, bottom + 2 * i * NC,
                           bottom + (2 * i + 1) * NC};
      bool valid[4];
      int count = 0;
      for (int k = 0; k < 4; ++k) {
        valid[k] = q[k][0] == q[k][0];
        count += valid[k];
      }
      for (int ch = 0; ch < NC; ++ch) {
        float sum = 0;
        for (int k = 0; k < 4; ++k) sum += valid[k] ? q[k][ch] : 0.0f;
        // No valid sample: stays no data (the parent starts as NaN).
        out[i * NC + ch] = count > 0 ? sum / static_cast<float>(count) : nan;
      }
    }
  }
}

}  // namespace

void MipQuarter(const float* child, float* parent, int n, int channels, bool alpha, int ox,
                int oy) {
  if (!alpha && channels == 1) return MipQuarterOpaque<1>(child, parent, n, ox, oy);
  if (!alpha && channels == 3) return MipQuarterOpaque<3>(child, parent, n, ox, oy);
  for (int j = 0; j < n / 2; ++j) {
    for (int i = 0; i < n / 2; ++i) {
      float* out = &parent[((oy + j) * static_cast<std::size_t>(n) + ox + i) * channels];
      float sum[4] = {0, 0, 0, 0};
      float alpha_sum = 0;
      int count = 0;
      for (int dy = 0; dy < 2; ++dy) {
        for (int dx = 0; dx < 2; ++dx) {
          const float* p = &child[((2 * j + dy) * static_cast<std::size_t>(n) + 2 * i + dx) * channels];
          if (p[0] != p[0]) continue;
          ++count;
          if (alpha) {
            const float a = p[channels - 1];
            for (int ch = 0; ch < channels - 1; ++ch) sum[ch] += p[ch] * a;
            alpha_sum += a;
          } else {
            for (int ch = 0; ch < channels; ++ch) sum[ch] += p[ch];
          }
        }
      }
      if (count == 0) continue;  // stays NaN
      if (alpha) {
        for (int ch = 0; ch < channels - 1; ++ch) out[ch] = alpha_sum > 0 ? sum[ch] / alpha_sum : 0.0f;
        out[channels - 1] = alpha_sum / count;
      } else {
        for (int ch = 0; ch < channels; ++ch) out[ch] = sum[ch] / count;
      }
    }
  }
}

}  // namespace planet::detail
