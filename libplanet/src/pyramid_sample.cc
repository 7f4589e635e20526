#include "pyramid_sample.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "srgb.h"

namespace planet {

using detail::LinearToSrgb;
using detail::SrgbToLinear;

PyramidSample InterpolateSample(const PyramidManifest& m, const PixelLocation& location,
                                const TileImage* tile) {
  PyramidSample r;
  r.location = location;
  if (!tile) return r;
  r.present = true;
  const int size = tile->size;
  const double x = r.location.px - 0.5, y = r.location.py - 0.5;
  const int i0 = std::clamp(static_cast<int>(std::floor(x)), 0, size - 2);
  const int j0 = std::clamp(static_cast<int>(std::floor(y)), 0, size - 2);
  const double fx = std::clamp(x - i0, 0.0, 1.0), fy = std::clamp(y - j0, 0.0, 1.0);
  const double w[4] = {(1 - fx) * (1 - fy), fx * (1 - fy), (1 - fx) * fy, fx * fy};
  const int ti[4] = {i0, i0 + 1, i0, i0 + 1}, tj[4] = {j0, j0, j0 + 1, j0 + 1};
  if (m.kind == "elevation") {
    double sum = 0, wsum = 0;
    for (int k = 0; k < 4; ++k) {
      const float v = tile->at(ti[k], tj[k]);
      if (v == v) {
        sum += w[k] * v;
        wsum += w[k];
      }
    }
    r.valid = wsum > 0;
    r.values = {r.valid ? sum / wsum : std::numeric_limits<double>::quiet_NaN()};
    return r;
  }
  double colour[3] = {0, 0, 0}, alpha = 0, wsum = 0;
  for (int k = 0; k < 4; ++k) {
    const double a = tile->at(ti[k], tj[k], 3) / 255.0;
    if (a <= 0) continue;
    wsum += w[k];
    alpha += w[k] * a;
    for (int c = 0; c < 3; ++c) {
      const double code = tile->at(ti[k], tj[k], c) / 255.0;
      colour[c] += w[k] * a * (m.srgb ? SrgbToLinear(code) : code);
    }
  }
  r.valid = wsum > 0;
  r.values.assign(4, 0.0);
  if (r.valid) {
    for (int c = 0; c < 3; ++c) {
      const double lin = alpha > 0 ? colour[c] / alpha : 0;
      r.values[c] = 255.0 * (m.srgb ? LinearToSrgb(lin) : lin);
    }
    r.values[3] = 255.0 * alpha / wsum;
  }
  return r;
}

}  // namespace planet
