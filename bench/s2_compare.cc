// S2's lat/lng -> cell id at a level, for comparison with LocateTile
// (tile_bench.cc). S2 lives in this translation unit alone: its headers can
// clash with others included before them.
#include <benchmark/benchmark.h>
#include <s2/s2cell_id.h>
#include <s2/s2latlng.h>

#include "bench_points.h"

namespace planet::bench {
namespace {

void BM_S2CellIdFromLatLng(benchmark::State& state) {
  const int level = static_cast<int>(state.range(0));
  const std::vector<Place>& places = Places();
  std::size_t i = 0;
  for (auto _ : state) {
    const Place& p = places[i];
    const S2CellId id = S2CellId(S2LatLng::FromDegrees(p.lat, p.lon)).parent(level);
    benchmark::DoNotOptimize(id.id());
    i = (i + 1) & (kPlaces - 1);
  }
  state.SetItemsProcessed(state.iterations());
}

}  // namespace

void RegisterS2Benchmarks() {
  benchmark::RegisterBenchmark("S2CellId(S2LatLng).parent", BM_S2CellIdFromLatLng)
      ->Arg(12)
      ->Arg(24);
}

}  // namespace planet::bench
