#include "tile_upload.h"

#include <algorithm>
#include <cmath>

namespace planet::view {

GpuTile PrepareForGpu(const StreamedTile& tile) {
  GpuTile out;
  out.range = tile.range;
  const std::vector<float>& v = tile.image.values;
  if (tile.image.channels == 4) {
    out.rgba.resize(v.size());
    for (std::size_t i = 0; i < v.size(); ++i) {
      out.rgba[i] = static_cast<std::uint8_t>(v[i]);  // exact codes 0..255
    }
    return out;
  }
  if (std::any_of(v.begin(), v.end(), [](float x) { return std::isnan(x); })) {
    out.range = std::isnan(out.range.min)
                    ? TileValueRange{0, 0}
                    : TileValueRange{std::min(out.range.min, 0.0f), std::max(out.range.max, 0.0f)};
  }
  out.elevation = v;
  return out;
}

}  // namespace planet::view
