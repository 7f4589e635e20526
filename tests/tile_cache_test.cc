// The tile cache: bytes and decoded tiles equal the store's, the byte budget
// holds, concurrent readers agree, samples equal PyramidSampler's (so they
// are continuous across tile and face edges), and profiles follow the
// geodesic.
#include "planet/tile_cache.h"

#include <gtest/gtest.h>
#include <zlib.h>
#include <unistd.h>

#include <atomic>
#include <cmath>
#include <filesystem>
#include <random>
#include <thread>

#include "planet/pyramid.h"
#include "planet/raster.h"
#include "test_pyramid.h"

namespace planet {
namespace {

namespace fs = std::filesystem;

// One global elevation pyramid of ETOPO5 (64 px tiles, levels 0..2), built
// once for all tests.
class TileCacheTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = testing::SuiteDir("tile_cache");
    global_ = testing::BuildEtopoPyramid((dir_ / "global").string(), Mapping(MappingMethod::kQsc));
  }
  static void TearDownTestSuite() {
    global_.reset();
    fs::remove_all(dir_);
  }
  static fs::path dir_;
  static std::shared_ptr<const TileStore> global_;
};
fs::path TileCacheTest::dir_;
std::shared_ptr<const TileStore> TileCacheTest::global_;

TEST_F(TileCacheTest, BytesAndImagesEqualTheStoresAndTagsAreStrong) {
  TileCache cache(global_, 64 << 20);
  for (std::uint64_t id : global_->TileIds(2)) {
    const TileKey key = TileKey::FromId(id);
    const auto bytes = cache.Bytes(key);
    ASSERT_TRUE(bytes);
    EXPECT_EQ(bytes->bytes, *global_->ReadBytes(key));
    const auto crc = static_cast<std::uint32_t>(crc32(0, bytes->bytes.data(),
                                                      static_cast<uInt>(bytes->bytes.size())));
    EXPECT_EQ(bytes->etag, StrongETag(global_->generation(), bytes->bytes.size(), crc));
    EXPECT_EQ(bytes->etag.substr(1, 9), global_->generation() + "-");
    EXPECT_EQ(bytes->etag.front(), '"');
    EXPECT_EQ(bytes->etag.back(), '"');
    const auto image = cache.Image(key);
    ASSERT_TRUE(image);
    EXPECT_EQ(image->values.size(), global_->ReadTile(key)->values.size());
  }
  // Different bytes, different tags; a second read is a hit.
  const auto a = cache.Bytes(TileKey(0, 2, 1, 1)), b = cache.Bytes(TileKey(0, 2, 1, 2));
  EXPECT_NE(a->etag, b->etag);
  const TileCacheStats before = cache.stats();
  EXPECT_EQ(cache.Bytes(TileKey(0, 2, 1, 1)), a);
  EXPECT_EQ(cache.stats().hits, before.hits + 1);
  EXPECT_EQ(StrongETag("", 0, 0), "\"0-00000000\"");
  EXPECT_EQ(StrongETag("1becd671", 0x4a2, 0xdeadbeef), "\"1becd671-4a2-deadbeef\"");
}

TEST_F(TileCacheTest, AbsentTilesAreNullAndRemembered) {
  TileCache cache(global_, 1 << 20);
  EXPECT_EQ(cache.Bytes(TileKey(3, 5, 7, 7)), nullptr);  // level 5: not in the pyramid
  EXPECT_EQ(cache.Image(TileKey(3, 5, 7, 7)), nullptr);
  const std::uint64_t misses = cache.stats().misses;
  EXPECT_EQ(cache.Bytes(TileKey(3, 5, 7, 7)), nullptr);
  EXPECT_EQ(cache.stats().misses, misses);  // answered from the cache
}

TEST_F(TileCacheTest, StaysWithinItsByteBudgetAndEvictsLeastRecentlyUsed) {
  // Each level-2 tile's bytes are tens of kilobytes; 16 shards of 64 KiB.
  const std::size_t budget = 16 * 64 * 1024;
  TileCache cache(global_, budget);
  std::size_t payload = 0;
  for (std::uint64_t id : global_->TileIds(2)) {
    payload += cache.Bytes(TileKey::FromId(id))->bytes.size();
    EXPECT_LE(cache.stats().bytes, budget);
  }
  const TileCacheStats s = cache.stats();
  EXPECT_GT(payload, budget);  // the test needs more than fits
  EXPECT_GT(s.evictions, 0u);
  EXPECT_LE(s.bytes, budget);
  EXPECT_GT(s.bytes, budget / 4);  // and it is used
  // A tile read again right away stays (most recently used).
  const TileKey hot(5, 2, 3, 0);
  cache.Bytes(hot);
  const std::uint64_t misses = cache.stats().misses;
  cache.Bytes(hot);
  EXPECT_EQ(cache.stats().misses, misses);
  // A zero budget keeps nothing but still answers.
  TileCache none(global_, 0);
  EXPECT_TRUE(none.Bytes(hot));
  EXPECT_EQ(none.stats().entries, 0u);
}

TEST_F(TileCacheTest, ConcurrentReadersGetTheStoresTiles) {
  TileCache cache(global_, 512 * 1024);  // small: evictions race with reads
  std::vector<std::uint64_t> ids;
  for (int l = 0; l <= 2; ++l) {
    for (std::uint64_t id : global_->TileIds(l)) ids.push_back(id);
  }
  std::vector<std::vector<std::uint8_t>> expected;
  for (std::uint64_t id : ids) expected.push_back(*global_->ReadBytes(TileKey::FromId(id)));
  std::atomic<int> wrong{0};
  std::vector<std::thread> threads;
  for (int t = 0; t < 8; ++t) {
    threads.emplace_back([&, t] {
      std::mt19937 rng(t);
      for (int k = 0; k < 400; ++k) {
        const std::size_t i = rng() % ids.size();
        const TileKey key = TileKey::FromId(ids[i]);
        const auto b = cache.Bytes(key);
        if (!b || b->bytes != expected[i]) ++wrong;
        if (k % 8 == 0) {
          const auto img = cache.Image(key);
          if (!img || img->size != 66) ++wrong;
        }
      }
    });
  }
  for (auto& th : threads) th.join();
  EXPECT_EQ(wrong.load(), 0);
  EXPECT_LE(cache.stats().bytes, 512u * 1024);
}

TEST_F(TileCacheTest, SamplesEqualThePyramidSamplersEverywhere) {
  TileCache cache(global_, 64 << 20);
  PyramidSampler sampler(*global_);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> lat(-90, 90), lon(-180, 180);
  std::vector<LatLon> places;
  for (int k = 0; k < 500; ++k) places.push_back({lat(rng), lon(rng)});
  // Cube edges and corners, poles and the antimeridian.
  places.push_back({90, 0});
  places.push_back({-90, 0});
  places.push_back({0, 180});
  places.push_back({0, -45});
  places.push_back({35.26438968, 45});
  for (int level = 0; level <= 2; ++level) {
    const std::vector<PyramidSample> many = cache.SampleMany(places, level);
    ASSERT_EQ(many.size(), places.size());
    for (std::size_t k = 0; k < places.size(); ++k) {
      const PyramidSample want = sampler.Sample(places[k].lat, places[k].lon, level);
      const PyramidSample one = cache.Sample(places[k].lat, places[k].lon, level);
      ASSERT_TRUE(one.valid);
      EXPECT_EQ(one.location.tile, want.location.tile);
      EXPECT_EQ(one.values, want.values);
      EXPECT_EQ(many[k].values, want.values);
    }
  }
  EXPECT_THROW(cache.Sample(91, 0), std::invalid_argument);
  EXPECT_THROW(cache.Sample(0, 0, 3), std::invalid_argument);
  EXPECT_THROW(cache.Sample(0, std::nan("")), std::invalid_argument);
}

TEST_F(TileCacheTest, ProfilesFollowTheGeodesicAndSampleAlongIt) {
  TileCache cache(global_, 64 << 20);
  const Body body;
  // Across face edges and the antimeridian.
  const LatLon from{-10, 170}, to{60, -120};
  const int n = 41;
  const std::vector<ProfilePoint> p = cache.Profile(from, to, n);
  ASSERT_EQ(p.size(), static_cast<std::size_t>(n));
  const double total = body.GeodesicDistance(from, to);
  EXPECT_NEAR(p.back().distance_m, total, 1e-6);
  EXPECT_EQ(p.front().place.lat, from.lat);
  EXPECT_EQ(p.back().place.lon, to.lon);
  for (int k = 0; k < n; ++k) {
    EXPECT_NEAR(p[k].distance_m, total * k / (n - 1), 1e-6);
    // Each point lies on the geodesic: its distances to both ends add up.
    EXPECT_NEAR(body.GeodesicDistance(from, p[k].place) + body.GeodesicDistance(p[k].place, to),
                total, 1e-3);
    const PyramidSample s = cache.Sample(p[k].place.lat, p[k].place.lon);
    EXPECT_EQ(p[k].sample.values, s.values);
  }
  // A sphere's geodesic is the great circle: a quarter of the equator.
  const Body sphere = Body::Sphere(1000);
  std::vector<double> d;
  const auto eq = sphere.GeodesicPoints({0, 0}, {0, 90}, 3, &d);
  EXPECT_NEAR(eq[1].lat, 0, 1e-12);
  EXPECT_NEAR(eq[1].lon, 45, 1e-12);
  EXPECT_NEAR(d[2], 1000 * M_PI / 2, 1e-9);
  EXPECT_THROW(cache.Profile(from, to, 1), std::invalid_argument);
  EXPECT_THROW(cache.Profile(from, to, TileCache::kMaxProfilePoints + 1), std::invalid_argument);
  EXPECT_THROW(cache.Profile({95, 0}, to, 10), std::invalid_argument);
}

TEST(TileCache, RefusesANullStore) {
  EXPECT_THROW(TileCache(nullptr, 1), std::invalid_argument);
}

}  // namespace
}  // namespace planet
