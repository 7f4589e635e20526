// PyramidBuildOptions: the tile format they give and their validation.
#include <cmath>
#include <stdexcept>
#include <string>

#include "planet/pyramid.h"

namespace planet {

TileFormat PyramidBuildOptions::tile_format() const {
  TileFormat f;
  f.layout = layout;
  f.type = imagery ? TileDataType::kRgba8 : elevation_type;
  f.encoding = encoding;
  if (f.type == TileDataType::kInt16) {
    f.scale = scale;
    f.offset = offset;
  }
  return f;
}

void PyramidBuildOptions::Validate() const {
  const int n = layout.tile_size;
  if (n < 64 || n > 1024 || (n & (n - 1)) != 0) {
    throw std::invalid_argument("PyramidBuildOptions::layout.tile_size must be a power of two in [64, 1024], got " +
                                std::to_string(n));
  }
  if (layout.border < 1 || layout.border > 4) {
    throw std::invalid_argument("PyramidBuildOptions::layout.border must lie in [1, 4], got " +
                                std::to_string(layout.border));
  }
  if (max_level && (*max_level < 0 || *max_level > 20)) {
    throw std::invalid_argument("PyramidBuildOptions::max_level must lie in [0, 20], got " +
                                std::to_string(*max_level));
  }
  if (imagery && elevation_type != TileDataType::kFloat32) {
    throw std::invalid_argument("PyramidBuildOptions::elevation_type applies to elevation only (imagery is rgba8)");
  }
  const TileFormat f = tile_format();
  if (f.type == TileDataType::kInt16 && !(scale > 0 && std::isfinite(scale))) {
    throw std::invalid_argument("PyramidBuildOptions::scale must be a positive number");
  }
  if (!f.valid()) {
    throw std::invalid_argument(std::string("PyramidBuildOptions::encoding ") + TileEncodingName(encoding) +
                                " cannot hold " + TileDataTypeName(f.type) +
                                " tiles (rgba8 and int16: png; float32: zstd, deflate or raw)");
  }
  if (threads < 0) throw std::invalid_argument("PyramidBuildOptions::threads must be at least 1 (0: all cores)");
  if (force && resume) throw std::invalid_argument("give PyramidBuildOptions::force or PyramidBuildOptions::resume, not both");
  if (output.empty()) throw std::invalid_argument("no output path");
  if (partition) {
    if (partition->count < 1 || partition->count > PyramidPartition::kMaxPartitions) {
      throw std::invalid_argument("PyramidBuildOptions::partition: the count must lie in [1, " +
                                  std::to_string(PyramidPartition::kMaxPartitions) + "], got " +
                                  std::to_string(partition->count));
    }
    if (partition->index < 1 || partition->index > partition->count) {
      throw std::invalid_argument("PyramidBuildOptions::partition: the index must lie in [1, " +
                                  std::to_string(partition->count) + "], got " +
                                  std::to_string(partition->index));
    }
  }
}


std::string PartitionsPath(const std::string& output) { return output + ".partitions"; }

}  // namespace planet
