// A whole tile's points in space (planet/tile_geometry.h): TileSurfaceGrid
// against the per-point chain a user would write without it
// (FaceUVToLatLon then GeodeticToEcef and GeodeticNormal), one core, for a
// 256 + 2 x 1 px tile (258^2 pixel centres) at level 8, per mapping.
//
//   build/bench/tile_geometry_bench --benchmark_min_time=0.5
#include <benchmark/benchmark.h>

#include "planet/tile_geometry.h"

namespace {

const planet::TileKey kTile(2, 8, 77, 130);
const planet::TileLayout kLayout{256, 1};

void BM_TileSurfaceGrid(benchmark::State& state, const char* mapping) {
  const planet::Body body;
  const planet::Mapping m = planet::Mapping::FromName(mapping);
  planet::TileGrid g;  // reused, as a renderer would
  for (auto _ : state) {
    planet::TileSurfaceGrid(body, m, kTile, kLayout, {}, g);
    benchmark::DoNotOptimize(g.positions.data());
  }
  state.SetLabel("positions and normals of 258^2 points");
}

void BM_PerPointChain(benchmark::State& state, const char* mapping) {
  const planet::Body body;
  const planet::Mapping m = planet::Mapping::FromName(mapping);
  const planet::TileUVBounds b = planet::GetTileUVBounds(kTile);
  std::vector<planet::Vec3> pos(258 * 258), nor(258 * 258);
  for (auto _ : state) {
    for (int j = 0; j < 258; ++j) {
      for (int i = 0; i < 258; ++i) {
        const double u = b.u_min + (i - 1 + 0.5) / 256 * (b.u_max - b.u_min);
        const double v = b.v_max - (j - 1 + 0.5) / 256 * (b.v_max - b.v_min);
        const planet::LatLon p = planet::FaceUVToLatLon(body, m, {kTile.face(), u, v});
        pos[j * 258 + i] = body.GeodeticToEcef(p.lat, p.lon);
        nor[j * 258 + i] = body.GeodeticNormal(p.lat, p.lon);
      }
    }
    benchmark::DoNotOptimize(pos.data());
    benchmark::DoNotOptimize(nor.data());
  }
  state.SetLabel("FaceUVToLatLon + GeodeticToEcef + GeodeticNormal per point");
}

}  // namespace

BENCHMARK_CAPTURE(BM_TileSurfaceGrid, qsc, "qsc")->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_PerPointChain, qsc, "qsc")->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_TileSurfaceGrid, gnomonic, "gnomonic")->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_PerPointChain, gnomonic, "gnomonic")->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_TileSurfaceGrid, algebraic, "algebraic")->Unit(benchmark::kMillisecond);
BENCHMARK_MAIN();
