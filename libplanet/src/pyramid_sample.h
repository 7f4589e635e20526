// libplanet, private: the bilinear read of one decoded tile that
// PyramidSampler and TileCache share.
#pragma once

#include "planet/sample.h"
#include "planet/store.h"

namespace planet {

/// The value of the pyramid described by `m` at `location` (from
/// LocatePixel at the tile's level), read from the decoded `tile` (null when
/// the pyramid lacks it: then present = valid = false). Bilinear between the
/// four stored pixel centres around the place, renormalised over taps with
/// data; imagery interpolated with premultiplied alpha, in linear light when
/// sRGB.
PyramidSample InterpolateSample(const PyramidManifest& m, const PixelLocation& location,
                                const TileImage* tile);

}  // namespace planet
