// VerifyPyramid: every tile of a pyramid decoded and checked against the
// manifest, the index and its neighbours' shared borders.
#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <string>
#include <unordered_map>
#include <unordered_set>
#include <utility>
#include <vector>

#include "planet/pyramid.h"

#include "byte_lru.h"
#include "srgb.h"

namespace planet {
namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

bool SameBits(float a, float b) { return (a != a && b != b) || a == b; }

}  // namespace

std::vector<VerifyFault> VerifyPyramid(const TileStore& store, std::size_t max_faults) {
  std::vector<VerifyFault> faults;
  auto fault = [&](std::string msg) {
    if (faults.size() < max_faults) faults.push_back({std::move(msg)});
  };
  const PyramidManifest& m = store.manifest();
  const TileFormat& f = m.format;
  const int n = f.layout.tile_size, b = f.layout.border, size = f.stored_size();
  const int channels = f.channels();
  if (static_cast<int>(m.levels.size()) != m.max_level - m.min_level + 1) {
    fault("manifest: " + std::to_string(m.levels.size()) + " level entries for levels " +
          std::to_string(m.min_level) + ".." + std::to_string(m.max_level));
  }
  try {
    (void)m.GetBody();
    (void)m.GetMapping();
  } catch (const InputError& e) {
    fault(e.what());
  }
  // The tiles the manifest's coverage calls for, level by level.
  std::vector<std::vector<TileKey>> expected;
  try {
    expected = PyramidTiles(m.GetBody(), m.GetMapping(), Extent{m.west, m.south, m.east, m.north},
                            m.global, m.max_level);
    if (!m.global && m.inputs.size() > 1) {
      // A mosaic: the union of its inputs' tiles.
      for (auto& level : expected) level.clear();
      for (const ManifestInput& in : m.inputs) {
        const auto tiles = PyramidTiles(m.GetBody(), m.GetMapping(),
                                        Extent{in.west, in.south, in.east, in.north}, in.global,
                                        m.max_level);
        for (std::size_t l = 0; l < tiles.size(); ++l) {
          std::vector<TileKey> merged;
          std::set_union(expected[l].begin(), expected[l].end(), tiles[l].begin(), tiles[l].end(),
                         std::back_inserter(merged));
          expected[l].swap(merged);
        }
      }
    }
  } catch (const std::exception& e) {
    fault(std::string("manifest: cannot list the tiles of its coverage: ") + e.what());
  }
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  std::vector<std::uint64_t> coarser;
  for (int level = m.min_level; level <= m.max_level; ++level) {
    const std::vector<std::uint64_t> ids = store.TileIds(level);
    const auto entry = std::find_if(m.levels.begin(), m.levels.end(),
                                    [&](const LevelInfo& li) { return li.level == level; });
    if (entry == m.levels.end()) {
      fault("manifest: no entry for level " + std::to_string(level));
    } else if (entry->tiles != ids.size()) {
      fault("level " + std::to_string(level) + ": " + std::to_string(ids.size()) +
            " tiles stored, the manifest says " + std::to_string(entry->tiles));
    }
    if (static_cast<std::size_t>(level) < expected.size()) {
      std::vector<std::uint64_t> want;
      for (const TileKey& k : expected[level]) want.push_back(k.id());
      std::vector<std::uint64_t> missing, extra;
      std::set_difference(want.begin(), want.end(), ids.begin(), ids.end(),
                          std::back_inserter(missing));
      std::set_difference(ids.begin(), ids.end(), want.begin(), want.end(),
                          std::back_inserter(extra));
      for (std::size_t k = 0; k < missing.size() && k < 10; ++k) {
        fault("tile " + TileKey::FromId(missing[k]).ToString() + " is missing");
      }
      for (std::size_t k = 0; k < extra.size() && k < 10; ++k) {
        fault("tile " + TileKey::FromId(extra[k]).ToString() +
              " is not in the manifest's coverage");
      }
    }
    const std::uint64_t all = std::uint64_t{6} << (2 * level);
    if (m.global && ids.size() != all) {
      fault("level " + std::to_string(level) + ": " + std::to_string(ids.size()) + " of " +
            std::to_string(all) + " tiles of a global pyramid");
    }
    std::unordered_set<std::uint64_t> unreadable;  // faults already reported
    // Decoded tiles, a bounded cache (Hilbert order keeps neighbours near).
    // The library's LRU, charged one per tile: the last 256 tiles (absent
    // and unreadable ones remembered as null).
    internal::ByteLru<std::uint64_t, TileImage> cache(256);
    auto get = [&](const TileKey& key) -> std::shared_ptr<const TileImage> {
      return cache.GetOrLoad(key.id(), [&] {
        std::shared_ptr<const TileImage> img;
        if (std::binary_search(ids.begin(), ids.end(), key.id())) {
          try {
            auto t = store.ReadTile(key);
            if (t) img = std::make_shared<const TileImage>(std::move(*t));
          } catch (const InputError& e) {
            // Unreadable, corrupt (its index's size or CRC-32) or
            // undecodable: said once, here.
            fault(std::string(e.what()));
            unreadable.insert(key.id());
          }
        }
        return std::pair{img, std::size_t{1}};
      });
    };
    for (const std::uint64_t id : ids) {
      if (faults.size() >= max_faults) return faults;
      const TileKey key = TileKey::FromId(id);
      if (level > m.min_level && !std::binary_search(coarser.begin(), coarser.end(),
                                                     key.parent().id())) {
        fault("tile " + key.ToString() + ": its parent " + key.parent().ToString() +
              " is missing");
      }
      const auto img = get(key);
      if (!img) {
        if (!unreadable.count(id)) fault("tile " + key.ToString() + " is listed but absent");
        continue;
      }
      // Seams: every border pixel equals the interior pixel it copies.
      int bad = 0;
      for (int j = 0; j < size && bad == 0; ++j) {
        for (int i = 0; i < size && bad == 0; ++i) {
          if (i >= b && i < n + b && j >= b && j < n + b) continue;
          const BorderSource src = BorderSourcePixel(key, f.layout, i, j);
          const auto other = get(src.source);
          for (int c = 0; c < channels; ++c) {
            const float mine = img->at(i, j, c);
            // Where the source tile is absent, the border holds no data.
            const float theirs =
                other ? other->at(src.x + b, src.y + b, c) : (channels == 4 ? 0.0f : kNaN);
            if (!SameBits(mine, theirs)) {
              fault("tile " + key.ToString() + ": border pixel (" + std::to_string(i) + ", " +
                    std::to_string(j) + ") differs from " + src.source.ToString() +
                    " interior pixel (" + std::to_string(src.x) + ", " + std::to_string(src.y) +
                    ")");
              ++bad;
              break;
            }
          }
        }
      }
      if (m.kind == "elevation") {
        float tlo = std::numeric_limits<float>::infinity(), thi = -tlo;
        for (float v : img->values) {
          if (v == v) {
            tlo = std::min(tlo, v);
            thi = std::max(thi, v);
          }
        }
        if (tlo > thi) tlo = thi = kNaN;
        const auto rec = store.ValueRange(key);
        if (!rec || !SameBits(rec->min, tlo) || !SameBits(rec->max, thi)) {
          fault("tile " + key.ToString() + ": recorded value range does not match its pixels");
        }
        if (tlo == tlo) {
          lo = std::min(lo, double(tlo));
          hi = std::max(hi, double(thi));
        }
      }
    }
    coarser = ids;
  }
  if (m.kind == "elevation" && lo <= hi &&
      (static_cast<float>(m.value_min) != static_cast<float>(lo) ||
       static_cast<float>(m.value_max) != static_cast<float>(hi))) {
    fault("manifest: value_range does not match the tiles");
  }
  return faults;
}

}  // namespace planet
