// A pyramid's tile index (docs/formats.md, "Directory"): which tiles exist,
// each one's stored size and CRC-32 (format version 3) and value range.
// Directory pyramids keep it as tile_index.tsv; versions 1 and 2 kept only
// the ranges of elevation tiles, in tile_ranges.tsv, which is read into the
// same structure without sizes and checksums.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "planet/store.h"

namespace planet::detail {

/// One tile of the index.
struct TileIndexEntry {
  std::uint64_t id = 0;
  std::uint64_t size = 0;     ///< stored bytes (format version 3)
  std::uint32_t crc32 = 0;    ///< CRC-32 of the stored bytes (format version 3)
  TileValueRange range;       ///< elevation; NaN, NaN for imagery or no data
};

/// The index, sorted by tile id.
class TileIndex {
 public:
  TileIndex() = default;
  /// Whether entries carry sizes and checksums (tile_index.tsv).
  bool checked() const { return checked_; }
  /// The entry of `id`, or null when the index lacks it.
  const TileIndexEntry* Find(std::uint64_t id) const;
  /// The ids of `level`, ascending.
  std::vector<std::uint64_t> Ids(int level) const;
  const std::vector<TileIndexEntry>& entries() const { return entries_; }

  /// Parses tile_index.tsv ("F/L/X/Y\\tsize\\tcrc32\\tmin\\tmax" lines) of a
  /// pyramid of `manifest`: keys within its levels, sizes within
  /// MaxTileBytes, no key twice. Throws InputError naming `what` and the
  /// line.
  static TileIndex ParseChecked(std::string_view text, const PyramidManifest& manifest,
                                const std::string& what);
  /// Parses the ranges-only tile_ranges.tsv ("F/L/X/Y\\tmin\\tmax") of
  /// versions 1 and 2.
  static TileIndex ParseRanges(std::string_view text, const std::string& what);
  /// tile_index.tsv's text for `entries` (sorted by id here).
  static std::string Format(std::vector<TileIndexEntry> entries);

 private:
  std::vector<TileIndexEntry> entries_;
  bool checked_ = false;
};

}  // namespace planet::detail
