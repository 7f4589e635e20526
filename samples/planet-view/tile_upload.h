// planet-view: a streamed tile (planet::TileStreamer) made into what the GPU
// takes: float32 elevation or RGBA8 imagery, with the heights it draws.
#pragma once

#include <cstdint>
#include <vector>

#include "planet/store.h"
#include "planet/tile_stream.h"

namespace planet::view {

/// One tile ready for its texture layer.
struct GpuTile {
  std::vector<float> elevation;   ///< elevation: S x S values, rows top down, NaN = no data
  std::vector<std::uint8_t> rgba;  ///< imagery: S x S x 4 codes
  /// Elevation: the range of the values, widened to take in 0 when some are
  /// missing (the renderer draws height 0 where no tap has data); imagery:
  /// NaN, NaN.
  TileValueRange range;
};

/// `tile` (present) for the GPU.
GpuTile PrepareForGpu(const StreamedTile& tile);

}  // namespace planet::view
