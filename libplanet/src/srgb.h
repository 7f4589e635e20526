// The sRGB transfer function (IEC 61966-2-1), both ways, on [0, 1]. Private
// to the library: raster decoding, tile encoding and mips share it.
#pragma once

#include <cmath>

namespace planet::detail {

/// sRGB-encoded value in [0, 1] -> linear light in [0, 1].
inline double SrgbToLinear(double c) {
  return c <= 0.04045 ? c / 12.92 : std::pow((c + 0.055) / 1.055, 2.4);
}

/// Linear light in [0, 1] -> sRGB-encoded value in [0, 1].
inline double LinearToSrgb(double l) {
  return l <= 0.0031308 ? l * 12.92 : 1.055 * std::pow(l, 1 / 2.4) - 0.055;
}

}  // namespace planet::detail
