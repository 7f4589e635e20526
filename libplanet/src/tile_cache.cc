#include "planet/tile_cache.h"

#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <utility>

#include "byte_lru.h"
#include "pyramid_sample.h"

namespace planet {

std::string StrongETag(std::string_view generation, std::size_t size, std::uint32_t crc32) {
  char text[48];
  std::snprintf(text, sizeof text, "%zx-%08x\"", size, static_cast<unsigned>(crc32));
  std::string tag = "\"";
  if (!generation.empty()) tag.append(generation).push_back('-');
  return tag + text;
}

// One cached thing: a tile's stored bytes or its decoded pixels (a null
// value: the tile is absent).
struct TileCache::Entry {
  std::shared_ptr<const StoredTile> stored;
  std::shared_ptr<const TileImage> image;
};

namespace {

using CacheKey = std::pair<std::uint64_t, bool>;  // (tile id, decoded)
struct CacheKeyHash {
  std::size_t operator()(const CacheKey& k) const {
    return std::hash<std::uint64_t>()(k.first) ^ (k.second ? 0x9e3779b97f4a7c15ULL : 0);
  }
};

}  // namespace

struct TileCache::Lru : internal::ByteLru<CacheKey, TileCache::Entry, CacheKeyHash> {
  using ByteLru::ByteLru;
};

TileCache::TileCache(std::shared_ptr<const TileStore> store, std::size_t byte_budget)
    : store_(store ? std::move(store)
                   : throw std::invalid_argument("TileCache needs a tile store, not null")),
      body_(store_->manifest().GetBody()),
      mapping_(store_->manifest().GetMapping()),
      lru_(std::make_unique<Lru>(byte_budget)) {}

TileCache::~TileCache() = default;

std::shared_ptr<const StoredTile> TileCache::Bytes(const TileKey& tile) const {
  const std::shared_ptr<const Entry> entry =
      lru_->GetOrLoad(CacheKey{tile.id(), false}, [&] {
        // The store checked the bytes against its index and gives their CRC-32.
        std::optional<StoredBytes> bytes = store_->Read(tile);
        std::size_t charge = kEntryOverhead;
        auto made = std::make_shared<Entry>();
        if (bytes) {
          auto stored = std::make_shared<StoredTile>();
          stored->etag = StrongETag(store_->generation(), bytes->bytes.size(), bytes->crc32);
          stored->bytes = std::move(bytes->bytes);
          charge += stored->bytes.capacity() + stored->etag.capacity();
          made->stored = std::move(stored);
        }
        return std::pair<std::shared_ptr<const Entry>, std::size_t>(std::move(made), charge);
      });
  return entry->stored;
}

std::shared_ptr<const TileImage> TileCache::Image(const TileKey& tile) const {
  const std::shared_ptr<const Entry> entry =
      lru_->GetOrLoad(CacheKey{tile.id(), true}, [&] {
        // Decode from the cached bytes when they are there (the server often
        // holds them: not counted as a lookup), else read the store without
        // caching the bytes too.
        std::shared_ptr<const StoredTile> stored;
        std::optional<StoredBytes> read;
        if (std::optional<std::shared_ptr<const Entry>> held =
                lru_->Find(CacheKey{tile.id(), false}, /*count=*/false)) {
          stored = *held ? (*held)->stored : nullptr;
        } else {
          read = store_->Read(tile);
        }
        const std::span<const std::uint8_t> bytes =
            stored ? std::span<const std::uint8_t>(stored->bytes)
                   : read ? std::span<const std::uint8_t>(read->bytes)
                          : std::span<const std::uint8_t>();
        std::size_t charge = kEntryOverhead;
        auto made = std::make_shared<Entry>();
        if (stored || read) {
          auto image = std::make_shared<TileImage>(
              DecodeTile(manifest().format, bytes, "tile " + tile.ToString()));
          charge += image->values.capacity() * sizeof(float);
          made->image = std::move(image);
        }
        return std::pair<std::shared_ptr<const Entry>, std::size_t>(std::move(made), charge);
      });
  return entry->image;
}

int TileCache::CheckLevel(std::optional<int> level) const { return SampleLevel(manifest(), level); }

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
  const internal::ByteLruStats l = lru_->stats();
  TileCacheStats s;
  s.hits = l.hits;
  s.joined = l.joins;
  s.misses = l.misses;
  s.evictions = l.evictions;
  s.entries = l.entries;
  s.bytes = l.bytes;
  s.budget = l.budget;
  return s;
}

}  // namespace planet
