// The library's tile sources and streamer (tile_source.h, tile_stream.h):
// the same tiles from a directory, an archive and a live `planet-tile serve`;
// one fetch per tile under concurrency; priorities; cancellation; the byte
// budget and pins; faults not cached; generations followed without mixing;
// samples without allocation equal TileCache's.
#include "planet/tile_stream.h"

#include <gtest/gtest.h>
#include <sys/stat.h>

#include <atomic>
#include <chrono>
#include <cstring>
#include <cmath>
#include <filesystem>
#include <map>
#include <random>
#include <thread>

#include "http_test_client.h"
#include "planet/tile_cache.h"
#include "test_pyramid.h"

namespace planet {
namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;

// A source that counts reads, can be slowed, can fail, and can publish a
// second generation: for the properties a real store cannot be made to show
// on demand.
class FakeGeneration final : public PyramidGeneration {
 public:
  FakeGeneration(const TileStore& store, std::string version, std::atomic<int>* reads,
                 std::atomic<int>* delay_ms, std::atomic<bool>* fail, std::atomic<bool>* hold)
      : PyramidGeneration(store.manifest(), std::move(version)),
        store_(store),
        reads_(reads),
        delay_ms_(delay_ms),
        fail_(fail),
        hold_(hold) {}
  mutable std::mutex order_mutex;
  mutable std::vector<TileKey> order;  // the keys read, in order
  std::optional<StoredBytes> Read(const TileKey& tile) const override {
    {
      std::lock_guard<std::mutex> lock(order_mutex);
      order.push_back(tile);
    }
    reads_->fetch_add(1);
    while (hold_->load()) std::this_thread::sleep_for(1ms);
    std::this_thread::sleep_for(std::chrono::milliseconds(delay_ms_->load()));
    if (fail_->load()) throw TileReadError(TileReadError::Kind::kUnavailable, "fake fault");
    return store_.Read(tile);
  }

 private:
  const TileStore& store_;
  std::atomic<int>* reads_;
  std::atomic<int>* delay_ms_;
  std::atomic<bool>* fail_;
  std::atomic<bool>* hold_;
};

class FakeSource final : public TileSource {
 public:
  explicit FakeSource(const TileStore& store) : store_(store) {
    current_ = std::make_shared<FakeGeneration>(store_, "aaaaaaaa", &reads, &delay_ms, &fail, &hold);
  }
  const std::string& name() const override { return name_; }
  std::shared_ptr<const PyramidGeneration> current() const override {
    std::lock_guard<std::mutex> lock(mutex_);
    return current_;
  }
  bool Refresh() override {
    std::lock_guard<std::mutex> lock(mutex_);
    if (next_version.empty() || next_version == current_->version()) return false;
    current_ = std::make_shared<FakeGeneration>(store_, next_version, &reads, &delay_ms, &fail, &hold);
    return true;
  }
  std::atomic<int> reads{0}, delay_ms{0};
  std::atomic<bool> fail{false};
  std::atomic<bool> hold{false};  // reads wait while set
  // Waits until `n` reads have begun.
  void WaitForReads(int n) const {
    while (reads.load() < n) std::this_thread::sleep_for(1ms);
  }
  std::string next_version;  // set before Refresh (from the test's thread)

 private:
  const TileStore& store_;
  std::string name_ = "fake";
  mutable std::mutex mutex_;
  std::shared_ptr<const PyramidGeneration> current_;
};

class TileStreamTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = testing::SuiteDir("tile_stream");
    store_ = testing::BuildEtopoPyramid((dir_ / "etopo").string());
  }
  static void TearDownTestSuite() {
    store_.reset();
    fs::remove_all(dir_);
  }
  static std::vector<TileKey> Keys(int level) {
    std::vector<TileKey> keys;
    for (std::uint64_t id : store_->TileIds(level)) keys.push_back(TileKey::FromId(id));
    return keys;
  }
  static std::size_t DecodedCharge() {
    const TileLayout& l = store_->manifest().format.layout;
    const int n = l.tile_size + 2 * l.border;
    return TileStreamer::kEntryOverhead + static_cast<std::size_t>(n) * n * sizeof(float);
  }
  static fs::path dir_;
  static std::shared_ptr<const TileStore> store_;
};
fs::path TileStreamTest::dir_;
std::shared_ptr<const TileStore> TileStreamTest::store_;

TEST_F(TileStreamTest, TilesEqualTheStoresFromDirectoryArchiveAndServer) {
  // The archive: the same build written as SQLite.
  auto source = RasterSource::Open(std::string(PLANET_DATA_DIR) + "/etopo5.tif");
  PyramidBuildOptions o;
  o.output = (dir_ / "etopo.sqlite").string();
  o.store = StoreFormat::kArchive;
  o.layout = {64, 1};
  o.max_level = 2;
  o.threads = 2;
  BuildPyramid(*source, Body(), Mapping(), o);

  testing::ServerProcess server({(dir_ / "etopo").string(), "--port", "0", "--threads", "2"});
  ASSERT_GT(server.port(), 0) << server.output();
  const std::string url = "http://127.0.0.1:" + std::to_string(server.port());

  for (const std::string& where : {(dir_ / "etopo").string(), o.output, url, url + "/"}) {
    SCOPED_TRACE(where);
    TileStreamer streamer(OpenTileSource(where), {.threads = 3});
    // The archive's manifest says "store": "archive", so its generation differs.
    const auto expected_store = where == o.output ? TileStore::Open(o.output) : nullptr;
    const TileStore& expected_manifest = expected_store ? *expected_store : *store_;
    EXPECT_EQ(streamer.generation()->version(), expected_manifest.generation());
    EXPECT_EQ(streamer.generation()->manifest().ToJson(), expected_manifest.manifest().ToJson());
    std::vector<TileRequest> requests;
    for (const TileKey& key : Keys(2)) requests.push_back(streamer.Request(key, 1));
    for (TileRequest& r : requests) {
      const auto tile = r.Wait();
      ASSERT_TRUE(tile) << r.error();
      ASSERT_TRUE(tile->present);
      const TileImage expected = *store_->ReadTile(r.key());
      ASSERT_EQ(tile->image.values.size(), expected.values.size());
      EXPECT_EQ(0, std::memcmp(tile->image.values.data(), expected.values.data(),
                               expected.values.size() * sizeof(float)));
      const auto range = store_->ValueRange(r.key());
      EXPECT_EQ(tile->range.min, range->min);
      EXPECT_EQ(tile->range.max, range->max);
      EXPECT_EQ(tile->stored_bytes, store_->ReadBytes(r.key())->size());
    }
    // A key at a level the pyramid lacks is absent, not an error.
    const auto absent = streamer.Get(TileKey(0, 3, 1, 1));
    EXPECT_FALSE(absent->present);
    EXPECT_TRUE(absent->image.values.empty());
  }
}

TEST_F(TileStreamTest, ServerErrorsNameTheUrl) {
  try {
    OpenHttpSource("http://127.0.0.1:1");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("http://127.0.0.1:1: cannot reach the server (http://127.0.0.1:1/metadata: cannot connect: "),
              std::string::npos)
        << e.what();
  }
  for (const char* bad : {"https://x", "http://", "http://a:b", "http://a:0", "http://u@a:80"}) {
    EXPECT_THROW(OpenHttpSource(bad), InputError) << bad;
  }
}

// Keep-alive connections the server closed while idle are replaced, however
// many of them the pool holds.
TEST_F(TileStreamTest, HttpReadsSurviveConnectionsTheServerClosed) {
  testing::ServerProcess server({(dir_ / "etopo").string(), "--port", "0", "--threads", "2",
                                 "--timeout", "1"});
  ASSERT_GT(server.port(), 0) << server.output();
  TileStreamer streamer(OpenHttpSource("http://127.0.0.1:" + std::to_string(server.port())),
                        {.byte_budget = 0, .threads = 4});  // nothing cached: every Get reads
  std::vector<TileRequest> r;
  for (const TileKey& key : Keys(2)) r.push_back(streamer.Request(key));
  for (TileRequest& q : r) ASSERT_TRUE(q.Wait()) << q.error();  // several connections pooled
  std::this_thread::sleep_for(2500ms);  // the server closes them all
  for (const TileKey& key : Keys(1)) {
    const auto t = streamer.Get(key);
    EXPECT_TRUE(t->present) << key.ToString();
  }
  EXPECT_EQ(streamer.stats().failed, 0u);
}

TEST_F(TileStreamTest, ManyThreadsOnTheSameTilesReadEachOnce) {
  auto fake = std::make_shared<FakeSource>(*store_);
  fake->delay_ms = 20;  // long enough for every thread to ask during the read
  TileStreamer streamer(fake, {.threads = 4});
  const std::vector<TileKey> keys = Keys(1);  // 24 tiles
  std::vector<std::thread> threads;
  std::atomic<int> wrong{0};
  for (int t = 0; t < 16; ++t) {
    threads.emplace_back([&, t] {
      for (std::size_t k = 0; k < keys.size(); ++k) {
        const TileKey& key = keys[(k + t) % keys.size()];
        const auto tile = streamer.Get(key);
        if (!tile->present || tile->key != key) wrong.fetch_add(1);
      }
    });
  }
  for (std::thread& t : threads) t.join();
  EXPECT_EQ(wrong.load(), 0);
  EXPECT_EQ(fake->reads.load(), static_cast<int>(keys.size()));  // one fetch per tile
  const TileStreamerStats s = streamer.stats();
  EXPECT_EQ(s.requests, 16u * keys.size());
  EXPECT_EQ(s.hits + s.joined + s.fetches, s.requests);
  EXPECT_EQ(s.fetches, keys.size());
  EXPECT_EQ(s.loaded, keys.size());
  EXPECT_GT(s.joined, 0u);
  EXPECT_EQ(s.entries, keys.size());
  EXPECT_EQ(s.bytes, keys.size() * DecodedCharge());
  EXPECT_EQ(s.queued + s.reading, 0u);
}

TEST_F(TileStreamTest, HigherPrioritiesAreReadFirstAndCancelledOnesNever) {
  auto fake = std::make_shared<FakeSource>(*store_);
  TileStreamer streamer(fake, {.threads = 1});
  const std::vector<TileKey> keys = Keys(2);
  // The first occupies the worker; the rest queue up behind it.
  fake->hold = true;
  TileRequest first = streamer.Request(keys[0], 0);
  fake->WaitForReads(1);
  std::vector<TileRequest> queued;
  for (int k = 1; k <= 8; ++k) queued.push_back(streamer.Request(keys[k], k));  // 8 is highest
  queued[2].Cancel();                 // keys[3]
  queued[0].SetPriority(100);         // keys[1] jumps ahead
  queued[4].Cancel();                 // keys[5]
  EXPECT_EQ(queued[2].status(), TileRequestStatus::kCancelled);
  fake->hold = false;
  for (TileRequest& r : queued) r.Wait();
  const auto& g = static_cast<const FakeGeneration&>(*streamer.generation());
  std::vector<TileKey> order;
  {
    std::lock_guard<std::mutex> lock(g.order_mutex);
    order.assign(g.order.begin() + 1, g.order.end());  // after keys[0]
  }
  ASSERT_EQ(order.size(), 6u);
  EXPECT_EQ(order[0], keys[1]);  // raised to 100
  EXPECT_EQ(order[1], keys[8]);
  EXPECT_EQ(order[2], keys[7]);
  EXPECT_EQ(order[3], keys[6]);
  EXPECT_EQ(order[4], keys[5 - 1]);  // keys[4]
  EXPECT_EQ(order[5], keys[2]);
  EXPECT_EQ(first.Wait()->key, keys[0]);
  EXPECT_EQ(fake->reads.load(), 7);  // 9 asked, 2 cancelled before their read
  const TileStreamerStats s = streamer.stats();
  EXPECT_EQ(s.cancelled, 2u);
  EXPECT_EQ(queued[2].tile(), nullptr);
  // A cancelled fetch that another request still wants goes on.
  TileRequest a = streamer.Request(keys[20], 0), b = streamer.Request(keys[20], 0);
  a.Cancel();
  EXPECT_TRUE(b.Wait()->present);
  EXPECT_EQ(a.status(), TileRequestStatus::kCancelled);
}

TEST_F(TileStreamTest, TheBudgetHoldsWithinOneTileAndPinsStay) {
  auto fake = std::make_shared<FakeSource>(*store_);
  const std::size_t charge = DecodedCharge();
  const std::size_t budget = 20 * charge + charge / 2;  // room for 20 tiles
  TileStreamer streamer(fake, {.byte_budget = budget, .threads = 2});
  const std::vector<TileKey> keys = Keys(2);  // 96 tiles
  TilePin pinned = streamer.Pin(keys[0]);
  EXPECT_TRUE(pinned.pinned());
  std::size_t peak = 0;
  for (int round = 0; round < 3; ++round) {
    for (const TileKey& key : keys) {
      streamer.Get(key);
      const TileStreamerStats s = streamer.stats();
      peak = std::max(peak, s.bytes);
      EXPECT_LE(s.bytes, budget);
    }
  }
  const TileStreamerStats s = streamer.stats();
  // The whole budget is used (within 5%: one budget, no shards).
  EXPECT_GE(static_cast<double>(peak), 0.95 * static_cast<double>(budget));
  EXPECT_EQ(s.entries, 20u);
  EXPECT_GT(s.evictions, 0u);
  EXPECT_EQ(s.pinned_entries, 1u);
  EXPECT_EQ(s.pinned_bytes, charge);
  // The pinned tile stayed: found without a read.
  EXPECT_TRUE(streamer.Find(keys[0]));
  pinned.Release();
  EXPECT_EQ(streamer.stats().pinned_entries, 0u);
  for (int k = 1; k <= 40; ++k) streamer.Get(keys[k]);
  EXPECT_FALSE(streamer.Find(keys[0]));  // evicted once unpinned
}

TEST_F(TileStreamTest, FaultsAreNotCached) {
  auto fake = std::make_shared<FakeSource>(*store_);
  TileStreamer streamer(fake, {.threads = 1});
  fake->fail = true;
  const TileKey key = Keys(1)[3];
  TileRequest r = streamer.Request(key);
  EXPECT_EQ(r.Wait(), nullptr);
  EXPECT_EQ(r.status(), TileRequestStatus::kFailed);
  EXPECT_EQ(r.error(), "fake fault");
  try {
    streamer.Get(key);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_STREQ(e.what(), "fake fault");
  }
  EXPECT_FALSE(streamer.Find(key));
  fake->fail = false;
  EXPECT_TRUE(streamer.Get(key)->present);  // read again, now good
  EXPECT_EQ(streamer.stats().failed, 2u);
}

TEST_F(TileStreamTest, AGenerationSwitchNeverMixesTwo) {
  auto fake = std::make_shared<FakeSource>(*store_);
  fake->delay_ms = 30;
  TileStreamer streamer(fake, {.threads = 1});
  const std::vector<TileKey> keys = Keys(1);
  const auto old_tile = streamer.Get(keys[0]);
  EXPECT_EQ(old_tile->generation->version(), "aaaaaaaa");
  fake->hold = true;
  TileRequest reading = streamer.Request(keys[1]);  // being read when the switch comes
  fake->WaitForReads(2);
  fake->next_version = "bbbbbbbb";
  EXPECT_TRUE(streamer.Refresh());
  fake->hold = false;
  EXPECT_FALSE(streamer.Refresh());
  EXPECT_EQ(streamer.generation()->version(), "bbbbbbbb");
  // The fetch that was being read from the old generation ends with the new.
  EXPECT_EQ(reading.Wait()->generation->version(), "bbbbbbbb");
  // The old generation's cached tile is not answered any more.
  EXPECT_FALSE(streamer.Find(keys[0]));
  EXPECT_EQ(streamer.Get(keys[0])->generation->version(), "bbbbbbbb");
  const TileStreamerStats s = streamer.stats();
  EXPECT_EQ(s.generation_switches, 1u);
  EXPECT_EQ(s.reread, 1u);
}

TEST_F(TileStreamTest, SamplesEqualTheCachesAndComeFromOneGeneration) {
  TileStreamer streamer(OpenStoreSource(store_->path()), {.threads = 2});
  TileCache cache(store_, 64 << 20);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> lat(-90, 90), lon(-180, 180);
  std::vector<LatLon> places(5000);
  for (LatLon& p : places) p = {lat(rng), lon(rng)};
  std::vector<PyramidSample> out(places.size());
  for (int level = 0; level <= 2; ++level) {
    streamer.SampleMany(places, out, level);
    const std::vector<PyramidSample> expected = cache.SampleMany(places, level);
    for (std::size_t k = 0; k < places.size(); ++k) {
      ASSERT_EQ(out[k].values, expected[k].values) << k;
      ASSERT_EQ(out[k].location.tile, expected[k].location.tile);
    }
  }
  EXPECT_EQ(streamer.Sample(27.9881, 86.925).values, cache.Sample(27.9881, 86.925).values);
  EXPECT_THROW(streamer.Sample(91, 0), std::invalid_argument);
  EXPECT_THROW(streamer.Sample(0, 0, 7), std::invalid_argument);
  std::vector<PyramidSample> wrong(3);
  EXPECT_THROW(streamer.SampleMany(places, wrong), std::invalid_argument);
}

TEST_F(TileStreamTest, FollowsPublicationsOfADirectoryAndAServer) {
  const std::string live = (dir_ / "live").string();
  testing::BuildEtopoPyramid(live, Mapping(), 2);
  testing::ServerProcess server({live, "--port", "0", "--threads", "2"});
  ASSERT_GT(server.port(), 0) << server.output();
  auto local = OpenStoreSource(live);
  auto remote = OpenHttpSource("http://127.0.0.1:" + std::to_string(server.port()));
  TileStreamer a(local, {.threads = 2}), b(remote, {.threads = 2, .refresh_interval_s = 0.2});
  const std::string first = a.generation()->version();
  EXPECT_EQ(b.generation()->version(), first);
  const TileKey key = Keys(1)[5];
  const auto before = a.Get(key);
  const auto remote_before = b.Get(key);
  // A new generation: the same input with two levels only.
  const auto next = testing::BuildEtopoPyramid(live + ".next", Mapping(MappingMethod::kGnomonic), 1);
  {
    auto source = RasterSource::Open(std::string(PLANET_DATA_DIR) + "/etopo5.tif");
    PyramidBuildOptions o;
    o.output = live;
    o.layout = {64, 1};
    o.max_level = 1;
    o.threads = 2;
    o.force = true;
    BuildPyramid(*source, Body(), Mapping(MappingMethod::kGnomonic), o);
  }
  EXPECT_TRUE(a.Refresh());
  const std::string second = a.generation()->version();
  EXPECT_EQ(second, next->generation());
  EXPECT_EQ(a.generation()->manifest().mapping, "gnomonic");
  EXPECT_EQ(a.mapping().method(), MappingMethod::kGnomonic);
  const auto after = a.Get(key);
  EXPECT_EQ(after->generation->version(), second);
  EXPECT_NE(0, std::memcmp(after->image.values.data(), before->image.values.data(),
                           before->image.values.size() * sizeof(float)));
  // The old generation's tile is still whole in the caller's hands.
  EXPECT_EQ(before->generation->version(), first);
  EXPECT_EQ(0, std::memcmp(before->image.values.data(), remote_before->image.values.data(),
                           before->image.values.size() * sizeof(float)));
  // The old generation keeps reading its own bytes (its tree is retired, not gone).
  EXPECT_EQ(before->generation->Read(key)->bytes, *TileStore::Open(store_->path())->ReadBytes(key));
  // The server switches within its 500 ms; the watcher within its 200 ms after.
  const auto deadline = std::chrono::steady_clock::now() + 10s;
  while (b.generation()->version() != second && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(50ms);
  }
  EXPECT_EQ(b.generation()->version(), second) << b.refresh_error();
  const auto remote_after = b.Get(key);
  EXPECT_EQ(remote_after->generation->version(), second);
  EXPECT_EQ(0, std::memcmp(remote_after->image.values.data(), after->image.values.data(),
                           after->image.values.size() * sizeof(float)));
  // The old HTTP generation still reads its bytes while the server keeps it.
  EXPECT_EQ(remote_before->generation->Read(key)->bytes,
            *TileStore::Open(store_->path())->ReadBytes(key));
  EXPECT_FALSE(b.Find(TileKey(0, 2, 0, 0)));  // not cached across the switch
}

}  // namespace
}  // namespace planet
