// libplanet, private: the record of a build, what a pyramid's manifest keeps
// under "build" (docs/formats.md, "Manifest"): the options and inputs that
// decide its tiles. A resume, a partition and the merge compare it; `add`
// reads it back to build again as the first build did. One struct, one
// writer (a fixed key order, so that manifests are byte-identical across
// runs) and one reader.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "planet/mosaic.h"
#include "planet/pyramid.h"
#include "planet/raster.h"
#include "planet/resample.h"
#include "planet/store.h"
#include "planet/tile_codec.h"

namespace planet::detail {

struct BuildRecord {
  /// One input as the record lists it (its path is in the manifest's
  /// `inputs`, which a move of the files may change; these may not).
  struct Input {
    std::string crc32;         ///< 8 hex digits
    std::uint64_t size = 0;    ///< bytes
    std::string vertical = "unspecified";  ///< VerticalDatumName of the input's datum
    bool operator==(const Input&) const = default;
  };

  StoreFormat store = StoreFormat::kDirectory;
  ResampleFilter filter = ResampleFilter::kBilinear;
  int max_supersample = ResampleOptions{}.max_supersample;
  double max_coordinate_error = ResampleOptions{}.max_coordinate_error;
  bool linear_light = false;        ///< imagery filtered in linear light (sRGB)
  std::string input_crc32;          ///< the first input's
  std::uint64_t input_size = 0;     ///< the first input's, bytes
  std::string body;                 ///< Body::ToString
  std::string mapping;              ///< Mapping::ToString
  TileFormat format;                ///< layout, data type, encoding, int16 scale and offset
  int max_level = 0;
  bool max_level_chosen = true;     ///< ChooseMaxLevel picked max_level
  MosaicPriority priority = MosaicPriority::kLater;
  std::string output_vertical = "unspecified";  ///< VerticalDatumName of the heights' datum
  std::string geoid_crc32;          ///< of the geoid grid a conversion used; empty: none
  std::vector<Input> inputs;        ///< in the order applied
  /// RasterOpenOptions::extent the inputs without georeferencing were given.
  std::optional<Extent> extent;

  /// The record as JSON, keys in the fixed order of docs/formats.md.
  std::string ToJson() const;
  /// Reads a record ToJson wrote. Keys a pyramid of an older version lacks
  /// take the values that version used (the member defaults). Throws
  /// InputError naming `what` (the pyramid) when the text is not a record.
  static BuildRecord Parse(const std::string& text, const std::string& what);

  /// The options of a build that gives the tiles this record describes:
  /// store, layout, data type, encoding, scale, offset, filter and accuracy,
  /// and the maximum level where it was given rather than chosen (the
  /// rest: defaults).
  PyramidBuildOptions build_options() const;
  /// The mosaic options that open the inputs as this build did (priority,
  /// linear light, extent, output datum; `geoid_path` and the cache are the
  /// caller's).
  MosaicOptions mosaic_options(bool imagery) const;
};

/// Whether the build options texts `a` and `b` (manifests' "build", or
/// build.json) describe the same build: equal as JSON values (key order
/// aside). Text that is not JSON equals nothing.
bool SameBuild(const std::string& a, const std::string& b);

}  // namespace planet::detail
