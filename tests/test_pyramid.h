// Small real pyramids for tests that read pyramids (the tile cache, the
// server): built once per test program from the shipped ETOPO5 relief.
#pragma once

#include <unistd.h>

#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "planet/pyramid.h"
#include "planet/raster.h"
#include "planet/store.h"

namespace planet::testing {

/// A fresh directory for a whole test suite: temp/planet_<name>_<pid>.
inline std::filesystem::path SuiteDir(const std::string& name) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() /
                                    ("planet_" + name + "_" + std::to_string(getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

/// Every tile's stored bytes in the pyramid at `pyramid`, by tile id: for
/// byte-identity checks between pyramids.
inline std::map<std::uint64_t, std::vector<std::uint8_t>> TileBytes(const std::string& pyramid) {
  const auto store = TileStore::Open(pyramid);
  std::map<std::uint64_t, std::vector<std::uint8_t>> out;
  for (int l = 0; l <= store->manifest().max_level; ++l) {
    for (std::uint64_t id : store->TileIds(l)) out[id] = *store->ReadBytes(TileKey::FromId(id));
  }
  return out;
}

/// Builds the global ETOPO5 elevation pyramid at `output` (64 px tiles,
/// border 1, levels 0..max_level, float32 zstd) and opens it.
inline std::shared_ptr<const TileStore> BuildEtopoPyramid(const std::string& output,
                                                          const Mapping& mapping = Mapping(),
                                                          int max_level = 2) {
  auto source = RasterSource::Open(std::string(PLANET_DATA_DIR) + "/etopo5.tif");
  PyramidBuildOptions o;
  o.output = output;
  o.layout = {64, 1};
  o.max_level = max_level;
  o.threads = 2;
  BuildPyramid(*source, Body(), mapping, o);
  return std::shared_ptr<const TileStore>(TileStore::Open(output));
}

}  // namespace planet::testing
