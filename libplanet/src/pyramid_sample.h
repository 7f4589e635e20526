// libplanet, private: the bilinear read of one decoded tile that
// PyramidSampler and TileCache share.
#pragma once

#include <optional>

#include "planet/sample.h"
#include "planet/store.h"

namespace planet {

/// The value of the pyramid described by `m` at `location` (from
/// LocatePixel at the tile's level), read from the decoded `tile` (null when
/// the pyramid lacks it: then present = valid = false). Bilinear between the
/// four stored pixel centres around the place, renormalised over taps with
/// data; imagery interpolated with premultiplied alpha, in linear light when
/// sRGB.
/// The level a sample reads: `level`, or the pyramid's deepest when unset.
/// Throws std::invalid_argument for a level the pyramid described by `m`
/// lacks.
int SampleLevel(const PyramidManifest& m, std::optional<int> level);

PyramidSample InterpolateSample(const PyramidManifest& m, const PixelLocation& location,
                                const TileImage* tile);

}  // namespace planet
