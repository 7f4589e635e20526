// Reading a pyramid the way an engine does: 100,000 point samples through
// TileCache::SampleMany and TileStreamer::SampleMany (warm: every tile
// cached), and a cold stream of every tile of a level through the streamer
// against the same tiles read and decoded one by one on one thread.
//
//   build/bench/stream_bench PYRAMID [--benchmark_min_time=0.5]
//
// PYRAMID: a pyramid directory or archive (e.g. planet-tile build
// data/etopo5.tif -o /tmp/etopo5-pyramid).
#include <benchmark/benchmark.h>

#include <cstdio>
#include <random>
#include <string>

#include "planet/tile_cache.h"
// The streamer's benchmarks are left out when built against a libplanet
// that has none (for before/after comparisons of TileCache).
#if __has_include("planet/tile_stream.h")
#include "planet/tile_stream.h"
#define PLANET_HAS_STREAMER 1
#endif

namespace {

std::string g_pyramid;

// 100,000 places in a 10 x 10 degree box (a profile's or a region's
// points: neighbours share tiles), at the pyramid's deepest level.
std::vector<planet::LatLon> Places() {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> lat(20, 30), lon(80, 90);
  std::vector<planet::LatLon> p(100000);
  for (planet::LatLon& x : p) x = {lat(rng), lon(rng)};
  return p;
}

void BM_TileCacheSampleMany(benchmark::State& state) {
  auto store = std::shared_ptr<const planet::TileStore>(planet::TileStore::Open(g_pyramid));
  planet::TileCache cache(store, std::size_t{512} << 20);
  const auto places = Places();
  cache.SampleMany(places);  // warm
  for (auto _ : state) benchmark::DoNotOptimize(cache.SampleMany(places).data());
  state.SetItemsProcessed(state.iterations() * places.size());
}

#ifdef PLANET_HAS_STREAMER
void BM_StreamerSampleMany(benchmark::State& state) {
  planet::TileStreamer streamer(planet::OpenStoreSource(g_pyramid),
                                {.byte_budget = std::size_t{512} << 20});
  const auto places = Places();
  std::vector<planet::PyramidSample> out(places.size());
  streamer.SampleMany(places, out);  // warm
  for (auto _ : state) {
    streamer.SampleMany(places, out);
    benchmark::DoNotOptimize(out.data());
  }
  state.SetItemsProcessed(state.iterations() * places.size());
}

// Every tile of the deepest level, cold: read and decoded on `threads`.
void BM_StreamerColdLevel(benchmark::State& state) {
  const auto store = planet::TileStore::Open(g_pyramid);
  const int level = store->manifest().max_level;
  const std::vector<std::uint64_t> ids = store->TileIds(level);
  for (auto _ : state) {
    planet::TileStreamer streamer(planet::OpenStoreSource(g_pyramid),
                                  {.byte_budget = std::size_t{2} << 30,
                                   .threads = static_cast<int>(state.range(0))});
    std::vector<planet::TileRequest> r;
    r.reserve(ids.size());
    for (std::uint64_t id : ids) r.push_back(streamer.Request(planet::TileKey::FromId(id)));
    for (planet::TileRequest& q : r) benchmark::DoNotOptimize(q.Wait().get());
  }
  state.SetItemsProcessed(state.iterations() * ids.size());
  state.SetLabel("tiles of level " + std::to_string(level));
}

#endif

// The same tiles read and decoded one after the other on this thread, and
// kept (as a cache keeps them: their memory is new, as the streamer's is).
void BM_ReadAndDecodeOneByOne(benchmark::State& state) {
  const auto store = planet::TileStore::Open(g_pyramid);
  const int level = store->manifest().max_level;
  const std::vector<std::uint64_t> ids = store->TileIds(level);
  for (auto _ : state) {
    std::vector<planet::TileImage> kept;
    kept.reserve(ids.size());
    for (std::uint64_t id : ids) kept.push_back(*store->ReadTile(planet::TileKey::FromId(id)));
    benchmark::DoNotOptimize(kept.data());
  }
  state.SetItemsProcessed(state.iterations() * ids.size());
}

}  // namespace

BENCHMARK(BM_TileCacheSampleMany)->Unit(benchmark::kMillisecond);
#ifdef PLANET_HAS_STREAMER
BENCHMARK(BM_StreamerSampleMany)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_StreamerColdLevel)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
#endif
BENCHMARK(BM_ReadAndDecodeOneByOne)->Unit(benchmark::kMillisecond);

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (argc != 2) {
    std::fprintf(stderr, "usage: stream_bench PYRAMID [benchmark options]\n");
    return 2;
  }
  g_pyramid = argv[1];
  benchmark::RunSpecifiedBenchmarks();
  return 0;
}
