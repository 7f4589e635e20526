// libplanet: a thread-safe, byte-budgeted LRU cache in front of a TileStore,
// and the reads built on it (point samples, many points, geodesic profiles).
//
// This is how an engine, the server (`planet-tile serve`) and the renderer
// read a pyramid: open the store once, wrap it in one TileCache shared by
// every thread, and ask for tiles by key or values by place.
//
//   auto store = std::shared_ptr<const planet::TileStore>(planet::TileStore::Open("pyr"));
//   planet::TileCache cache(store, 256 << 20);          // 256 MiB budget
//   auto bytes = cache.Bytes(planet::TileKey(2, 5, 10, 12));  // stored bytes
//   planet::PyramidSample s = cache.Sample(46.55, 7.98);      // elevation
//
// Two kinds of entry share one budget: a tile's stored bytes (with a strong
// ETag), for Bytes(), and its decoded pixels, for Image() and the samples.
// Absent tiles are remembered too (kEntryOverhead bytes each), so repeated
// misses outside a regional pyramid's coverage cost no store read. Entries
// are charged their payload plus kEntryOverhead; after each insertion the
// least recently used entries are dropped until the total is within the
// budget (one budget for the whole cache). Threads that miss the same entry
// at the same moment share one read. An engine that streams tiles in the
// background uses TileStreamer (tile_stream.h), built on the same cache.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "planet/body.h"
#include "planet/mapping.h"
#include "planet/sample.h"
#include "planet/store.h"
#include "planet/tile.h"

namespace planet {

/// A tile's bytes as stored, shared and immutable.
struct StoredTile {
  std::vector<std::uint8_t> bytes;  ///< exactly what TileStore::Read returned
  /// A strong entity tag for these bytes in this generation of the pyramid:
  /// the quoted text "\"<generation>-<length hex>-<CRC-32 hex>\"" (RFC 9110
  /// section 8.8.3; "\"<length hex>-<CRC-32 hex>\"" for a store without a
  /// generation). Equal bytes of one generation give equal tags in any run.
  std::string etag;
};

/// The strong ETag StoredTile::etag holds for a tile of `size` bytes with
/// CRC-32 `crc32` in the generation `generation` (TileStore::generation()).
std::string StrongETag(std::string_view generation, std::size_t size, std::uint32_t crc32);

/// Counters of a TileCache, since it was made. A consistent snapshot of
/// each counter, not of all of them together.
struct TileCacheStats {
  // Every Bytes() or Image() call (and each tile a sample reads) counts
  // once, in exactly one of hits, joined and misses.
  std::uint64_t hits = 0;       ///< answered from the cache (absent tiles included)
  std::uint64_t joined = 0;     ///< waited for another thread's read of the same entry
  std::uint64_t misses = 0;     ///< read the store (and decoded, for Image)
  std::uint64_t evictions = 0;  ///< entries dropped to stay within the budget
  std::size_t entries = 0;      ///< entries held now
  std::size_t bytes = 0;        ///< bytes charged now (<= budget)
  std::size_t budget = 0;       ///< the byte budget
};

/// One point of a profile along a geodesic.
struct ProfilePoint {
  double distance_m = 0;  ///< metres along the geodesic from its start
  LatLon place;           ///< geodetic degrees
  PyramidSample sample;   ///< the pyramid's value there (see PyramidSample)
};

/// A thread-safe LRU cache of one pyramid's tiles with a byte budget.
///
/// Every method may be called from any number of threads at once. Returned
/// pointers stay valid however long the caller keeps them, even after the
/// entry is evicted (they share ownership). Threads that miss the same tile
/// at the same moment share one store read.
class TileCache {
 public:
  /// Per-entry bookkeeping charged on top of the payload, bytes.
  static constexpr std::size_t kEntryOverhead = 128;

  /// A cache of `store` holding at most `byte_budget` bytes (payload plus
  /// kEntryOverhead per entry). A single entry larger than the budget is
  /// returned but not kept. Throws
  /// InputError if the manifest's body or mapping is invalid, and
  /// std::invalid_argument for a null store.
  TileCache(std::shared_ptr<const TileStore> store, std::size_t byte_budget);
  ~TileCache();
  TileCache(const TileCache&) = delete;
  TileCache& operator=(const TileCache&) = delete;

  /// The store read through this cache.
  const TileStore& store() const { return *store_; }
  /// Its manifest.
  const PyramidManifest& manifest() const { return store_->manifest(); }
  /// The pyramid's body and mapping (from the manifest).
  const Body& body() const { return body_; }
  const Mapping& mapping() const { return mapping_; }

  /// The stored bytes of `tile` and their ETag; null when the pyramid has no
  /// such tile (including keys at levels it lacks or outside its coverage).
  /// Throws InputError when the store cannot be read.
  std::shared_ptr<const StoredTile> Bytes(const TileKey& tile) const;

  /// The decoded pixels of `tile` (DecodeTile), decoded from the cached bytes
  /// when Bytes() holds them, else read from the store (the bytes are then
  /// not cached: only the pixels are); null when absent. Throws
  /// InputError when the store cannot be read or the bytes do not decode.
  std::shared_ptr<const TileImage> Image(const TileKey& tile) const;

  /// The pyramid's value at geodetic (lat, lon) degrees at `level` (unset:
  /// the deepest), exactly as PyramidSampler::Sample computes it: bilinear
  /// between the four stored pixel centres around the place, continuous
  /// across tile and face edges. Throws std::invalid_argument for a latitude
  /// outside [-90, 90], a non-finite longitude or a level the pyramid lacks.
  PyramidSample Sample(double lat, double lon, std::optional<int> level = std::nullopt) const;

  /// Sample at each of `places`, in order (same errors; checks every place
  /// before reading any tile).
  std::vector<PyramidSample> SampleMany(std::span<const LatLon> places,
                                        std::optional<int> level = std::nullopt) const;

  /// `n` samples (n in [2, kMaxProfilePoints]) equally spaced along the
  /// shortest geodesic on the pyramid's body from `from` to `to` (a great
  /// circle on a sphere), both ends included (Body::GeodesicPoints).
  /// Throws std::invalid_argument for a bad n, place or level.
  std::vector<ProfilePoint> Profile(const LatLon& from, const LatLon& to, int n,
                                    std::optional<int> level = std::nullopt) const;
  /// The most points Profile and SampleMany accept in one call.
  static constexpr int kMaxProfilePoints = 100000;

  /// The counters.
  TileCacheStats stats() const;

 private:
  struct Entry;
  struct Lru;
  int CheckLevel(std::optional<int> level) const;

  std::shared_ptr<const TileStore> store_;
  Body body_;
  Mapping mapping_;
  std::unique_ptr<Lru> lru_;
};

}  // namespace planet
