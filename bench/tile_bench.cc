// Cost of lat/lon -> tile at a level (LocateTile, plus the tile's 64-bit id)
// per mapping and body, against S2's S2CellId(S2LatLng).parent(level) on the
// same places (s2_compare.cc). Run: build/bench/tile_bench --benchmark_min_time=0.2
#include <benchmark/benchmark.h>

#include <string>

#include "bench_points.h"
#include "planet/body.h"
#include "planet/tile.h"

namespace planet::bench {
namespace {

void BM_LocateTileId(benchmark::State& state, Mapping mapping, Body body) {
  const int level = static_cast<int>(state.range(0));
  const std::vector<Place>& places = Places();
  std::size_t i = 0;
  for (auto _ : state) {
    const Place& p = places[i];
    benchmark::DoNotOptimize(LocateTile(body, mapping, p.lat, p.lon, level).id());
    i = (i + 1) & (kPlaces - 1);
  }
  state.SetItemsProcessed(state.iterations());
}

void BM_LocateTileKey(benchmark::State& state, Mapping mapping, Body body) {
  const int level = static_cast<int>(state.range(0));
  const std::vector<Place>& places = Places();
  std::size_t i = 0;
  for (auto _ : state) {
    const Place& p = places[i];
    benchmark::DoNotOptimize(LocateTile(body, mapping, p.lat, p.lon, level));
    i = (i + 1) & (kPlaces - 1);
  }
  state.SetItemsProcessed(state.iterations());
}

void BM_LocatePixel(benchmark::State& state, Mapping mapping, Body body) {
  const int level = static_cast<int>(state.range(0));
  const std::vector<Place>& places = Places();
  std::size_t i = 0;
  for (auto _ : state) {
    const Place& p = places[i];
    benchmark::DoNotOptimize(LocatePixel(body, mapping, p.lat, p.lon, level));
    i = (i + 1) & (kPlaces - 1);
  }
  state.SetItemsProcessed(state.iterations());
}

void RegisterAll() {
  for (const auto& info : AllMappingMethods()) {
    const Mapping m(info.method);
    for (const auto& [body_name, body] :
         {std::pair<std::string, Body>{"sphere", Body::Sphere()}, {"wgs84", Body()}}) {
      benchmark::RegisterBenchmark(
          ("LocateTile.id/" + std::string(info.name) + "/" + body_name).c_str(), BM_LocateTileId, m,
          body)
          ->Arg(12)
          ->Arg(24);
    }
  }
  const Mapping gnomonic;
  benchmark::RegisterBenchmark("LocateTile(key only)/gnomonic/wgs84", BM_LocateTileKey, gnomonic,
                               Body())
      ->Arg(12)
      ->Arg(24);
  benchmark::RegisterBenchmark("LocatePixel/gnomonic/wgs84", BM_LocatePixel, gnomonic, Body())
      ->Arg(12)
      ->Arg(24);
  RegisterS2Benchmarks();
}

}  // namespace
}  // namespace planet::bench

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  planet::bench::RegisterAll();
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
