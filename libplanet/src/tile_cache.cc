#include "planet/tile_cache.h"

#include <cmath>
#include <cstdio>
#include <list>
#include <mutex>
#include <stdexcept>
#include <unordered_map>

#include "pyramid_sample.h"

namespace planet {

std::string StrongETag(std::string_view generation, std::size_t size, std::uint32_t crc32) {
  char text[48];
  std::snprintf(text, sizeof text, "%zx-%08x\"", size, static_cast<unsigned>(crc32));
  std::string tag = "\"";
  if (!generation.empty()) tag.append(generation).push_back('-');
  return tag + text;
}

namespace {

constexpr int kShardCount = 16;

// Which shard holds a key: tile ids of one level differ in their low bits
// only after the level's sentinel, so mix the bits before taking a shard.
std::size_t ShardOf(std::uint64_t key) {
  key ^= key >> 33;
  key *= 0xff51afd7ed558ccdULL;
  key ^= key >> 33;
  return static_cast<std::size_t>(key % kShardCount);
}

}  // namespace

// One cached thing: a tile's stored bytes or its decoded pixels (either may
// be null: the tile is absent).
struct TileCache::Entry {
  std::shared_ptr<const StoredTile> stored;
  std::shared_ptr<const TileImage> image;
  std::size_t charge = kEntryOverhead;
};

struct TileCache::Shard {
  using Key = std::pair<std::uint64_t, bool>;  // (tile id, decoded)
  struct KeyHash {
    std::size_t operator()(const Key& k) const {
      return std::hash<std::uint64_t>()(k.first) ^ (k.second ? 0x9e3779b97f4a7c15ULL : 0);
    }
  };
  using Lru = std::list<std::pair<Key, std::shared_ptr<const Entry>>>;  // most recent first

  std::mutex mutex;
  Lru lru;
  std::unordered_map<Key, Lru::iterator, KeyHash> index;
  std::size_t bytes = 0;
};

TileCache::TileCache(std::shared_ptr<const TileStore> store, std::size_t byte_budget)
    : store_(store ? std::move(store)
                   : throw std::invalid_argument("TileCache needs a tile store, not null")),
      body_(store_->manifest().GetBody()),
      mapping_(store_->manifest().GetMapping()),
      budget_(byte_budget),
      shards_(std::make_unique<Shard[]>(kShardCount)) {}

TileCache::~TileCache() = default;

std::shared_ptr<const TileCache::Entry> TileCache::Lookup(std::uint64_t key, bool decoded) const {
  Shard& shard = shards_[ShardOf(key)];
  const Shard::Key k{key, decoded};
  {
    std::lock_guard<std::mutex> lock(shard.mutex);
    auto it = shard.index.find(k);
    if (it != shard.index.end()) {
      shard.lru.splice(shard.lru.begin(), shard.lru, it->second);
      hits_.fetch_add(1, std::memory_order_relaxed);
      return it->second->second;
    }
  }
  misses_.fetch_add(1, std::memory_order_relaxed);

  // Read outside the lock: a slow store read must not block the shard.
  auto entry = std::make_shared<Entry>();
  const TileKey tile = TileKey::FromId(key);
  if (decoded) {
    // Decode from the cached bytes when they are there (the server often
    // holds them), else straight from the store.
    std::shared_ptr<const StoredTile> stored = Bytes(tile);
    if (stored) {
      auto image = std::make_shared<TileImage>(
          DecodeTile(manifest().format, stored->bytes, "tile " + tile.ToString()));
      entry->charge += image->values.size() * sizeof(float);
      entry->image = std::move(image);
    }
  } else {
    // The store checked the bytes against its index and gives their CRC-32.
    std::optional<StoredBytes> bytes = store_->Read(tile);
    if (bytes) {
      auto stored = std::make_shared<StoredTile>();
      stored->etag = StrongETag(store_->generation(), bytes->bytes.size(), bytes->crc32);
      stored->bytes = std::move(bytes->bytes);
      entry->charge += stored->bytes.size() + stored->etag.size();
      entry->stored = std::move(stored);
    }
  }

  const std::size_t shard_budget = budget_ / kShardCount;
  if (entry->charge > shard_budget) return entry;  // too big to keep
  std::lock_guard<std::mutex> lock(shard.mutex);
  auto it = shard.index.find(k);
  if (it != shard.index.end()) {  // another thread stored it meanwhile
    shard.lru.splice(shard.lru.begin(), shard.lru, it->second);
    return it->second->second;
  }
  shard.lru.emplace_front(k, entry);
  shard.index.emplace(k, shard.lru.begin());
  shard.bytes += entry->charge;
  while (shard.bytes > shard_budget) {
    const auto& victim = shard.lru.back();
    shard.bytes -= victim.second->charge;
    shard.index.erase(victim.first);
    shard.lru.pop_back();
    evictions_.fetch_add(1, std::memory_order_relaxed);
  }
  return entry;
}

std::shared_ptr<const StoredTile> TileCache::Bytes(const TileKey& tile) const {
  return Lookup(tile.id(), false)->stored;
}

std::shared_ptr<const TileImage> TileCache::Image(const TileKey& tile) const {
  return Lookup(tile.id(), true)->image;
}

int TileCache::CheckLevel(std::optional<int> level) const {
  const PyramidManifest& m = manifest();
  const int l = level.value_or(m.max_level);
  if (l < m.min_level || l > m.max_level) {
    throw std::invalid_argument("level " + std::to_string(l) + " is outside the pyramid's " +
                                std::to_string(m.min_level) + ".." + std::to_string(m.max_level));
  }
  return l;
}

PyramidSample TileCache::Sample(double lat, double lon, std::optional<int> level) const {
  const int l = CheckLevel(level);
  const PixelLocation location = LocatePixel(body_, mapping_, lat, lon, l, manifest().format.layout);
  const std::shared_ptr<const TileImage> tile = Image(location.tile);
  return InterpolateSample(manifest(), location, tile.get());
}

std::vector<PyramidSample> TileCache::SampleMany(std::span<const LatLon> places,
                                                 std::optional<int> level) const {
  const int l = CheckLevel(level);
  if (places.size() > static_cast<std::size_t>(kMaxProfilePoints)) {
    throw std::invalid_argument(std::to_string(places.size()) + " places exceed the limit of " +
                                std::to_string(kMaxProfilePoints) + " per call");
  }
  std::vector<PixelLocation> locations;
  locations.reserve(places.size());
  for (const LatLon& p : places) {
    locations.push_back(LocatePixel(body_, mapping_, p.lat, p.lon, l, manifest().format.layout));
  }
  std::vector<PyramidSample> out;
  out.reserve(places.size());
  // Neighbouring places usually share a tile: keep the last one at hand.
  std::uint64_t last_id = 0;
  std::shared_ptr<const TileImage> last;
  for (const PixelLocation& location : locations) {
    const std::uint64_t id = location.tile.id();
    if (id != last_id || out.empty()) {
      last = Image(location.tile);
      last_id = id;
    }
    out.push_back(InterpolateSample(manifest(), location, last.get()));
  }
  return out;
}

std::vector<ProfilePoint> TileCache::Profile(const LatLon& from, const LatLon& to, int n,
                                             std::optional<int> level) const {
  if (n < 2 || n > kMaxProfilePoints) {
    throw std::invalid_argument("a profile takes 2.." + std::to_string(kMaxProfilePoints) +
                                " points, not " + std::to_string(n));
  }
  CheckLevel(level);
  std::vector<double> distances;
  const std::vector<LatLon> places = body_.GeodesicPoints(from, to, n, &distances);
  std::vector<PyramidSample> samples = SampleMany(places, level);
  std::vector<ProfilePoint> out(places.size());
  for (std::size_t k = 0; k < places.size(); ++k) {
    out[k].distance_m = distances[k];
    out[k].place = places[k];
    out[k].sample = std::move(samples[k]);
  }
  return out;
}

TileCacheStats TileCache::stats() const {
  TileCacheStats s;
  s.hits = hits_.load(std::memory_order_relaxed);
  s.misses = misses_.load(std::memory_order_relaxed);
  s.evictions = evictions_.load(std::memory_order_relaxed);
  s.budget = budget_;
  for (int i = 0; i < kShardCount; ++i) {
    std::lock_guard<std::mutex> lock(shards_[i].mutex);
    s.entries += shards_[i].index.size();
    s.bytes += shards_[i].bytes;
  }
  return s;
}

}  // namespace planet
