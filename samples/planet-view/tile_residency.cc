#include "tile_residency.h"

#include <stdexcept>

namespace planet::view {

TileResidency::TileResidency(int capacity) : capacity_(capacity) {
  if (capacity < 1) throw std::invalid_argument("a tile cache needs at least one layer");
  for (int layer = capacity - 1; layer >= 0; --layer) free_layers_.push_back(layer);
}

const ResidentTile* TileResidency::Find(const TileKey& key) const {
  const auto it = tiles_.find(key.id());
  return it == tiles_.end() ? nullptr : &it->second;
}

const ResidentTile* TileResidency::FindDeepest(const TileKey& key, int max_level) const {
  for (int level = std::min(key.level(), max_level); level >= 0; --level) {
    if (const ResidentTile* t = Find(key.parent(level))) return t;
  }
  return nullptr;
}

std::optional<int> TileResidency::Insert(const TileKey& key, const TileValueRange& range, bool pinned,
                                     std::uint64_t frame) {
  if (auto it = tiles_.find(key.id()); it != tiles_.end()) {
    it->second.range = range;
    it->second.pinned = it->second.pinned || pinned;
    return it->second.layer;
  }
  int layer;
  if (!free_layers_.empty()) {
    layer = free_layers_.back();
    free_layers_.pop_back();
  } else {
    // The pool holds at most a few thousand layers: a scan is cheap against
    // the upload that follows.
    auto victim = tiles_.end();
    for (auto it = tiles_.begin(); it != tiles_.end(); ++it) {
      if (it->second.pinned || it->second.last_used >= frame) continue;
      if (victim == tiles_.end() || it->second.last_used < victim->second.last_used) victim = it;
    }
    if (victim == tiles_.end()) return std::nullopt;
    layer = victim->second.layer;
    tiles_.erase(victim);
    ++evictions_;
  }
  tiles_.emplace(key.id(), ResidentTile{key, layer, range, frame, pinned});
  return layer;
}

void TileResidency::Touch(const TileKey& key, std::uint64_t frame) {
  if (auto it = tiles_.find(key.id()); it != tiles_.end()) it->second.last_used = frame;
}

}  // namespace planet::view
