// planet-view: which tiles of one pyramid are resident in its GPU texture
// pool, in which layer, with an LRU budget.
//
// It only keeps the books (no GL): the renderer uploads a loaded tile
// into the layer Insert gives it. Each frame marks the tiles it draws with
// Touch; Insert then reuses a free layer or evicts the least recently used
// tile that the current frame does not use. Pinned tiles (level 0, the
// stand-in of last resort) are never evicted.
#pragma once

#include <cstdint>
#include <optional>
#include <unordered_map>
#include <unordered_set>
#include <vector>

#include "planet/store.h"
#include "planet/tile.h"

namespace planet::view {

/// A resident tile: its texture layer and the range of its values.
struct ResidentTile {
  TileKey key;
  int layer = 0;            ///< layer of the pyramid's texture array
  TileValueRange range;     ///< elevation: the heights it draws (LoadedTile::range)
  std::uint64_t last_used = 0;  ///< the last frame that drew it
  bool pinned = false;      ///< never evicted
};

/// The residency books of one pyramid's texture pool of `capacity` layers.
class TileResidency {
 public:
  /// The books of a pool of `capacity` >= 1 layers.
  explicit TileResidency(int capacity);

  int capacity() const { return capacity_; }
  /// Tiles resident now.
  std::size_t size() const { return tiles_.size(); }
  /// Tiles evicted so far.
  std::uint64_t evictions() const { return evictions_; }

  /// The resident tile `key`, or null.
  const ResidentTile* Find(const TileKey& key) const;
  /// The resident tile deepest among `key` and its ancestors at levels at
  /// most `max_level`, or null when none is resident.
  const ResidentTile* FindDeepest(const TileKey& key, int max_level) const;
  /// Whether the pyramid is known to lack `key`.
  bool IsAbsent(const TileKey& key) const { return absent_.count(key.id()) != 0; }
  /// Records that the pyramid lacks `key`.
  void MarkAbsent(const TileKey& key) { absent_.insert(key.id()); }

  /// Makes `key` resident with `range` and returns its layer: a free one,
  /// else the layer of the least recently used unpinned tile not used in
  /// `frame` (evicted). nullopt when every layer is pinned or used in
  /// `frame`. A key already resident keeps its layer.
  std::optional<int> Insert(const TileKey& key, const TileValueRange& range, bool pinned,
                            std::uint64_t frame);
  /// Marks `key` (resident) as used in `frame`.
  void Touch(const TileKey& key, std::uint64_t frame);

 private:
  int capacity_;
  std::unordered_map<std::uint64_t, ResidentTile> tiles_;
  std::vector<int> free_layers_;
  std::unordered_set<std::uint64_t> absent_;
  std::uint64_t evictions_ = 0;
};

}  // namespace planet::view
